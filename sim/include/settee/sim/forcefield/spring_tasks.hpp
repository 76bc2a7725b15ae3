// settee/sim/forcefield/spring_tasks.hpp — the block-parallel addForce / addDForce of a set of
// springs, shared by SpringForceField and MeshSpringForceField.
//
// The problem: a spring adds +F into its point a and -F into its point b, and the springs touch
// points anywhere in the state, so tasks accumulating straight into f would all conflict
// (deterministic accumulates into one range run one after another). The scheme: the points are
// split into blocks (fixed by the state's size and the block size only), each spring is owned
// by the block of its point a, and each call is two passes of per-block tasks:
//
//   own(k), per block k of state a:    for its springs s, ascending: F = force of s;
//                                      f[a] += F; f[b] -= F when b is in block k too (same
//                                      state), else B[slot(s)] = -F         (accumulates f block
//                                      k, writes its own range of slots of B)
//   incoming(k), per block k of b:     for each point i, its slots in ascending s: f[i] += B[.]
//                                      (accumulates f block k, reads the slots it needs)
//
//      points   [ block 0  ][ block 1  ][ block 2 ]     own(k): reads x, v where its springs
//                  |    \       |    \       |            reach, usually k and the next block
//      B        [ slots 0 ][ slots 1  ][ slots 2 ]     one slot per spring crossing a block
//                       \           \                 (a 100-point-wide grid in blocks of 256:
//      points   [ block 0  ][ block 1  ][ block 2 ]    about a third of the springs)
//
// Invariant (bitwise determinism): each point receives its contributions in a fixed order, the
// one of the serial loop add_forces_serial() (own springs of its block in spring order, then
// the crossing ones in spring order), which depends on the sizes and the block size only, never
// on workers or strategy. add_forces_serial() is that order as a plain loop, for baselines.
// When every state is one block it is exactly SpringForceField::add_forces' loop, and so are
// the forces on the second state of an interaction (its points get every spring through B,
// in spring order). The tasks name exact ranges, so incoming(k) waits only for the own(j) whose
// springs cross into block k. Costs beyond the plain scatter loop: a store and a load of one
// force per crossing spring.
//
// A set whose states are one block each emits the serial loop as one task (the same bits):
// many small objects stay one task each.
//
// Linearisation: addDForce needs per spring the direction n, the force over length F/d and
// ks - F/d, which depend on x and v only, and x and v do not change during a solve's CG. So
// addForce keeps them (SpringLinear, as SOFA's springs keep their dfdx in addForce), in a
// buffer declared to the step graph, and addDForce reads them instead of x and v: one
// square root and four divisions fewer per spring and CG iteration (springs' addDForce was
// about an eighth of Demos/chainAll.scn's step). The values are those spring_dforce computes
// from x and v, and spring_dforce is linearise-then-apply, so the bits do not change. The
// contract, the same as the FEM's Frames: addDForce linearises at the positions and velocities
// of the last addForce emitted before it (every solver computes f before its products).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "settee/sim/core/types.hpp"
#include "settee/sim/mechanics/behavior.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/step_builder.hpp"

