// settee/sim/solver/static_solver.hpp — StaticSolver: the equilibrium f(x) = 0 of its subtree
// by Newton iterations, each a conjugate-gradient solve (the node's CGLinearSolver) of
//
//   -K dx = f(x)        K = df/dx (the force fields' addDForce), f with gravity, projected
//   x += dx
//
// Masses enter only through gravity; velocities are not touched (time does not elapse in a
// static solve: each step is one more round of iterations from where the last one stopped).
//
// Fields: SOFA's StaticSolver names and defaults. (Since v25.06 SOFA moves them to a separate
// NewtonRaphsonSolver, which settee does not have; SOFA still reads them on StaticSolver, with
// a deprecation warning, and hands all but the last to a NewtonRaphsonSolver it creates.)
//   newton_iterations                        1     at most this many solves per step
//   absolute_correction_tolerance_threshold  1e-5  stop when |dx| < this
//   relative_correction_tolerance_threshold  1e-5  stop when |dx| / |U| < this
//   absolute_residual_tolerance_threshold    1e-5  stop when |R| < this (and before the first
//                                                  solve when the step's first |R| <= this)
//   relative_residual_tolerance_threshold    1e-5  stop when |R| / |R1| < this
//   should_diverge_when_residual_is_growing  false stop when |R| grew since the last iteration
// with R the projected force after the iteration's solve, R1 that of the first iteration (SOFA's
// R0: the residual after the first solve, not before it), dx the iteration's correction, U the
// sum of the step's corrections. A tolerance of 0 or below turns its criterion off, as in SOFA.
// The order of one iteration is SOFA's:
//   solve -K dx = R, x += dx, U += dx;  with newton_iterations = 1, stop here (no residual);
//   R = f(x);  |R| or |dx| NaN, or |U| below machine epsilon: diverged, stop;
//   a correction or residual criterion met: converged, stop;
//   |R| grew and should_diverge_when_residual_is_growing: diverged, stop (SOFA's loop sets the
//   flag and goes on; settee stops, as the field's description says).
// Errors naming the object and field: newton_iterations = 0 (SOFA would then do nothing at
// all); a value that does not parse, or a tolerance that is not finite, is the loader's error
// (it names the object and the attribute too).
//
// Tasks: the step's first residual, then the Newton iteration as a loop task over a body graph
// (the CG loop nested inside, x and U updates, the new residual, the norms and tests); its
// scalars live in a one-element buffer the body's tasks annotate, as the CG's do.
#pragma once

#include <vector>

#include "settee/sim/core/field.hpp"
#include "settee/sim/mechanics/behavior.hpp"
#include "settee/sim/solver/cg_linear_solver.hpp"

namespace settee::sim {

class StaticSolver final : public OdeSolver {
public:
    Field<unsigned> newton_iterations{*this, "newton_iterations", 1u, "Newton iterations per step"};
    Field<double> absolute_correction_tolerance{*this, "absolute_correction_tolerance_threshold", 1e-5};
    Field<double> relative_correction_tolerance{*this, "relative_correction_tolerance_threshold", 1e-5};
    Field<double> absolute_residual_tolerance{*this, "absolute_residual_tolerance_threshold", 1e-5};
    Field<double> relative_residual_tolerance{*this, "relative_residual_tolerance_threshold", 1e-5};
    Field<bool> should_diverge{*this, "should_diverge_when_residual_is_growing", false};

    /// The Newton iterations' scalars of one step.
    struct NewtonState {
        unsigned iterations = 0;         ///< solves run (0 when the step started at equilibrium)
        double residual0 = 0;            ///< |R| after the first solve (SOFA's R0)
        double residual2 = 0;            ///< |R|^2 of the last check, kept squared for the growth test
        double residual = 0;             ///< the last |R| computed (the step's first before a solve)
        double correction = 0;           ///< |dx| of the last solve
        double displacement = 0;         ///< |U|, U the sum of the step's corrections
        unsigned cg_iterations = 0;      ///< CG iterations, summed over the step
        bool converged = false;          ///< a residual or correction stop was met
        bool diverged = false;           ///< stopped on NaN, on |U| below machine epsilon or because the residual grew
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
