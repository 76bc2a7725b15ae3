// StaticSolver (static_solver.hpp).
#include "settee/sim/solver/static_solver.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "settee/sim/core/node.hpp"
#include "settee/sim/simulation/mechanical_actions.hpp"
#include "solver/conjugate_gradient.hpp"

namespace settee::sim {

namespace {

using detail::kCgR;
constexpr int kU = detail::kCgFirstFree;  // the step's total correction

/// q = -K p, projected (positive semi-definite where K = df/dx is negative semi-definite).
/// (Mapped states nothing acts on are skipped: ProductScope.)
void emit_stiffness_product(StepBuilder& sb, const SolveScope& scope, int p, int q) {
    const ProductScope visited = product_scope(scope);
    emit_propagate_deriv(sb, visited, p);
    emit_reset(sb, visited, q);
    for (ForceField* f : collect<ForceField>(scope)) f->emit_add_dforce(sb, p, q, StepFactor{-1, 0, 0});
    emit_accumulate_up(sb, visited, q);
    emit_project(sb, scope, q);
}

}  // namespace

void StaticSolver::init(Scene&) {
    cg_solver_ = node()->find<CGLinearSolver>();
    if (!cg_solver_) throw error("needs a CGLinearSolver in its scope");
    // Every finite tolerance is valid: 0 or below turns its criterion off (SOFA's "use a negative
    // value to disable this criterion"); the loader refuses what does not parse or is not finite.
    if (*newton_iterations == 0) throw error("field 'newton_iterations' must be at least 1, got 0");
}

namespace {

/// r = f(x), projected, into the CG's right-hand side kCgR; returns the reduction of |r|^2.
runtime::ScalarReduction<double> emit_residual(StepBuilder& sb, const SolveScope& scope, const std::string& name) {
    emit_propagate(sb, scope);
    emit_reset(sb, scope, vec::force);
    emit_compute_force(sb, scope);
    emit_reset(sb, scope, kCgR);
    emit_deriv_peq(sb, scope, kCgR, vec::force, StepFactor{1, 0, 0});
    emit_project(sb, scope, kCgR);
    return detail::emit_dot(sb, scope, name, kCgR, kCgR);
}

}  // namespace

void StaticSolver::emit_solve(StepBuilder& sb, const SolveScope& scope) {
    if (state_blocks(sb, scope).empty()) return;  // nothing to solve for (as EulerImplicitSolver)
    const std::string base = StepBuilder::qualified(*this);
    const runtime::DataHandle nh = sb.storage(base + ".newton", newton_);
    NewtonState* state = newton_.data();
    const CgState* cg = cg_.data();
    const unsigned max_iterations = *newton_iterations;
    // Squared thresholds (SOFA compares squared norms); 0 for a criterion that is off.
    const auto squared = [](double t) { return t > 0 ? t * t : 0.0; };
    const double abs_res2 = squared(*absolute_residual_tolerance), rel_res2 = squared(*relative_residual_tolerance);
    const double abs_cor2 = squared(*absolute_correction_tolerance), rel_cor2 = squared(*relative_correction_tolerance);
    const bool diverge = *should_diverge;

    // The step's first residual: an equilibrium already met stops before any solve.
    emit_reset(sb, scope, kU);
    const runtime::ScalarReduction<double> ff0 = emit_residual(sb, scope, base + ".f0.f0");
    sb.graph()
        .emit(base + ".newton.start",
              [ff0, state, abs_res2] {
                  NewtonState& s = *state;
                  s = NewtonState{};
                  const double r2 = ff0.value();
                  s.residual = std::sqrt(r2);
                  if (abs_res2 > 0 && r2 <= abs_res2) s.converged = s.stopped = true;
              })
        .read(ff0.result())
        .write(nh);

    runtime::Graph body = sb.graph().subgraph(base + ".newton.iteration");
    StepBuilder bs = sb.on(body);
    // -K dx = r, then x += dx and U += dx.
    detail::emit_cg(bs, scope, *cg_solver_, base, cg_,
                    [&scope](StepBuilder& b, int p, int q) { emit_stiffness_product(b, scope, p, q); });
    emit_coord_peq(bs, scope, vec::position, vec::dx, StepFactor{1, 0, 0});
    emit_deriv_peq(bs, scope, kU, vec::dx, StepFactor{1, 0, 0});
    const runtime::ScalarReduction<double> dd = detail::emit_dot(bs, scope, base + ".dx.dx", vec::dx, vec::dx);
    const runtime::ScalarReduction<double> uu = detail::emit_dot(bs, scope, base + ".U.U", kU, kU);
    const runtime::DataHandle ch = bs.storage(base + ".cg", cg_);
    if (max_iterations == 1) {
        // One solve and no test (SOFA skips the residual of a single iteration).
        body.emit(base + ".newton.correction", [dd, uu, state, cg] {
                NewtonState& s = *state;
                ++s.iterations;
                s.cg_iterations += cg->iterations;
                s.correction = std::sqrt(dd.value());
                s.displacement = std::sqrt(uu.value());
            })
            .read(dd.result())
            .read(uu.result())
            .read(ch)
            .read_write(nh);
    } else {
        // The new residual, then SOFA's tests in SOFA's order.
        const runtime::ScalarReduction<double> ff = emit_residual(bs, scope, base + ".f.f");
        body.emit(base + ".newton.check", [ff, dd, uu, state, cg, abs_res2, rel_res2, abs_cor2, rel_cor2, diverge] {
                NewtonState& s = *state;
                ++s.iterations;
                s.cg_iterations += cg->iterations;
                const double r2 = ff.value(), d2 = dd.value(), u2 = uu.value();
                // SOFA keeps the previous squared norm; a square of its root may round above it.
                const double previous2 = s.iterations == 1 ? r2 : s.residual2;
                s.residual2 = r2;
                if (s.iterations == 1) s.residual0 = std::sqrt(r2);
                s.residual = std::sqrt(r2);
                s.correction = std::sqrt(d2);
                s.displacement = std::sqrt(u2);
                constexpr double eps = std::numeric_limits<double>::epsilon();
                if (std::isnan(r2) || std::isnan(d2) || u2 < eps * eps)
                    s.diverged = true;
                else if ((abs_cor2 > 0 && d2 < abs_cor2) || (rel_cor2 > 0 && d2 < rel_cor2 * u2) ||
                         (abs_res2 > 0 && r2 < abs_res2) || (rel_res2 > 0 && r2 < rel_res2 * s.residual0 * s.residual0))
                    s.converged = true;
                else if (diverge && r2 > previous2)
                    s.diverged = true;
                s.stopped = s.converged || s.diverged;
            })
            .read(ff.result())
            .read(dd.result())
            .read(uu.result())
            .read(ch)
            .read_write(nh);
    }
    sb.graph().emit_loop(base + ".newton", std::move(body), [state, max_iterations] {
        const NewtonState& s = *state;
        return !s.stopped && s.iterations < max_iterations;
    });
    emit_propagate(sb, scope);
}

}  // namespace settee::sim
