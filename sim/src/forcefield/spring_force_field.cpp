// SpringForceField (spring_force_field.hpp).
#include "settee/sim/forcefield/spring_force_field.hpp"

#include <string>

#include "settee/sim/core/scene.hpp"

namespace settee::sim {

void SpringForceField::init(Scene& scene) {
    s1_ = object1->empty() ? &vec3_state_of(*this) : &scene.link<MechanicalObject<Vec3Types>>(*this, "object1", *object1);
    s2_ = object2->empty() ? s1_ : &scene.link<MechanicalObject<Vec3Types>>(*this, "object2", *object2);
    springs_.clear();
    const std::vector<double>& sp = *spring;
    if (sp.size() % 5 != 0)
        throw error("field 'spring': " + std::to_string(sp.size()) + " numbers are not groups of 'i j ks kd L0'");
    const auto index = [&](double v, const char* field, std::size_t n) {
        if (v < 0 || v != static_cast<double>(static_cast<std::uint32_t>(v)) || v >= static_cast<double>(n))
            throw error(std::string("field '") + field + "': index " + std::to_string(v) + " is not a point of a " +
                        std::to_string(n) + "-point state");
        return static_cast<std::uint32_t>(v);
    };
    for (std::size_t i = 0; i < sp.size(); i += 5)
        springs_.push_back({index(sp[i], "spring", s1_->size()), index(sp[i + 1], "spring", s2_->size()), sp[i + 2],
                            sp[i + 3], sp[i + 4]});
    const std::vector<unsigned>& i1 = *indices1;
    const std::vector<unsigned>& i2 = *indices2;
    if (i1.size() != i2.size())
        throw error("indices1 has " + std::to_string(i1.size()) + " entries, indices2 " + std::to_string(i2.size()));
    const std::vector<double>& len = *lengths;
    if (!len.empty() && len.size() != 1 && len.size() != i1.size())
        throw error("lengths has " + std::to_string(len.size()) + " entries for " + std::to_string(i1.size()) + " springs");
    for (std::size_t k = 0; k < i1.size(); ++k) {
        const std::uint32_t a = index(i1[k], "indices1", s1_->size());
        const std::uint32_t b = index(i2[k], "indices2", s2_->size());
        const double rest = len.empty() ? (s2_->position->at(b) - s1_->position->at(a)).norm()
                                        : len[len.size() == 1 ? 0 : k];
        springs_.push_back({a, b, *stiffness, *damping, rest});
    }
}

void SpringForceField::add_forces(const std::vector<Spring>& springs, std::span<const Vec3> xa, std::span<const Vec3> va,
                                  std::span<const Vec3> xb, std::span<const Vec3> vb, std::span<Vec3> fa,
                                  std::span<Vec3> fb) {
    for (const Spring& s : springs) {
        const Vec3 u = xb[s.b] - xa[s.a];
        const double d = u.norm();
        if (d < 1e-9) continue;
        const Vec3 n = u / d;
        const Vec3 force = (s.ks * (d - s.rest) + s.kd * (vb[s.b] - va[s.a]).dot(n)) * n;
        fa[s.a] += force;
        fb[s.b] -= force;
    }
}

void SpringForceField::emit_add_force(StepBuilder& sb) {
    const runtime::DataHandle x1 = sb.coord(*s1_, vec::position), v1 = sb.deriv(*s1_, vec::velocity);
    const runtime::DataHandle f1 = sb.deriv(*s1_, vec::force);
    const runtime::DataHandle x2 = sb.coord(*s2_, vec::position), v2 = sb.deriv(*s2_, vec::velocity);
    const runtime::DataHandle f2 = sb.deriv(*s2_, vec::force);
    const bool same = s1_ == s2_;
    runtime::TaskBuilder t = sb.graph().emit(
        StepBuilder::qualified(*this) + ".addForce", [this, x1, v1, f1, x2, v2, f2, same](runtime::TaskContext& ctx) {
            const auto fa = ctx.data<Vec3>(f1);
            add_forces(springs_, ctx.data<const Vec3>(x1), ctx.data<const Vec3>(v1), ctx.data<const Vec3>(x2),
                       ctx.data<const Vec3>(v2), fa, same ? fa : ctx.data<Vec3>(f2));
        });
    t.read(x1).read(v1).accumulate(f1).category("force");
    if (!same) t.read(x2).read(v2).accumulate(f2);
}

void SpringForceField::add_dforces(const std::vector<Spring>& springs, std::span<const Vec3> xa, std::span<const Vec3> va,
                                   std::span<const Vec3> xb, std::span<const Vec3> vb, std::span<const Vec3> dxa,
                                   std::span<const Vec3> dxb, std::span<Vec3> dfa, std::span<Vec3> dfb, double k) {
    for (const Spring& s : springs) {
        const Vec3 u = xb[s.b] - xa[s.a];
        const double d = u.norm();
        if (d < 1e-9) continue;
        const Vec3 n = u / d;
        // The spring's whole force intensity, damping included (see the header).
        const double f_over_d = (s.ks * (d - s.rest) + s.kd * (vb[s.b] - va[s.a]).dot(n)) / d;
        const Vec3 ddx = dxb[s.b] - dxa[s.a];
        // K_s ddx = (ks - f/d) n (n . ddx) + (f/d) ddx
        const Vec3 dforce = k * ((s.ks - f_over_d) * n.dot(ddx) * n + f_over_d * ddx);
        dfa[s.a] += dforce;
        dfb[s.b] -= dforce;
    }
}

void SpringForceField::emit_add_dforce(StepBuilder& sb, int dx, int df, StepFactor k_factor) {
    const runtime::DataHandle x1 = sb.coord(*s1_, vec::position), d1 = sb.deriv(*s1_, dx), o1 = sb.deriv(*s1_, df);
    const runtime::DataHandle x2 = sb.coord(*s2_, vec::position), d2 = sb.deriv(*s2_, dx), o2 = sb.deriv(*s2_, df);
    const runtime::DataHandle v1 = sb.deriv(*s1_, vec::velocity), v2 = sb.deriv(*s2_, vec::velocity);
    const bool same = s1_ == s2_;
    runtime::TaskBuilder t = sb.graph().emit(
        StepBuilder::qualified(*this) + ".addDForce",
        [this, x1, v1, d1, o1, x2, v2, d2, o2, same, k_factor](runtime::TaskContext& ctx) {
            const double k = k_factor.at(ctx.params<const StepParams>().dt);
            const auto dfa = ctx.data<Vec3>(o1);
            add_dforces(springs_, ctx.data<const Vec3>(x1), ctx.data<const Vec3>(v1), ctx.data<const Vec3>(x2),
                        ctx.data<const Vec3>(v2), ctx.data<const Vec3>(d1), ctx.data<const Vec3>(d2), dfa,
                        same ? dfa : ctx.data<Vec3>(o2), k);
        });
    t.read(x1).read(v1).read(d1).accumulate(o1).category("force");
    if (!same) t.read(x2).read(v2).read(d2).accumulate(o2);
}

}  // namespace settee::sim
