// PlaneForceField (plane_force_field.hpp).
#include "settee/sim/forcefield/plane_force_field.hpp"

namespace settee::sim {

void PlaneForceField::init(Scene&) {
    state_ = &vec3_state_of(*this);
    const double len = normal->norm();
    if (!(len > 0)) throw error("field 'normal' must not be zero");
    n_ = *normal / len;
}

void PlaneForceField::add_forces(std::span<const Vec3> x, std::span<const Vec3> v, std::span<Vec3> f) const {
    const double k = *stiffness, c = *damping, dd = *d, cap = *max_force;
    for (std::size_t i = 0; i < x.size(); ++i) {
        const double dist = x[i].dot(n_) - dd;
        if (dist >= 0 && !*bilateral) continue;
        Vec3 force = -k * dist * n_ + c * dist * v[i];
        if (cap > 0 && force.norm() > cap) force *= cap / force.norm();
        f[i] += force;
    }
}

void PlaneForceField::emit_add_force(StepBuilder& sb) {
    MechanicalObject<Vec3Types>& s = *state_;
    const runtime::DataHandle x = sb.coord(s, vec::position), v = sb.deriv(s, vec::velocity), f = sb.deriv(s, vec::force);
    const std::uint64_t nb = sb.blocks(s.size());
    const std::string name = StepBuilder::qualified(*this) + ".addForce";
    for (std::uint64_t b = 0; b < nb; ++b) {
        const runtime::DataHandle xb = x.block(b, nb), vb = v.block(b, nb), fb = f.block(b, nb);
        sb.graph()
            .emit(name, [this, xb, vb, fb](runtime::TaskContext& ctx) {
                add_forces(ctx.data<const Vec3>(xb), ctx.data<const Vec3>(vb), ctx.data<Vec3>(fb));
            })
            .read(xb)
            .read(vb)
            .accumulate(fb)
            .category("force");
    }
}

}  // namespace settee::sim
