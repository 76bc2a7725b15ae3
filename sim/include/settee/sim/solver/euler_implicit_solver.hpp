// settee/sim/solver/euler_implicit_solver.hpp — EulerImplicitSolver: backward Euler with
// Rayleigh damping, one linearised solve per step by the node's CGLinearSolver.
//
//   ((1 + h rM) M - h (h + rK) K) dv = h (f(x_n, v_n) + (h + rK) K v_n - rM M v_n)
//   v_{n+1} = v_n + dv,   x_{n+1} = x_n + h v_{n+1}
// with K = df/dx (the force fields' addDForce), rK = `rayleighStiffness`, rM = `rayleighMass`,
// and the projective constraints applied to the right-hand side and to every product.
//
// The conjugate gradient is a loop inside the step graph (sim/src/solver/conjugate_gradient.hpp,
// shared with StaticSolver): its body (one iteration: p update, the product A p as a traversal
// of masses, force fields and constraints, two dot products as deterministic reductions over
// (state, block) pieces, the x and r updates) is a sub-graph on the step's buffers; the loop
// task's accesses are derived from it. Its scalars (rho, alpha, beta, the iteration count) live
// in a one-element typed buffer that the body's tasks annotate.
#pragma once

#include <vector>

#include "settee/sim/core/field.hpp"
#include "settee/sim/mechanics/behavior.hpp"
#include "settee/sim/solver/cg_linear_solver.hpp"

namespace settee::sim {

class EulerImplicitSolver final : public OdeSolver {
public:
    Field<double> rayleigh_stiffness{*this, "rayleighStiffness", 0.0};
    Field<double> rayleigh_mass{*this, "rayleighMass", 0.0};
    Field<double> vdamping{*this, "vdamping", 0.0, "velocity damping (not applied yet; must be 0)"};

    /// The conjugate gradient's scalars of one step.
    using CgState = sim::CgState;

    void init(Scene& scene) override;
    void emit_solve(StepBuilder& sb, const SolveScope& scope) override;

    /// The last step's CG state (iterations done, final residual).
    [[nodiscard]] const CgState& last_cg() const noexcept { return cg_[0]; }
    /// Tasks of one CG iteration (its body graph) in the last emitted step: with last_cg(), how
    /// many tasks a step ran.
    [[nodiscard]] std::size_t cg_body_tasks() const noexcept { return cg_body_tasks_; }

private:
    const CGLinearSolver* cg_solver_ = nullptr;
    std::vector<CgState> cg_{CgState{}};
    std::size_t cg_body_tasks_ = 0;
};

}  // namespace settee::sim
