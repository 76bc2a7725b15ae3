// settee/sim/solver/static_solver.hpp — StaticSolver: the equilibrium f(x) = 0 of its subtree
// by Newton iterations, each a conjugate-gradient solve (the node's CGLinearSolver) of
//
//   -K dx = f(x)        K = df/dx (the force fields' addDForce), f with gravity, projected
//   x += dx
//
// Masses enter only through gravity; velocities are not touched (time does not elapse in a
// static solve: each step is one more round of iterations from where the last one stopped).
// SOFA's fields and defaults: `newton_iterations` (1), and the stops, checked in this order:
//   residual  |f| <= absolute_residual_tolerance_threshold (1e-15), or, from the second
//             iteration on, |f| / |f_0| <= relative_residual_tolerance_threshold (1e-15),
//             with f_0 the force of the step's first iteration (the iteration then ends
//             without a solve);
//   correction after the solve, |dx| <= absolute_correction_tolerance_threshold (1e-12) or
//             |dx| / |U| <= relative_correction_tolerance_threshold (1e-12), U the sum of this
//             step's corrections;
//   divergence with `should_diverge_when_residual_is_growing` (false), |f| larger than at
//             the previous iteration stops the step.
// A negative tolerance or zero iterations is an error naming the object.
//
// Tasks: the Newton iteration is a loop task over a body graph (force, residual norm, the CG
// loop nested inside, x and U updates, correction norms); its scalars live in a one-element
// buffer the body's tasks annotate, as the CG's do.
#pragma once

#include <vector>

#include "settee/sim/core/field.hpp"
#include "settee/sim/mechanics/behavior.hpp"
#include "settee/sim/solver/cg_linear_solver.hpp"

namespace settee::sim {

class StaticSolver final : public OdeSolver {
public:
    Field<unsigned> newton_iterations{*this, "newton_iterations", 1u, "Newton iterations per step"};
    Field<double> absolute_correction_tolerance{*this, "absolute_correction_tolerance_threshold", 1e-12};
    Field<double> relative_correction_tolerance{*this, "relative_correction_tolerance_threshold", 1e-12};
    Field<double> absolute_residual_tolerance{*this, "absolute_residual_tolerance_threshold", 1e-15};
    Field<double> relative_residual_tolerance{*this, "relative_residual_tolerance_threshold", 1e-15};
    Field<bool> should_diverge{*this, "should_diverge_when_residual_is_growing", false};

    /// The Newton iterations' scalars of one step.
    struct NewtonState {
        unsigned iterations = 0;         ///< iterations run (a stop on the residual counts)
        double residual0 = 0;            ///< |f| at the step's first iteration
        double residual = 0;             ///< |f| at the last iteration's start
        double correction = 0;           ///< |dx| of the last solve
        double displacement = 0;         ///< |U|, U the sum of the step's corrections
        unsigned cg_iterations = 0;      ///< CG iterations, summed over the step
        bool converged = false;          ///< a residual or correction stop was met
        bool diverged = false;           ///< stopped because the residual grew
        bool stopped = false;            ///< converged or diverged: no more solves this step
    };

    void init(Scene& scene) override;
    void emit_solve(StepBuilder& sb, const SolveScope& scope) override;

    /// The last step's Newton state.
    [[nodiscard]] const NewtonState& last_newton() const noexcept { return newton_[0]; }

private:
    const CGLinearSolver* cg_solver_ = nullptr;
    std::vector<NewtonState> newton_{NewtonState{}};
    std::vector<CgState> cg_{CgState{}};
};

}  // namespace settee::sim
