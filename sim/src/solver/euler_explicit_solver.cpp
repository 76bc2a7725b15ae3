// EulerExplicitSolver (euler_explicit_solver.hpp).
#include "settee/sim/solver/euler_explicit_solver.hpp"

#include "settee/sim/simulation/mechanical_actions.hpp"

namespace settee::sim {

void EulerExplicitSolver::emit_solve(StepBuilder& sb, Node& node) {
    emit_propagate(sb, node);
    emit_reset(sb, node, vec::force);
    emit_compute_force(sb, node);
    emit_acc_from_f(sb, node, vec::force, vec::acceleration);
    emit_project(sb, node, vec::acceleration);
    if (*symplectic) {
        emit_deriv_peq(sb, node, vec::velocity, vec::acceleration, StepFactor{0, 1, 0});
        emit_coord_peq(sb, node, vec::position, vec::velocity, StepFactor{0, 1, 0});
    } else {
        emit_coord_peq(sb, node, vec::position, vec::velocity, StepFactor{0, 1, 0});
        emit_deriv_peq(sb, node, vec::velocity, vec::acceleration, StepFactor{0, 1, 0});
    }
    emit_propagate(sb, node);
}

}  // namespace settee::sim
