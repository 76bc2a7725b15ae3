// settee/sim/forcefield/spring_force_field.hpp — SpringForceField (old name StiffSpringForceField):
// springs inside one Vec3d state or between two (the talk's interaction force field).
//
// Springs come from `spring` ("i j ks kd L0" per spring), or from `indices1`/`indices2` with the
// uniform `stiffness` (100) and `damping` (5) and `lengths` (one per spring, or one for all, or
// none: the distance at init). `object1`/`object2` link the two states (default: this node's).
// With u = xb - xa, d = |u|, n = u / d:
//   Fa = (ks (d - L0) + kd (vb - va).n) n,   Fb = -Fa;   springs with d < 1e-9 add nothing.
// Tasks per block of points, in an order of additions fixed by the sizes and the block size
// (spring_tasks.hpp); add_forces / add_dforces below are the plain serial loop.
// Stiffness for implicit solvers (addDForce), with f the spring's whole force intensity,
// damping included, f = ks (d - L0) + kd (vb - va).n:
//   K_s = (ks - f / d) n n^T + (f / d) I,   dfa += k K_s (dxb - dxa),   dfb -= the same;
// the damping term's own velocity derivative is not included. That f carries the damping term
// is SOFA's choice, confirmed by its reference trajectory of TutorialBasicPendulum (a damped
// spring swinging at dt = 0.1): with it settee follows SOFA to every written digit (regression
// error 0), with f = ks (d - L0) alone the error is 0.58.
#pragma once

#include <string>
#include <vector>

#include "settee/sim/core/field.hpp"
#include "settee/sim/forcefield/spring_tasks.hpp"
#include "settee/sim/mechanics/behavior.hpp"

namespace settee::sim {

class SpringForceField final : public ForceField {
public:
    using Spring = sim::Spring;

    Field<double> stiffness{*this, "stiffness", 100.0};
    Field<double> damping{*this, "damping", 5.0};
    Field<std::vector<double>> spring{*this, "spring", {}, "i j ks kd L0 per spring"};
    Field<std::string> object1{*this, "object1", "", "link to the first state (default: this node's)"};
    Field<std::string> object2{*this, "object2", "", "link to the second state (default: object1)"};
    Field<std::vector<unsigned>> indices1{*this, "indices1", {}};
    Field<std::vector<unsigned>> indices2{*this, "indices2", {}};
    Field<std::vector<double>> lengths{*this, "lengths", {}};

    void init(Scene& scene) override;
    void emit_add_force(StepBuilder& sb) override;
    void emit_add_dforce(StepBuilder& sb, int dx, int df, StepFactor k_factor) override;
    [[nodiscard]] bool acts_on(const BaseMechanicalState& s) const override { return tasks_.acts_on(s); }

    /// k K dx of `springs` (the serial loop) at positions xa / xb and velocities va / vb, added into dfa / dfb.
    static void add_dforces(const std::vector<Spring>& springs, std::span<const Vec3> xa, std::span<const Vec3> va,
                            std::span<const Vec3> xb, std::span<const Vec3> vb, std::span<const Vec3> dxa,
                            std::span<const Vec3> dxb, std::span<Vec3> dfa, std::span<Vec3> dfb, double k);

    [[nodiscard]] const std::vector<Spring>& springs() const noexcept { return springs_; }
    /// The block-parallel tasks of its springs (and their serial loop).
    [[nodiscard]] const SpringTasks& tasks() const noexcept { return tasks_; }
    [[nodiscard]] MechanicalObject<Vec3Types>& state1() const noexcept { return *s1_; }
    [[nodiscard]] MechanicalObject<Vec3Types>& state2() const noexcept { return *s2_; }

    /// The forces of `springs` (the serial loop) added into fa / fb (fa and fb may be the same vector).
    static void add_forces(const std::vector<Spring>& springs, std::span<const Vec3> xa, std::span<const Vec3> va,
                           std::span<const Vec3> xb, std::span<const Vec3> vb, std::span<Vec3> fa, std::span<Vec3> fb);

private:
    std::vector<Spring> springs_;
    MechanicalObject<Vec3Types>* s1_ = nullptr;
    MechanicalObject<Vec3Types>* s2_ = nullptr;
    SpringTasks tasks_;
};

}  // namespace settee::sim
