// EulerExplicitSolver (euler_explicit_solver.hpp).
#include "settee/sim/solver/euler_explicit_solver.hpp"

#include "settee/sim/simulation/mechanical_actions.hpp"

namespace settee::sim {

void EulerExplicitSolver::emit_solve(StepBuilder& sb, const SolveScope& scope) {
    emit_propagate(sb, scope);
    emit_reset(sb, scope, vec::force);
    emit_compute_force(sb, scope);
    emit_acc_from_f(sb, scope, vec::force, vec::acceleration);
    emit_project(sb, scope, vec::acceleration);
    if (*symplectic) {
        emit_deriv_peq(sb, scope, vec::velocity, vec::acceleration, StepFactor{0, 1, 0});
        emit_coord_peq(sb, scope, vec::position, vec::velocity, StepFactor{0, 1, 0});
    } else {
        emit_coord_peq(sb, scope, vec::position, vec::velocity, StepFactor{0, 1, 0});
        emit_deriv_peq(sb, scope, vec::velocity, vec::acceleration, StepFactor{0, 1, 0});
    }
    emit_propagate(sb, scope);
}

}  // namespace settee::sim
