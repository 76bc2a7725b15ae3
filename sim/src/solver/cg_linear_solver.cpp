// CGLinearSolver (cg_linear_solver.hpp).
#include "settee/sim/solver/cg_linear_solver.hpp"

namespace settee::sim {

void CGLinearSolver::init(Scene&) {
    if (*iterations == 0) throw error("field 'iterations' must be at least 1");
    if (!(*tolerance >= 0)) throw error("field 'tolerance' must not be negative");
    if (!(*threshold >= 0)) throw error("field 'threshold' must not be negative");
}

}  // namespace settee::sim
