// UniformMass (uniform_mass.hpp).
#include "settee/sim/mass/uniform_mass.hpp"

#include <cmath>
#include <string>

namespace settee::sim {

void UniformMass::init(Scene&) {
    state_ = &vec3_state_of(*this);
    const double n = static_cast<double>(state_->size());
    if (total_mass.is_set())
        point_mass_ = *total_mass / n;
    else if (vertex_mass.is_set())
        point_mass_ = *vertex_mass;
    else
        throw error("set totalMass or vertexMass");
    if (!(point_mass_ > 0) || !std::isfinite(point_mass_))
        throw error("the mass of a point must be positive, got " + std::to_string(point_mass_));
}

void UniformMass::emit_add_force(StepBuilder& sb) {
    MechanicalObject<Vec3Types>& s = *state_;
    const runtime::DataHandle f = sb.deriv(s, vec::force);
    const std::uint64_t nb = sb.blocks(s.size());
    const double m = point_mass_;
    const std::string name = StepBuilder::qualified(*this) + ".addGravity";
    for (std::uint64_t b = 0; b < nb; ++b) {
        const runtime::DataHandle fb = f.block(b, nb);
        sb.graph()
            .emit(name, [fb, m](runtime::TaskContext& ctx) {
                const Vec3 mg = m * ctx.params<const StepParams>().gravity;
                for (Vec3& v : ctx.data<Vec3>(fb)) v += mg;
            })
            .accumulate(fb)
            .category("force");
    }
}

void UniformMass::emit_acc_from_f(StepBuilder& sb, int force, int acc) {
    MechanicalObject<Vec3Types>& s = *state_;
    const runtime::DataHandle f = sb.deriv(s, force), a = sb.deriv(s, acc);
    const std::uint64_t nb = sb.blocks(s.size());
    const double inv = 1.0 / point_mass_;
    const std::string name = StepBuilder::qualified(*this) + ".accFromF";
    for (std::uint64_t b = 0; b < nb; ++b) {
        const runtime::DataHandle fb = f.block(b, nb), ab = a.block(b, nb);
        sb.graph()
            .emit(name, [fb, ab, inv](runtime::TaskContext& ctx) {
                const auto fs = ctx.data<const Vec3>(fb);
                const auto as = ctx.data<Vec3>(ab);
                for (std::size_t i = 0; i < fs.size(); ++i) as[i] = fs[i] * inv;
            })
            .read(fb)
            .write(ab)
            .category("mass");
    }
}

void UniformMass::emit_add_mdx(StepBuilder& sb, int dx, int df, StepFactor m_factor) {
    MechanicalObject<Vec3Types>& s = *state_;
    const runtime::DataHandle d = sb.deriv(s, dx), out = sb.deriv(s, df);
    const std::uint64_t nb = sb.blocks(s.size());
    const double m = point_mass_;
    const std::string name = StepBuilder::qualified(*this) + ".addMDx";
    for (std::uint64_t b = 0; b < nb; ++b) {
        const runtime::DataHandle db = d.block(b, nb), ob = out.block(b, nb);
        sb.graph()
            .emit(name, [db, ob, m, m_factor](runtime::TaskContext& ctx) {
                const double k = m * m_factor.at(ctx.params<const StepParams>().dt);
                const auto ds = ctx.data<const Vec3>(db);
                const auto os = ctx.data<Vec3>(ob);
                for (std::size_t i = 0; i < ds.size(); ++i) os[i] += k * ds[i];
            })
            .read(db)
            .accumulate(ob)
            .category("mass");
    }
}

}  // namespace settee::sim
