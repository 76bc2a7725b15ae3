// ContactMapping (contact_mapping.hpp).
#include "settee/sim/collision/contact_mapping.hpp"

#include <algorithm>

#include "settee/sim/collision/penalty_contact_force_field.hpp"
#include "settee/sim/core/node.hpp"

namespace settee::sim {

namespace {

const ContactEnd& end_of(const Contact& c, bool first) { return first ? c.end1 : c.end2; }

/// The pair's entry of the pipeline's response contacts: what every task of the mapping reads.
runtime::DataHandle responses_of(StepBuilder& sb, const ModelPair& p) {
    return sb.storage("collision.responses", *p.responses).sub(p.index, p.index + 1);
}

}  // namespace

void ContactMapping::apply(std::span<const Contact> contacts, bool first, std::span<const Vec3> in, std::span<Vec3> out) {
    const std::size_t n = std::min(contacts.size(), out.size());
    // ContactEnd::at, the sum the force field evaluated before it had contact points of its own.
    for (std::size_t j = 0; j < n; ++j) out[j] = end_of(contacts[j], first).at(in);
    for (std::size_t j = n; j < out.size(); ++j) out[j].setZero();
}

void ContactMapping::add_jt(std::span<const Contact> contacts, bool first, std::span<const Vec3> out, std::span<Vec3> in) {
    const std::size_t n = std::min(contacts.size(), out.size());
    for (std::size_t j = 0; j < n; ++j) {
        const ContactEnd& e = end_of(contacts[j], first);
        for (std::uint8_t k = 0; k < e.count; ++k) in[e.point[k]] += e.weight[k] * out[j];
    }
}

void ContactMapping::emit_apply(StepBuilder& sb) {
    const runtime::DataHandle r = responses_of(sb, *pair_);
    const runtime::DataHandle xi = sb.coord(*in_, vec::position), vi = sb.deriv(*in_, vec::velocity);
    const runtime::DataHandle xo = sb.coord(*out_, vec::position), vo = sb.deriv(*out_, vec::velocity);
    const bool first = first_;
    sb.graph()
        .emit(StepBuilder::qualified(*this) + ".apply",
              [r, xi, vi, xo, vo, first](runtime::TaskContext& ctx) {
                  const std::vector<Contact>& c = ctx.data<const ContactBlock>(r)[0].contacts;
                  apply(c, first, ctx.data<const Vec3>(xi), ctx.data<Vec3>(xo));
                  apply(c, first, ctx.data<const Vec3>(vi), ctx.data<Vec3>(vo));
              })
        .read(r)
        .read(xi)
        .read(vi)
        .write(xo)
        .write(vo)
        .category("mapping");
}

void ContactMapping::emit_apply_j(StepBuilder& sb, int id) {
    const runtime::DataHandle r = responses_of(sb, *pair_);
    const runtime::DataHandle di = sb.deriv(*in_, id), dout = sb.deriv(*out_, id);
    const bool first = first_;
    sb.graph()
        .emit(StepBuilder::qualified(*this) + ".applyJ",
              [r, di, dout, first](runtime::TaskContext& ctx) {
                  apply(ctx.data<const ContactBlock>(r)[0].contacts, first, ctx.data<const Vec3>(di), ctx.data<Vec3>(dout));
              })
        .read(r)
        .read(di)
        .write(dout)
        .category("mapping");
}

void ContactMapping::emit_apply_jt(StepBuilder& sb, int id) {
    const runtime::DataHandle r = responses_of(sb, *pair_);
    const runtime::DataHandle di = sb.deriv(*in_, id), dout = sb.deriv(*out_, id);
    const bool first = first_;
    sb.graph()
        .emit(StepBuilder::qualified(*this) + ".applyJT",
              [r, di, dout, first](runtime::TaskContext& ctx) {
                  add_jt(ctx.data<const ContactBlock>(r)[0].contacts, first, ctx.data<const Vec3>(dout), ctx.data<Vec3>(di));
              })
        .read(r)
        .read(dout)
        .accumulate(di)
        .category("mapping");
}

bool is_contact_state(const BaseMechanicalState& s) {
    if (!s.node()) return false;
    for (const Object* o : s.node()->objects())
        if (const auto* m = dynamic_cast<const ContactMapping*>(o); m && &m->output() == &s) return true;
    return false;
}

}  // namespace settee::sim
