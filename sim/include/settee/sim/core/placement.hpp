// settee/sim/core/placement.hpp — SOFA's per-object initial transform, as MechanicalObject and
// the visual models (OglModel) read it from a scene.
//
// Fields: `translation` / `dx dy dz`, `rotation` / `rx ry rz` (degrees; q = qz(rz) qy(ry) qx(rx):
// X first, then Y, then Z, fixed axes), `scale3d` / `scale` / `sx sy sz`. A per-axis attribute
// overrides the matching component of its vector field; `scale` sets all three before sx, sy,
// sz. The owner applies it once, at init: scale, rotate, translate (apply()).
#pragma once

#include "settee/sim/core/field.hpp"
#include "settee/sim/core/object.hpp"
#include "settee/sim/core/types.hpp"

namespace settee::sim {

/// The transform fields of one object (registered on it: they read as its own attributes).
class Placement {
public:
    explicit Placement(Object& owner);
    Placement(const Placement&) = delete;
    Placement& operator=(const Placement&) = delete;

    Field<Vec3> translation;
    Field<Vec3> rotation;
    Field<Vec3> scale3d;
    Field<double> dx, dy, dz;
    Field<double> rx, ry, rz;
    Field<double> scale, sx, sy, sz;

    /// The transform after the per-axis attributes are folded in.
    [[nodiscard]] Vec3 effective_translation() const;
    [[nodiscard]] Vec3 effective_rotation() const;
    [[nodiscard]] Vec3 effective_scale() const;

    /// p scaled, then rotated, then translated.
    [[nodiscard]] Vec3 apply(const Vec3& p) const;
    /// A rigid frame: its centre as a point, its orientation turned by the rotation.
    [[nodiscard]] RigidCoord apply(const RigidCoord& c) const;
};

}  // namespace settee::sim
