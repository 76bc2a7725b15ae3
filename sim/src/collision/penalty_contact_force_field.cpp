// PenaltyContactForceField (penalty_contact_force_field.hpp).
#include "settee/sim/collision/penalty_contact_force_field.hpp"

#include <algorithm>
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

/// The contacts that have a slot: all of them but for a detection that found more than the
/// capacity, whose contacts no task of this graph reads (the rebuild comes first).
std::size_t slots(std::span<const Contact> contacts, std::size_t capacity) { return std::min(contacts.size(), capacity); }

}  // namespace

void PenaltyContactForceField::add_forces(const ModelPair& pair, std::span<const Contact> contacts,
                                          std::span<const Vec3> x1, std::span<const Vec3> x2, std::span<Vec3> f1,
                                          std::span<Vec3> f2) {
    const std::size_t n = slots(contacts, std::min(x1.size(), x2.size()));
    for (std::size_t j = 0; j < n; ++j) {
        const Contact& c = contacts[j];
        const Law l = law(pair, c);
        const double pen = l.d - (x2[j] - x1[j]).dot(c.normal);
        if (!(pen > 0)) continue;
        const Vec3 f = (l.ks * pen) * c.normal;
        if (!f1.empty()) f1[j] += -f;
        if (!f2.empty()) f2[j] += f;
    }
}

bool PenaltyContactForceField::acts_on(const BaseMechanicalState& s) const {
    return (&s == c1_ && *pair_->first->simulated) || (&s == c2_ && *pair_->second->simulated);
}

void PenaltyContactForceField::emit_add_force(StepBuilder& sb) {
    ModelPair& p = *pair_;
    const bool s1 = *p.first->simulated, s2 = *p.second->simulated;
    const runtime::DataHandle contacts = sb.storage("collision.responses", *p.responses).sub(p.index, p.index + 1);
    const runtime::DataHandle x1 = sb.coord(*c1_, vec::position), x2 = sb.coord(*c2_, vec::position);
    const runtime::DataHandle f1 = s1 ? sb.deriv(*c1_, vec::force) : runtime::DataHandle{};
    const runtime::DataHandle f2 = s2 ? sb.deriv(*c2_, vec::force) : runtime::DataHandle{};
    const ModelPair* pp = pair_;
    runtime::TaskBuilder t = sb.graph().emit(StepBuilder::qualified(*this) + ".addForce", [pp, contacts, x1, x2, f1, f2](
                                                                                              runtime::TaskContext& ctx) {
        add_forces(*pp, ctx.data<const ContactBlock>(contacts)[0].contacts, ctx.data<const Vec3>(x1),
                   ctx.data<const Vec3>(x2), f1.valid() ? ctx.data<Vec3>(f1) : std::span<Vec3>{},
                   f2.valid() ? ctx.data<Vec3>(f2) : std::span<Vec3>{});
    });
    t.read(contacts).read(x1).read(x2).category("force");
    if (f1.valid()) t.accumulate(f1);
    if (f2.valid()) t.accumulate(f2);
}

void PenaltyContactForceField::emit_add_dforce(StepBuilder& sb, int dx, int df, StepFactor k_factor) {
    ModelPair& p = *pair_;
    const bool s1 = *p.first->simulated, s2 = *p.second->simulated;
    const runtime::DataHandle contacts = sb.storage("collision.responses", *p.responses).sub(p.index, p.index + 1);
    const runtime::DataHandle x1 = sb.coord(*c1_, vec::position), x2 = sb.coord(*c2_, vec::position);
    runtime::DataHandle d1, d2, o1, o2;
    if (s1) {
        d1 = sb.deriv(*c1_, dx);
        o1 = sb.deriv(*c1_, df);
    }
    if (s2) {
        d2 = sb.deriv(*c2_, dx);
        o2 = sb.deriv(*c2_, df);
    }
    const ModelPair* pp = pair_;
    runtime::TaskBuilder t = sb.graph().emit(
        StepBuilder::qualified(*this) + ".addDForce",
        [pp, contacts, x1, x2, d1, d2, o1, o2, k_factor](runtime::TaskContext& ctx) {
            const double k = k_factor.at(ctx.params<const StepParams>().dt);
            const auto xs1 = ctx.data<const Vec3>(x1), xs2 = ctx.data<const Vec3>(x2);
            const std::span<const Vec3> dx1 = d1.valid() ? ctx.data<const Vec3>(d1) : std::span<const Vec3>{};
            const std::span<const Vec3> dx2 = d2.valid() ? ctx.data<const Vec3>(d2) : std::span<const Vec3>{};
            const std::span<Vec3> df1 = o1.valid() ? ctx.data<Vec3>(o1) : std::span<Vec3>{};
            const std::span<Vec3> df2 = o2.valid() ? ctx.data<Vec3>(o2) : std::span<Vec3>{};
            const std::span<const Contact> cs = ctx.data<const ContactBlock>(contacts)[0].contacts;
            const std::size_t n = slots(cs, std::min(xs1.size(), xs2.size()));
            for (std::size_t j = 0; j < n; ++j) {
                const Contact& c = cs[j];
                const Law l = law(*pp, c);
                const double pen = l.d - (xs2[j] - xs1[j]).dot(c.normal);
                if (!(pen > 0)) continue;
                Vec3 du = Vec3::Zero();
                if (!dx2.empty()) du += dx2[j];
                if (!dx1.empty()) du -= dx1[j];
                const Vec3 dforce = (k * l.ks * du.dot(c.normal)) * c.normal;
                if (!df1.empty()) df1[j] += dforce;
                if (!df2.empty()) df2[j] += -dforce;
            }
        });
    t.read(contacts).read(x1).read(x2).category("force");
    if (d1.valid()) t.read(d1).accumulate(o1);
    if (d2.valid()) t.read(d2).accumulate(o2);
}

}  // namespace settee::sim
