// settee/sim/solver/euler_explicit_solver.hpp — EulerExplicitSolver: forward Euler, symplectic
// by default.
//
//   f = sum of forces(x_n, v_n);  a = M^-1 f;  project(a)
//   symplectic (default):  v_{n+1} = v_n + h a;  x_{n+1} = x_n + h v_{n+1}
//   otherwise:             x_{n+1} = x_n + h v_n;  v_{n+1} = v_n + h a
#pragma once

#include "settee/sim/core/field.hpp"
#include "settee/sim/mechanics/behavior.hpp"

namespace settee::sim {

class EulerExplicitSolver final : public OdeSolver {
public:
    Field<bool> symplectic{*this, "symplectic", true};

    void emit_solve(StepBuilder& sb, const SolveScope& scope) override;
};

}  // namespace settee::sim
