// StaticSolver (static_solver.hpp).
#include "settee/sim/solver/static_solver.hpp"

#include <cmath>
#include <string>

#include "settee/sim/core/node.hpp"
#include "settee/sim/simulation/mechanical_actions.hpp"
#include "solver/conjugate_gradient.hpp"

namespace settee::sim {

namespace {

using detail::kCgR;
constexpr int kU = detail::kCgFirstFree;  // the step's total correction

/// q = -K p, projected (positive semi-definite where K = df/dx is negative semi-definite).
void emit_stiffness_product(StepBuilder& sb, const SolveScope& scope, int p, int q) {
    emit_propagate_deriv(sb, scope, p);
    emit_reset(sb, scope, q);
    for (ForceField* f : collect<ForceField>(scope)) f->emit_add_dforce(sb, p, q, StepFactor{-1, 0, 0});
    emit_accumulate_up(sb, scope, q);
    emit_project(sb, scope, q);
}

}  // namespace

void StaticSolver::init(Scene&) {
    cg_solver_ = node()->find<CGLinearSolver>();
    if (!cg_solver_) throw error("needs a CGLinearSolver in its node");
    if (*newton_iterations == 0) throw error("field 'newton_iterations' must be at least 1");
    for (const Field<double>* f : {&absolute_correction_tolerance, &relative_correction_tolerance,
                                   &absolute_residual_tolerance, &relative_residual_tolerance})
        if (!(**f >= 0)) throw error("field '" + f->name() + "' must not be negative");
}

void StaticSolver::emit_solve(StepBuilder& sb, const SolveScope& scope) {
    if (state_blocks(sb, scope).empty()) return;  // nothing to solve for (as EulerImplicitSolver)
    const std::string base = StepBuilder::qualified(*this);
    const runtime::DataHandle nh = sb.storage(base + ".newton", newton_);
    NewtonState* state = newton_.data();
    const CgState* cg = cg_.data();
    const unsigned max_iterations = *newton_iterations;
    const double abs_res = *absolute_residual_tolerance, rel_res = *relative_residual_tolerance;
    const double abs_cor = *absolute_correction_tolerance, rel_cor = *relative_correction_tolerance;
    const bool diverge = *should_diverge;

    emit_reset(sb, scope, kU);
    sb.graph().emit(base + ".newton.start", [state] { *state = NewtonState{}; }).write(nh);

    runtime::Graph body = sb.graph().subgraph(base + ".newton.iteration");
    StepBuilder bs = sb.on(body);
    // r = f(x), projected, and its norm.
    emit_propagate(bs, scope);
    emit_reset(bs, scope, vec::force);
    emit_compute_force(bs, scope);
    emit_reset(bs, scope, kCgR);
    emit_deriv_peq(bs, scope, kCgR, vec::force, StepFactor{1, 0, 0});
    emit_project(bs, scope, kCgR);
    const runtime::ScalarReduction<double> ff = detail::emit_dot(bs, scope, base + ".f.f", kCgR, kCgR);
    body.emit(base + ".newton.residual", [ff, state, abs_res, rel_res, diverge] {
            NewtonState& s = *state;
            const double r = std::sqrt(ff.value());
            const bool first = s.iterations == 0;
            if (first) s.residual0 = r;
            if (diverge && !first && r > s.residual) s.diverged = true;
            s.residual = r;
            if (r <= abs_res || (!first && s.residual0 > 0 && r / s.residual0 <= rel_res)) s.converged = true;
            s.stopped = s.converged || s.diverged;
        })
        .read(ff.result())
        .read_write(nh);
    // -K dx = r (skipped once a stop is met), then x += dx and U += dx.
    detail::emit_cg(bs, scope, *cg_solver_, base, cg_,
                    [&scope](StepBuilder& b, int p, int q) { emit_stiffness_product(b, scope, p, q); },
                    detail::CgGate{nh, &state->stopped});
    emit_coord_peq(bs, scope, vec::position, vec::dx, StepFactor{1, 0, 0});
    emit_deriv_peq(bs, scope, kU, vec::dx, StepFactor{1, 0, 0});
    const runtime::ScalarReduction<double> dd = detail::emit_dot(bs, scope, base + ".dx.dx", vec::dx, vec::dx);
    const runtime::ScalarReduction<double> uu = detail::emit_dot(bs, scope, base + ".U.U", kU, kU);
    const runtime::DataHandle ch = bs.storage(base + ".cg", cg_);
    body.emit(base + ".newton.correction", [dd, uu, state, cg, abs_cor, rel_cor] {
            NewtonState& s = *state;
            ++s.iterations;
            if (s.stopped) return;
            s.cg_iterations += cg->iterations;
            s.correction = std::sqrt(dd.value());
            s.displacement = std::sqrt(uu.value());
            if (s.correction <= abs_cor || (s.displacement > 0 && s.correction / s.displacement <= rel_cor))
                s.converged = s.stopped = true;
        })
        .read(dd.result())
        .read(uu.result())
        .read(ch)
        .read_write(nh);
    sb.graph().emit_loop(base + ".newton", std::move(body), [state, max_iterations] {
        const NewtonState& s = *state;
        return !s.stopped && s.iterations < max_iterations;
    });
    emit_propagate(sb, scope);
}

}  // namespace settee::sim
