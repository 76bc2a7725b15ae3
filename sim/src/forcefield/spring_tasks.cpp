// SpringTasks (spring_tasks.hpp).
#include "settee/sim/forcefield/spring_tasks.hpp"

#include <algorithm>
#include <array>
#include <limits>
#include <type_traits>

namespace settee::sim {

namespace {

constexpr std::uint32_t kDirect = std::numeric_limits<std::uint32_t>::max();  // no slot: b in a's block

/// Blocks of n points at `block_size` (StepBuilder::blocks).
std::uint64_t blocks_of(std::uint64_t n, std::size_t block_size) { return n == 0 ? 1 : (n + block_size - 1) / block_size; }
/// The block of point i among nb nearly equal blocks over n (DataHandle::block's split).
std::uint64_t block_of(std::uint64_t i, std::uint64_t n, std::uint64_t nb) {
    const std::uint64_t q = n / nb, r = n % nb, big = r * (q + 1);
    return i < big ? i / (q + 1) : r + (i - big) / q;
}

}  // namespace

struct SpringTasks::Plan {
    std::size_t block_size = 0;
    bool same = true;
    std::uint64_t na = 0, nb = 0;    ///< points of state a, of state b
    std::uint64_t nba = 0, nbb = 0;  ///< their blocks
    std::vector<std::uint32_t> own_start, own;         ///< per block of a: its springs, ascending
    std::vector<std::uint32_t> slot_of;                ///< per spring: its slot in B, or kDirect
    std::vector<std::uint32_t> slot_start;             ///< per block of a: its first slot
    std::vector<std::uint32_t> a_lo, a_hi, b_lo, b_hi;  ///< per block of a: points its springs read
    std::vector<std::uint32_t> in_start, in_slot;      ///< per point of b: slots into it, ascending s
    std::uint32_t slots = 0;

