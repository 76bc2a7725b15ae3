// bench/plain_step.hpp — the implicit Euler step of a scene written as one plain serial loop,
// without the runtime: the baseline `settee-bench scene` measures the runtime's overhead
// against.
//
// It computes what the step graph computes, with the same kernels and the same order of
// additions per element, so that it produces the same bits (the bench checks the final states'
// hash against every runtime row and aborts on a difference):
//   f = 0; every force field and mass in the graph's order adds into f; springs through
//   sim::spring_force, which also fills each spring's SpringLinear (direction, F/d, ks - F/d)
//   as the spring tasks keep it; r = h (f + (h + rK) K v - rM M v), projected, the springs'
//   K from their SpringLinear through sim::spring_dforce; the CG loop with the same condition,
//   its products q = ((1 + h rM) M - h (h + rK) K) p from the same SpringLinear (no square
//   root or division per spring and iteration, as in the step), the FEM's from the Frames its
//   addForce left (element_force, then pair_dforce on the force field's Lanes layout), the
//   same per-block dot partials folded in ScalarReduction's tree (blocks split by
//   DataHandle::block); v += dv; x += h v; then the step's finite checks of every state.
// The springs' additions follow the order of their block tasks as one loop (spring_tasks.hpp:
// a point gets the springs of its own block in spring order, then the ones crossing into it
// in spring order), which is why the bits match for any block size; the FEM's nodal forces go
// in element then corner order, its gather's.
// Supported: subtrees of EulerImplicitSolver + CGLinearSolver holding Vec3 MechanicalObjects,
// UniformMass, DiagonalMass, SpringForceField (both states in the subtree),
// MeshSpringForceField, TetrahedronFEMForceField, PlaneForceField, FixedProjectiveConstraint;
// topologies, loaders, visual models, and collision models when the root has no
// CollisionPipeline (data the step does not touch).
// make() refuses any scene with another object anywhere in it (a collision pipeline, another
// solver, force field, mass, constraint, mapping or visual mapping), and says which, so that
// the bench prints no ratio against a loop that leaves out part of the step.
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
