// bench/plain_step.hpp — the implicit Euler step of a scene written as one plain serial loop,
// without the runtime: the baseline `settee-bench scene` measures the runtime's overhead
// against.
//
// It computes what the step graph computes, operation for operation per element, so that it
// produces the same bits (the bench checks the final states' hash against every runtime row):
//   f = 0; every force field and mass in the graph's order adds into f (springs through
//   SpringTasks::add_forces_serial: the order of additions of the block tasks as a plain loop,
//   sim/forcefield/spring_tasks.hpp); r = h (f + (h + rK) K v - rM M v), projected; the CG
//   loop with the same condition, the same per-block dot partials folded in ScalarReduction's
//   tree (split at lo + (hi - lo) / 2); v += dv; x += h v.
// Supported: subtrees of EulerImplicitSolver + CGLinearSolver holding Vec3 MechanicalObjects,
// UniformMass, SpringForceField, MeshSpringForceField, PlaneForceField,
// FixedProjectiveConstraint, topologies and loaders (no mappings, no other solvers). make()
// says why not for anything else.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "settee/sim/core/scene.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/step_builder.hpp"

namespace settee::bench {

class PlainStep {
public:
    /// The plain step of `scene` with the simulation's `block_size` (which fixes the dot
    /// products' pieces), or nullptr with `why_not` set when the scene holds something the
    /// plain loop does not implement.
    static std::unique_ptr<PlainStep> make(sim::Scene& scene, std::size_t block_size, std::string& why_not);

    /// One step with `params` (dt, gravity).
    void step(const sim::StepParams& params);

    struct Group;  ///< one solver's subtree (plain_step.cpp)
    ~PlainStep();
    PlainStep();

private:
    std::size_t block_size_ = 256;
    std::vector<std::unique_ptr<Group>> groups_;
    std::vector<sim::MechanicalObject<sim::Vec3Types>*> states_;  ///< every state, for the finite checks
    std::vector<std::uint8_t> finite_;                             ///< per state: 1 when finite
};

}  // namespace settee::bench
