// The matrix-free conjugate gradient that implicit and static solvers emit (private to sim/).
//
// A solver fills work vector kCgR with the right-hand side b (projected), then emit_cg solves
// A x = b into vec::dx, starting from x = 0, with the parameters of a CGLinearSolver; the
// product q = A p is the caller's (a traversal of masses, force fields' addDForce and
// projections). Unpreconditioned CG as SOFA's CGLinearSolver: it stops when |r| / |b| <=
// tolerance (checked from the second iteration on), when |p^T A p| < threshold, or after
// `iterations`.
//
// The loop is a task inside the caller's graph (Graph::emit_loop); its body is one iteration:
// the p update, the product, two dot products as deterministic reductions over (state, block)
// pieces, the x and r updates. The scalars live in a one-element buffer (`storage`) that the
// body's tasks annotate, so the loop can itself sit in an outer loop's body (StaticSolver's
// Newton iterations, which run it only while no stop is met).
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "settee/runtime/scalar_reduction.hpp"
#include "settee/sim/mechanics/behavior.hpp"
#include "settee/sim/solver/cg_linear_solver.hpp"

namespace settee::sim::detail {

// The CG's work vectors (x is vec::dx).
inline constexpr int kCgR = vec::kFirstWork, kCgP = vec::kFirstWork + 1, kCgQ = vec::kFirstWork + 2;
/// The first work vector a solver may use beside the CG's.
inline constexpr int kCgFirstFree = vec::kFirstWork + 3;

/// A dot product of derivative vectors `a` and `b` over the subtree's independent states.
runtime::ScalarReduction<double> emit_dot(StepBuilder& sb, const SolveScope& scope, const std::string& name, int a, int b);

/// Emits q = A p (derivative vectors `p` and `q`) into `sb`.
using CgProduct = std::function<void(StepBuilder& sb, int p, int q)>;

/// Emits the solve described above. Returns the number of tasks of one iteration.
std::size_t emit_cg(StepBuilder& sb, const SolveScope& scope, const CGLinearSolver& params, const std::string& base,
                    std::vector<CgState>& storage, const CgProduct& product);

}  // namespace settee::sim::detail