namespace settee::sim {

/// One spring between point `a` of a first state and point `b` of a second (maybe the same).
struct Spring {
    std::uint32_t a, b;
    double ks, kd, rest;
};

/// What addDForce needs of a spring at given x and v (see the top of the file).
struct SpringLinear {
    Vec3 n = Vec3::Zero();  ///< unit direction a -> b
    double f_over_d = 0;    ///< the force's magnitude over the length
    double stiff = 0;       ///< ks - f_over_d
    bool live = false;      ///< false for a spring shorter than 1e-9 (no force, no derivative)
};

/// The force the spring adds into its point a (b gets the opposite), SpringForceField's law; 0
/// for a spring shorter than 1e-9 (which the serial loop skips). Fills `lin` for addDForce.
inline Vec3 spring_force(const Spring& s, const Vec3& xa, const Vec3& va, const Vec3& xb, const Vec3& vb,
                         SpringLinear& lin) {
    const Vec3 u = xb - xa;
    const double d = u.norm();
    if (d < 1e-9) {
        lin = SpringLinear{};
        return Vec3::Zero();
    }
    const Vec3 n = u / d;
    const double f = s.ks * (d - s.rest) + s.kd * (vb - va).dot(n);
    lin.n = n;
    lin.f_over_d = f / d;
    lin.stiff = s.ks - lin.f_over_d;
    lin.live = true;
    return f * n;
}

inline Vec3 spring_force(const Spring& s, const Vec3& xa, const Vec3& va, const Vec3& xb, const Vec3& vb) {
    SpringLinear lin;
    return spring_force(s, xa, va, xb, vb, lin);
}

/// k K_s (dxb - dxa), the change of the spring's force for displacements dxa, dxb (see
/// spring_force_field.hpp for K_s), from its linearisation.
/// Spelled out: k * (stiff * n.dot(ddx) * n + f_over_d * ddx) in the order Eigen evaluates it
/// (its Vec3 dot sums (a0 + a1) + a2), so that this runs once per spring and CG iteration
/// without the temporaries the compiler kept in memory and without a call.
inline Vec3 spring_dforce(const SpringLinear& lin, const Vec3& dxa, const Vec3& dxb, double k) {
    if (!lin.live) return Vec3::Zero();
    const double d0 = dxb.x() - dxa.x(), d1 = dxb.y() - dxa.y(), d2 = dxb.z() - dxa.z();
    const double c = lin.stiff * ((lin.n.x() * d0 + lin.n.y() * d1) + lin.n.z() * d2);
    const double fd = lin.f_over_d;
    return Vec3(k * (c * lin.n.x() + fd * d0), k * (c * lin.n.y() + fd * d1), k * (c * lin.n.z() + fd * d2));
}

/// The same at x and v: linearise, then apply.
inline Vec3 spring_dforce(const Spring& s, const Vec3& xa, const Vec3& va, const Vec3& xb, const Vec3& vb,
                          const Vec3& dxa, const Vec3& dxb, double k) {
    SpringLinear lin;
    spring_force(s, xa, va, xb, vb, lin);
    return spring_dforce(lin, dxa, dxb, k);
}

/// The tasks of a set of springs between two Vec3 states (see the top of the file). Build with
/// init() after the springs are known; emit from the owning force field's emit_* calls.
class SpringTasks {
public:
    /// Prepares for `springs` (kept by reference: it must outlive this object's tasks and keep
    /// its size) between `a` and `b` (the same state for springs inside one object).
    void init(const std::vector<Spring>& springs, MechanicalObject<Vec3Types>& a, MechanicalObject<Vec3Types>& b);

    /// Emits f += forces (vec::force of both states); tasks are named `name`.
    void emit_add_force(StepBuilder& sb, const std::string& name);
    /// Emits df += k K dx (derivative vectors `dx`, `df`), k = `k_factor` at the run's dt.
    void emit_add_dforce(StepBuilder& sb, const std::string& name, int dx, int df, StepFactor k_factor);

    /// The tasks' computation as one serial loop with blocks of `block_size` points: the same
    /// bits as the emitted tasks (fb may be fa for springs inside one state).
    void add_forces_serial(std::size_t block_size, std::span<const Vec3> xa, std::span<const Vec3> va,
                           std::span<const Vec3> xb, std::span<const Vec3> vb, std::span<Vec3> fa,
                           std::span<Vec3> fb) const;
    /// As above for df += k K dx.
    void add_dforces_serial(std::size_t block_size, std::span<const Vec3> xa, std::span<const Vec3> va,
                            std::span<const Vec3> xb, std::span<const Vec3> vb, std::span<const Vec3> dxa,
                            std::span<const Vec3> dxb, std::span<Vec3> dfa, std::span<Vec3> dfb, double k) const;

    /// Whether `s` is one of the two states (ForceField::acts_on).
    [[nodiscard]] bool acts_on(const BaseMechanicalState& s) const { return &s == a_ || &s == b_; }

    struct Plan;  ///< the blocks, owned springs and slots for one block size (spring_tasks.cpp)

private:
    [[nodiscard]] std::shared_ptr<const Plan> plan(std::size_t block_size) const;

    const std::vector<Spring>* springs_ = nullptr;
    MechanicalObject<Vec3Types>* a_ = nullptr;
    MechanicalObject<Vec3Types>* b_ = nullptr;
    mutable std::shared_ptr<const Plan> plan_;  // of the last block size asked for
    std::vector<Vec3> crossing_, dcrossing_;    // B for addForce, for addDForce
    std::vector<SpringLinear> linear_;          // per spring in the plan's own order (addForce -> addDForce)
    mutable std::vector<Vec3> serial_cross_;    // B of the serial loops
};

}  // namespace settee::sim
