// PlaneForceField (plane_force_field.hpp).
#include "settee/sim/forcefield/plane_force_field.hpp"

namespace settee::sim {

void PlaneForceField::init(Scene&) {
    state_ = &vec3_state_of(*this);
    if (!(normal->norm() > 0)) throw error("field 'normal' must not be zero");
    n_ = *normal;  // as given: SOFA does not normalise it (see the header)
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

void PlaneForceField::emit_add_dforce(StepBuilder& sb, int dx, int df, StepFactor k_factor) {
    MechanicalObject<Vec3Types>& s = *state_;
    const runtime::DataHandle x = sb.coord(s, vec::position), dxh = sb.deriv(s, dx), o = sb.deriv(s, df);
    const std::uint64_t nb = sb.blocks(s.size());
    const std::string name = StepBuilder::qualified(*this) + ".addDForce";
    for (std::uint64_t b = 0; b < nb; ++b) {
        const runtime::DataHandle xb = x.block(b, nb), db = dxh.block(b, nb), ob = o.block(b, nb);
        sb.graph()
            .emit(name, [this, xb, db, ob, k_factor](runtime::TaskContext& ctx) {
                const double k = k_factor.at(ctx.params<const StepParams>().dt) * *stiffness;
                const auto xs = ctx.data<const Vec3>(xb);
                const auto ds = ctx.data<const Vec3>(db);
                const auto os = ctx.data<Vec3>(ob);
                for (std::size_t i = 0; i < xs.size(); ++i) {
                    const double dist = xs[i].dot(n_) - *this->d;
                    if (dist >= 0 && !*bilateral) continue;
                    os[i] -= k * n_.dot(ds[i]) * n_;
                }
            })
            .read(xb)
            .read(db)
            .accumulate(ob)
            .category("force");
    }
}

}  // namespace settee::sim
