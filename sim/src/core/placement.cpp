// Placement (placement.hpp).
#include "settee/sim/core/placement.hpp"

namespace settee::sim {

Placement::Placement(Object& owner)
    : translation(owner, "translation", Vec3::Zero()),
      rotation(owner, "rotation", Vec3::Zero(), "degrees"),
      scale3d(owner, "scale3d", Vec3::Ones()),
      dx(owner, "dx", 0.0),
      dy(owner, "dy", 0.0),
      dz(owner, "dz", 0.0),
      rx(owner, "rx", 0.0),
      ry(owner, "ry", 0.0),
      rz(owner, "rz", 0.0),
      scale(owner, "scale", 1.0),
      sx(owner, "sx", 1.0),
      sy(owner, "sy", 1.0),
      sz(owner, "sz", 1.0) {}

Vec3 Placement::effective_translation() const {
    Vec3 t = *translation;
    if (dx.is_set()) t.x() = *dx;
    if (dy.is_set()) t.y() = *dy;
    if (dz.is_set()) t.z() = *dz;
    return t;
}

Vec3 Placement::effective_rotation() const {
    Vec3 r = *rotation;
    if (rx.is_set()) r.x() = *rx;
    if (ry.is_set()) r.y() = *ry;
    if (rz.is_set()) r.z() = *rz;
    return r;
}

Vec3 Placement::effective_scale() const {
    Vec3 s = *scale3d;
    if (scale.is_set()) s = Vec3::Constant(*scale);
    if (sx.is_set()) s.x() = *sx;
    if (sy.is_set()) s.y() = *sy;
    if (sz.is_set()) s.z() = *sz;
    return s;
}

Vec3 Placement::apply(const Vec3& p) const {
    return rotation_from_degrees(effective_rotation()) * p.cwiseProduct(effective_scale()) + effective_translation();
}

RigidCoord Placement::apply(const RigidCoord& c) const {
    const Quat q = rotation_from_degrees(effective_rotation());
    return RigidCoord{q * c.center.cwiseProduct(effective_scale()) + effective_translation(), (q * c.orientation).normalized()};
}

}  // namespace settee::sim