    /// own(k): springs of block k, F from `force(e, s)` (e: the spring's index in `own`, where
    /// its SpringLinear is), into fa (starting at point fa0) and B (starting at slot c0).
    template <class Force>
    void own_block(const std::vector<Spring>& sp, std::uint64_t k, const Force& force, std::span<Vec3> fa,
                   std::uint32_t fa0, std::span<Vec3> cross, std::uint32_t c0) const {
        for (std::uint32_t e = own_start[k]; e < own_start[k + 1]; ++e) {
            const std::uint32_t s = own[e];
            const Vec3 f = force(e, s);
            fa[sp[s].a - fa0] += f;
            if (slot_of[s] == kDirect)
                fa[sp[s].b - fa0] -= f;
            else
                cross[slot_of[s] - c0] = -f;  // added later: o + (-f) has the bits of o - f
        }
    }
    /// incoming: points [p0, p1) of b (fb starting at p0) get their slots of B (starting at c0).
    void incoming_block(std::uint32_t p0, std::uint32_t p1, std::span<Vec3> fb, std::span<const Vec3> cross,
                        std::uint32_t c0) const {
        for (std::uint32_t i = p0; i < p1; ++i) {
            Vec3 o = fb[i - p0];
            for (std::uint32_t e = in_start[i]; e < in_start[i + 1]; ++e) o += cross[in_slot[e] - c0];
            fb[i - p0] = o;
        }
    }
};

void SpringTasks::init(const std::vector<Spring>& springs, MechanicalObject<Vec3Types>& a,
                       MechanicalObject<Vec3Types>& b) {
    springs_ = &springs;
    a_ = &a;
    b_ = &b;
    plan_.reset();
}

std::shared_ptr<const SpringTasks::Plan> SpringTasks::plan(std::size_t block_size) const {
    if (plan_ && plan_->block_size == block_size && plan_->na == a_->size() && plan_->nb == b_->size()) return plan_;
    const std::vector<Spring>& sp = *springs_;
    auto p = std::make_shared<Plan>();
    p->block_size = block_size;
    p->same = a_ == b_;
    p->na = a_->size();
    p->nb = b_->size();
    p->nba = blocks_of(p->na, block_size);
    p->nbb = p->same ? p->nba : blocks_of(p->nb, block_size);
    const auto owner = [&](std::uint32_t s) { return block_of(sp[s].a, p->na, p->nba); };
    p->own_start.assign(p->nba + 1, 0);
    for (std::uint32_t s = 0; s < sp.size(); ++s) ++p->own_start[owner(s) + 1];
    for (std::uint64_t k = 0; k < p->nba; ++k) p->own_start[k + 1] += p->own_start[k];
    p->own.assign(sp.size(), 0);
    {
        std::vector<std::uint32_t> fill(p->own_start.begin(), p->own_start.end() - 1);
        for (std::uint32_t s = 0; s < sp.size(); ++s) p->own[fill[owner(s)]++] = s;
    }
    p->slot_of.assign(sp.size(), kDirect);
    p->slot_start.assign(p->nba + 1, 0);
    p->a_lo.assign(p->nba, 0);
    p->a_hi.assign(p->nba, 0);
    p->b_lo.assign(p->nba, 0);
    p->b_hi.assign(p->nba, 0);
    for (std::uint64_t k = 0; k < p->nba; ++k) {
        p->slot_start[k] = p->slots;
        std::uint32_t alo = std::numeric_limits<std::uint32_t>::max(), ahi = 0, blo = alo, bhi = 0;
        for (std::uint32_t e = p->own_start[k]; e < p->own_start[k + 1]; ++e) {
            const Spring& s = sp[p->own[e]];
            if (!p->same || block_of(s.b, p->na, p->nba) != k) p->slot_of[p->own[e]] = p->slots++;
            alo = std::min(alo, s.a);
            ahi = std::max(ahi, s.a + 1);
            blo = std::min(blo, s.b);
            bhi = std::max(bhi, s.b + 1);
        }
        if (ahi > 0) {
            p->a_lo[k] = alo;
            p->a_hi[k] = ahi;
            p->b_lo[k] = blo;
            p->b_hi[k] = bhi;
        }
    }
    p->slot_start[p->nba] = p->slots;
    p->in_start.assign(p->nb + 1, 0);
    for (std::uint32_t s = 0; s < sp.size(); ++s)
        if (p->slot_of[s] != kDirect) ++p->in_start[sp[s].b + 1];
    for (std::uint64_t i = 0; i < p->nb; ++i) p->in_start[i + 1] += p->in_start[i];
    p->in_slot.assign(p->in_start[p->nb], 0);
    {
        std::vector<std::uint32_t> fill(p->in_start.begin(), p->in_start.end() - 1);
        for (std::uint32_t s = 0; s < sp.size(); ++s)
            if (p->slot_of[s] != kDirect) p->in_slot[fill[sp[s].b]++] = p->slot_of[s];
    }
    plan_ = p;
    return plan_;
}

namespace {

/// The tasks of one call: own(k) per block of a, then incoming(k) per block of b. `ra` / `rb`:
/// the vectors read at the springs' a and b ends (x and v for addForce, dx for addDForce);
/// `linear`: the SpringLinear buffer, written by addForce (WriteLinear), read by addDForce.
/// Inside a task, `make(ctx, as, bs, a0, b0, lin)` returns the force of spring (e, s) from
/// their spans (`as[j]` starting at point a0, lin[e] the spring's SpringLinear), made once per
/// task.
template <std::size_t N, bool WriteLinear, class Make>
void emit_blocks(StepBuilder& sb, const std::string& name, const std::shared_ptr<const SpringTasks::Plan>& plan,
                 const std::vector<Spring>* sp, const std::array<runtime::DataHandle, N>& ra,
                 const std::array<runtime::DataHandle, N>& rb, const runtime::DataHandle& fa,
                 const runtime::DataHandle& fb, const runtime::DataHandle& cross, const runtime::DataHandle& linear,
                 const Make& make) {
    using Linear = std::conditional_t<WriteLinear, SpringLinear, const SpringLinear>;
    const SpringTasks::Plan& p = *plan;
    for (std::uint64_t k = 0; k < p.nba; ++k) {
        if (p.own_start[k] == p.own_start[k + 1]) continue;
        const runtime::DataHandle fk = fa.block(k, p.nba);
        const std::uint32_t a0 = p.a_lo[k], b0 = p.b_lo[k], c0 = p.slot_start[k], c1 = p.slot_start[k + 1];
        std::array<runtime::DataHandle, N> as, bs;
        for (std::size_t j = 0; j < N; ++j) {
            as[j] = ra[j].sub(a0, p.a_hi[k]);
            bs[j] = rb[j].sub(b0, p.b_hi[k]);
        }
        const runtime::DataHandle ck = c1 > c0 ? cross.sub(c0, c1) : runtime::DataHandle{};
        const std::uint32_t e0 = p.own_start[k];
        const runtime::DataHandle lk = linear.sub(e0, p.own_start[k + 1]);
        runtime::TaskBuilder t = sb.graph().emit(
            name, [plan, sp, k, fk, as, bs, ck, lk, a0, b0, c0, e0, make](runtime::TaskContext& ctx) {
                std::array<std::span<const Vec3>, N> av, bv;
                for (std::size_t j = 0; j < N; ++j) {
                    av[j] = ctx.data<const Vec3>(as[j]);
                    bv[j] = ctx.data<const Vec3>(bs[j]);
                }
                const std::span<Vec3> cs = ck.valid() ? ctx.data<Vec3>(ck) : std::span<Vec3>{};
                Linear* lin = ctx.data<Linear>(lk).data() - e0;  // indexed by e
                const auto force = make(ctx, av, bv, a0, b0, lin);
                const auto f = [&](std::uint32_t e, std::uint32_t s) { return force(e, (*sp)[s]); };
                plan->own_block(*sp, k, f, ctx.data<Vec3>(fk), static_cast<std::uint32_t>(fk.begin()), cs, c0);
            });
        for (std::size_t j = 0; j < N; ++j) t.read(as[j]).read(bs[j]);
        if constexpr (WriteLinear)
            t.write(lk);
        else
            t.read(lk);
        t.accumulate(fk).category("force");
        if (ck.valid()) t.write(ck);
    }
    for (std::uint64_t k = 0; k < p.nbb; ++k) {
        const runtime::DataHandle fk = fb.block(k, p.nbb);
        const auto p0 = static_cast<std::uint32_t>(fk.begin()), p1 = static_cast<std::uint32_t>(fk.end());
        if (p.in_start[p0] == p.in_start[p1]) continue;
        std::uint32_t lo = std::numeric_limits<std::uint32_t>::max(), hi = 0;
        for (std::uint32_t e = p.in_start[p0]; e < p.in_start[p1]; ++e) {
            lo = std::min(lo, p.in_slot[e]);
            hi = std::max(hi, p.in_slot[e] + 1);
        }
        const runtime::DataHandle ck = cross.sub(lo, hi);
        sb.graph()
            .emit(name + ".crossing", [plan, fk, ck, p0, p1, lo](runtime::TaskContext& ctx) {
                plan->incoming_block(p0, p1, ctx.data<Vec3>(fk), ctx.data<const Vec3>(ck), lo);
            })
            .read(ck)
            .accumulate(fk)
            .category("force");
    }
}

}  // namespace

void SpringTasks::emit_add_force(StepBuilder& sb, const std::string& name) {
    if (springs_->empty()) return;
    MechanicalObject<Vec3Types>& a = *a_;
    MechanicalObject<Vec3Types>& b = *b_;
    const runtime::DataHandle xa = sb.coord(a, vec::position), va = sb.deriv(a, vec::velocity), fa = sb.deriv(a, vec::force);
    const runtime::DataHandle xb = sb.coord(b, vec::position), vb = sb.deriv(b, vec::velocity), fb = sb.deriv(b, vec::force);
    const std::vector<Spring>* sp = springs_;
    const bool one = a_ == b_;
    const std::shared_ptr<const Plan> p = plan(sb.block_size());
    linear_.resize(std::max<std::size_t>(sp->size(), 1));
    const runtime::DataHandle linear = sb.storage(name + ".linear", linear_);
    if (p->nba == 1 && p->nbb == 1) {  // the serial loop, which is the blocked order here
        runtime::TaskBuilder t = sb.graph().emit(name, [sp, xa, va, fa, xb, vb, fb, one, linear](runtime::TaskContext& ctx) {
            const auto fas = ctx.data<Vec3>(fa);
            const auto fbs = one ? fas : ctx.data<Vec3>(fb);
            const auto xas = ctx.data<const Vec3>(xa), vas = ctx.data<const Vec3>(va);
            const auto xbs = ctx.data<const Vec3>(xb), vbs = ctx.data<const Vec3>(vb);
            const auto lin = ctx.data<SpringLinear>(linear);  // one block: own order is spring order
            for (std::size_t e = 0; e < sp->size(); ++e) {
                const Spring& s = (*sp)[e];
                const Vec3 f = spring_force(s, xas[s.a], vas[s.a], xbs[s.b], vbs[s.b], lin[e]);
                fas[s.a] += f;
                fbs[s.b] -= f;
            }
        });
        t.read(xa).read(va).write(linear).accumulate(fa).category("force");
        if (!one) t.read(xb).read(vb).accumulate(fb);
        return;
    }
    crossing_.resize(std::max<std::size_t>(p->slots, 1));
    const runtime::DataHandle cross = sb.storage(name + ".crossing", crossing_);
    emit_blocks<2, true>(sb, name, p, sp, {xa, va}, {xb, vb}, fa, fb, cross, linear,
                   [](runtime::TaskContext&, const auto& av, const auto& bv, std::uint32_t a0, std::uint32_t b0,
                      SpringLinear* lin) {
                       return [xa = av[0].data(), va = av[1].data(), xb = bv[0].data(), vb = bv[1].data(), a0, b0,
                               lin](std::uint32_t e, const Spring& s) {
                           const std::uint32_t i = s.a - a0, j = s.b - b0;
                           return spring_force(s, xa[i], va[i], xb[j], vb[j], lin[e]);
                       };
                   });
}

void SpringTasks::emit_add_dforce(StepBuilder& sb, const std::string& name, int dx, int df, StepFactor k_factor) {
    if (springs_->empty()) return;
    MechanicalObject<Vec3Types>& a = *a_;
    MechanicalObject<Vec3Types>& b = *b_;
    const runtime::DataHandle da = sb.deriv(a, dx), oa = sb.deriv(a, df);
    const runtime::DataHandle db = sb.deriv(b, dx), ob = sb.deriv(b, df);
    const std::vector<Spring>* sp = springs_;
    const bool one = a_ == b_;
    const std::shared_ptr<const Plan> p = plan(sb.block_size());
    // The linearisation of the last addForce: its name is the addForce's buffer name (the
    // buffer is declared by whichever call comes first; StepBuilder::storage keys on storage).
    linear_.resize(std::max<std::size_t>(sp->size(), 1));
    const runtime::DataHandle linear = sb.storage(name + ".linear", linear_);
    if (p->nba == 1 && p->nbb == 1) {
        runtime::TaskBuilder t =
            sb.graph().emit(name, [sp, da, oa, db, ob, one, linear, k_factor](runtime::TaskContext& ctx) {
                const double k = k_factor.at(ctx.params<const StepParams>().dt);
                const auto oas = ctx.data<Vec3>(oa);
                const auto obs = one ? oas : ctx.data<Vec3>(ob);
                const auto das = ctx.data<const Vec3>(da), dbs = ctx.data<const Vec3>(db);
                const auto lin = ctx.data<const SpringLinear>(linear);
                for (std::size_t e = 0; e < sp->size(); ++e) {
                    const Spring& s = (*sp)[e];
                    const Vec3 f = spring_dforce(lin[e], das[s.a], dbs[s.b], k);
                    oas[s.a] += f;
                    obs[s.b] -= f;
                }
            });
        t.read(da).read(linear).accumulate(oa).category("force");
        if (!one) t.read(db).accumulate(ob);
        return;
    }
    dcrossing_.resize(std::max<std::size_t>(p->slots, 1));
    const runtime::DataHandle cross = sb.storage(name + ".crossing", dcrossing_);
    emit_blocks<1, false>(sb, name, p, sp, {da}, {db}, oa, ob, cross, linear,
                   [k_factor](runtime::TaskContext& ctx, const auto& av, const auto& bv, std::uint32_t a0,
                              std::uint32_t b0, const SpringLinear* lin) {
                       return [k = k_factor.at(ctx.params<const StepParams>().dt), da = av[0].data(), db = bv[0].data(),
                               a0, b0, lin](std::uint32_t e, const Spring& s) {
                           return spring_dforce(lin[e], da[s.a - a0], db[s.b - b0], k);
                       };
                   });
}

void SpringTasks::add_forces_serial(std::size_t block_size, std::span<const Vec3> xa, std::span<const Vec3> va,
                                    std::span<const Vec3> xb, std::span<const Vec3> vb, std::span<Vec3> fa,
                                    std::span<Vec3> fb) const {
    const std::shared_ptr<const Plan> p = plan(block_size);
    serial_cross_.resize(std::max<std::size_t>(p->slots, 1));
    const std::vector<Spring>& sp = *springs_;
    const auto f = [&](std::uint32_t, std::uint32_t s) {
        return spring_force(sp[s], xa[sp[s].a], va[sp[s].a], xb[sp[s].b], vb[sp[s].b]);
    };
    for (std::uint64_t k = 0; k < p->nba; ++k) p->own_block(sp, k, f, fa, 0, serial_cross_, 0);
    p->incoming_block(0, static_cast<std::uint32_t>(p->nb), fb, serial_cross_, 0);
}

void SpringTasks::add_dforces_serial(std::size_t block_size, std::span<const Vec3> xa, std::span<const Vec3> va,
                                     std::span<const Vec3> xb, std::span<const Vec3> vb, std::span<const Vec3> dxa,
                                     std::span<const Vec3> dxb, std::span<Vec3> dfa, std::span<Vec3> dfb, double k) const {
    const std::shared_ptr<const Plan> p = plan(block_size);
    serial_cross_.resize(std::max<std::size_t>(p->slots, 1));
    const std::vector<Spring>& sp = *springs_;
    const auto f = [&](std::uint32_t, std::uint32_t s) {
        const Spring& q = sp[s];
        return spring_dforce(q, xa[q.a], va[q.a], xb[q.b], vb[q.b], dxa[q.a], dxb[q.b], k);
    };
    for (std::uint64_t kk = 0; kk < p->nba; ++kk) p->own_block(sp, kk, f, dfa, 0, serial_cross_, 0);
    p->incoming_block(0, static_cast<std::uint32_t>(p->nb), dfb, serial_cross_, 0);
}

}  // namespace settee::sim
