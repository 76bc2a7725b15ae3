// EulerImplicitSolver (euler_implicit_solver.hpp).
#include "settee/sim/solver/euler_implicit_solver.hpp"

#include <string>

#include "settee/sim/core/node.hpp"
#include "settee/sim/simulation/mechanical_actions.hpp"
#include "settee/sim/solver/cg_linear_solver.hpp"
#include "solver/conjugate_gradient.hpp"

namespace settee::sim {

namespace {

using detail::kCgR;

/// q = A p = ((1 + h rM) M - h (h + rK) K) p, projected.
/// (Mapped states nothing acts on are skipped: ProductScope.)
void emit_product(StepBuilder& sb, const SolveScope& scope, int p, int q, double rk, double rm) {
    const ProductScope visited = product_scope(scope);
    emit_propagate_deriv(sb, visited, p);
    emit_reset(sb, visited, q);
    for (Mass* m : collect<Mass>(scope)) m->emit_add_mdx(sb, p, q, StepFactor{1, rm, 0});
    for (ForceField* f : collect<ForceField>(scope)) f->emit_add_dforce(sb, p, q, StepFactor{0, -rk, -1});
    emit_accumulate_up(sb, visited, q);
    emit_project(sb, scope, q);
}

}  // namespace

void EulerImplicitSolver::init(Scene&) {
    cg_solver_ = node()->find<CGLinearSolver>();
    if (!cg_solver_) throw error("needs a CGLinearSolver in its node");
    if (*vdamping != 0) throw error("field 'vdamping' is not supported yet (must be 0)");
}

void EulerImplicitSolver::emit_solve(StepBuilder& sb, const SolveScope& scope) {
    // No state to integrate in the subtree (a solver beside nothing): the step does nothing here,
    // as in SOFA, and the CG's reductions would have no blocks.
    if (state_blocks(sb, scope).empty()) return;
    const double rk = *rayleigh_stiffness, rm = *rayleigh_mass;
    const std::string base = StepBuilder::qualified(*this);

    // f(x_n, v_n), mapped states first brought up to date
    emit_propagate(sb, scope);
    emit_reset(sb, scope, vec::force);
    emit_compute_force(sb, scope);
    // r = b = h (f + (h + rK) K v - rM M v), projected; then the CG solve A dv = b.
    // The stiffness terms reach only the mapped states a force field acts on: as a CG product,
    // the others are skipped (ProductScope; their J^T of a zero vector would add +0). In
    // chainAll that leaves out every contact state of an explicit contact force field.
    const ProductScope rhs = product_scope(scope);
    emit_reset(sb, rhs, kCgR);
    for (ForceField* f : collect<ForceField>(scope)) f->emit_add_dforce(sb, vec::velocity, kCgR, StepFactor{0, rk, 1});
    emit_accumulate_up(sb, rhs, kCgR);
    for (Mass* m : collect<Mass>(scope)) m->emit_add_mdx(sb, vec::velocity, kCgR, StepFactor{0, -rm, 0});
    emit_deriv_peq(sb, scope, kCgR, vec::force, StepFactor{0, 1, 0});
    emit_project(sb, scope, kCgR);
    cg_body_tasks_ = detail::emit_cg(sb, scope, *cg_solver_, base, cg_,
                                     [&scope, rk, rm](StepBuilder& bs, int p, int q) { emit_product(bs, scope, p, q, rk, rm); });

    // v += dv; x += h v.
    emit_deriv_peq(sb, scope, vec::velocity, vec::dx, StepFactor{1, 0, 0});
    emit_coord_peq(sb, scope, vec::position, vec::velocity, StepFactor{0, 1, 0});
    emit_propagate(sb, scope);
}

}  // namespace settee::sim
