// PenaltyContactForceField (penalty_contact_force_field.hpp).
#include "settee/sim/collision/penalty_contact_force_field.hpp"

#include <string>

#include "settee/sim/collision/collision_model.hpp"

namespace settee::sim {

namespace {

struct Law {
    double d, ks;
};

Law law(const ModelPair& pair, const Contact& c) {
    const double d = pair.contact_distance + c.end1.radius + c.end2.radius;
    double ks = *pair.first->contact_stiffness * *pair.second->contact_stiffness;
    if (d != 0) ks /= d;
    return {d, ks};
}

void spread(const ContactEnd& e, const Vec3& f, std::span<Vec3> out) {
    for (std::uint8_t k = 0; k < e.count; ++k) out[e.point[k]] += e.weight[k] * f;
}

}  // namespace

void PenaltyContactForceField::add_forces(const ModelPair& pair, std::span<const ContactBlock> blocks,
                                          std::span<const Vec3> x1, std::span<const Vec3> x2, std::span<Vec3> f1,
                                          std::span<Vec3> f2) {
    for (const ContactBlock& b : blocks)
        for (const Contact& c : b.contacts) {
            const Law l = law(pair, c);
            const double pen = l.d - (c.end2.at(x2) - c.end1.at(x1)).dot(c.normal);
            if (!(pen > 0)) continue;
            const Vec3 f = (l.ks * pen) * c.normal;
            if (!f1.empty()) spread(c.end1, -f, f1);
            if (!f2.empty()) spread(c.end2, f, f2);
        }
}

void PenaltyContactForceField::emit_add_force(StepBuilder& sb) {
    ModelPair& p = *pair_;
    const bool s1 = *p.first->simulated, s2 = *p.second->simulated;
    const runtime::DataHandle blocks = sb.storage("collision.responses", *p.responses).sub(p.index, p.index + 1);
    const runtime::DataHandle x1 = sb.coord(p.first->state(), vec::position), x2 = sb.coord(p.second->state(), vec::position);
    const runtime::DataHandle f1 = s1 ? sb.deriv(p.first->state(), vec::force) : runtime::DataHandle{};
    const runtime::DataHandle f2 = s2 ? sb.deriv(p.second->state(), vec::force) : runtime::DataHandle{};
    // A pair on one state (self-collision): one buffer behind both ends, declared once.
    const bool one_state = &p.first->state() == &p.second->state();
    const ModelPair* pp = pair_;
    runtime::TaskBuilder t = sb.graph().emit(StepBuilder::qualified(*this) + ".addForce", [pp, blocks, x1, x2, f1, f2](
                                                                                              runtime::TaskContext& ctx) {
        add_forces(*pp, ctx.data<const ContactBlock>(blocks), ctx.data<const Vec3>(x1), ctx.data<const Vec3>(x2),
                   f1.valid() ? ctx.data<Vec3>(f1) : std::span<Vec3>{}, f2.valid() ? ctx.data<Vec3>(f2) : std::span<Vec3>{});
    });
    t.read(blocks).read(x1).category("force");
    if (!one_state) t.read(x2);
    if (f1.valid()) t.accumulate(f1);
    if (f2.valid() && !(one_state && f1.valid())) t.accumulate(f2);
}

void PenaltyContactForceField::emit_add_dforce(StepBuilder& sb, int dx, int df, StepFactor k_factor) {
    ModelPair& p = *pair_;
    const bool s1 = *p.first->simulated, s2 = *p.second->simulated;
    const runtime::DataHandle blocks = sb.storage("collision.responses", *p.responses).sub(p.index, p.index + 1);
    const runtime::DataHandle x1 = sb.coord(p.first->state(), vec::position), x2 = sb.coord(p.second->state(), vec::position);
    runtime::DataHandle d1, d2, o1, o2;
    if (s1) {
        d1 = sb.deriv(p.first->state(), dx);
        o1 = sb.deriv(p.first->state(), df);
    }
    if (s2) {
        d2 = sb.deriv(p.second->state(), dx);
        o2 = sb.deriv(p.second->state(), df);
    }
    const bool one_state = &p.first->state() == &p.second->state();
    const ModelPair* pp = pair_;
    runtime::TaskBuilder t = sb.graph().emit(
        StepBuilder::qualified(*this) + ".addDForce", [pp, blocks, x1, x2, d1, d2, o1, o2, k_factor](runtime::TaskContext& ctx) {
            const double k = k_factor.at(ctx.params<const StepParams>().dt);
            const auto xs1 = ctx.data<const Vec3>(x1), xs2 = ctx.data<const Vec3>(x2);
            const std::span<const Vec3> dx1 = d1.valid() ? ctx.data<const Vec3>(d1) : std::span<const Vec3>{};
            const std::span<const Vec3> dx2 = d2.valid() ? ctx.data<const Vec3>(d2) : std::span<const Vec3>{};
            const std::span<Vec3> df1 = o1.valid() ? ctx.data<Vec3>(o1) : std::span<Vec3>{};
            const std::span<Vec3> df2 = o2.valid() ? ctx.data<Vec3>(o2) : std::span<Vec3>{};
            for (const ContactBlock& b : ctx.data<const ContactBlock>(blocks))
                for (const Contact& c : b.contacts) {
                    const Law l = law(*pp, c);
                    const double pen = l.d - (c.end2.at(xs2) - c.end1.at(xs1)).dot(c.normal);
                    if (!(pen > 0)) continue;
                    Vec3 du = Vec3::Zero();
                    if (!dx2.empty()) du += c.end2.at(dx2);
                    if (!dx1.empty()) du -= c.end1.at(dx1);
                    const Vec3 dforce = (k * l.ks * du.dot(c.normal)) * c.normal;
                    if (!df1.empty()) spread(c.end1, dforce, df1);
                    if (!df2.empty()) spread(c.end2, -dforce, df2);
                }
        });
    t.read(blocks).read(x1).category("force");
    if (!one_state) t.read(x2);
    if (d1.valid()) t.read(d1).accumulate(o1);
    if (d2.valid() && !(one_state && d1.valid())) t.read(d2).accumulate(o2);
}

}  // namespace settee::sim
