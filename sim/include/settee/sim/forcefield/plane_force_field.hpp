// settee/sim/forcefield/plane_force_field.hpp — PlaneForceField: a penalty half-space.
//
// `normal` (0 1 0), `d` (0), `stiffness` (500), `damping` (5), `bilateral` (false),
// `maxForce` (0 = none). For each point with dist = x.n - d < 0 (or any point when bilateral):
//   f += -stiffness dist n + damping dist v     (SOFA's law, damping along v, scaled by dist)
// and with maxForce > 0 the force's norm is clamped to it. Per block of points. Its stiffness
// for implicit solvers is -stiffness n n^T on the points below the plane (all when bilateral).
//
// The normal is used as written, not normalised: a normal of length L scales distances by L and
// forces by L^2. That is what SOFA computes: its reference trajectory of TutorialBasicCube
// (a floor with normal "0 -0.2 1") is followed to 2e-10 with the normal as given, and departs
// at the first contact (regression error 5e-3) with a normalised one.
#pragma once

#include "settee/sim/core/field.hpp"
#include "settee/sim/mechanics/behavior.hpp"

namespace settee::sim {

class PlaneForceField final : public ForceField {
public:
    Field<Vec3> normal{*this, "normal", Vec3(0, 1, 0)};
    Field<double> d{*this, "d", 0.0};
    Field<double> stiffness{*this, "stiffness", 500.0};
    Field<double> damping{*this, "damping", 5.0};
    Field<bool> bilateral{*this, "bilateral", false};
    Field<double> max_force{*this, "maxForce", 0.0};
    Field<bool> show_plane{*this, "showPlane", false, "display only"};

    void init(Scene& scene) override;
    void emit_add_force(StepBuilder& sb) override;
    void emit_add_dforce(StepBuilder& sb, int dx, int df, StepFactor k_factor) override;

    /// The plane's forces on points `x` with velocities `v`, added into `f`.
    void add_forces(std::span<const Vec3> x, std::span<const Vec3> v, std::span<Vec3> f) const;

private:
    MechanicalObject<Vec3Types>* state_ = nullptr;
    Vec3 n_ = Vec3::UnitY();
};

}  // namespace settee::sim
