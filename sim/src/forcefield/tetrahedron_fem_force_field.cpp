// TetrahedronFEMForceField (tetrahedron_fem_force_field.hpp).
#include "settee/sim/forcefield/tetrahedron_fem_force_field.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/SVD>

#include "settee/sim/core/node.hpp"
#include "settee/sim/core/scene.hpp"

namespace settee::sim {

namespace {

// Cost estimates of the block tasks, for the static partition (runtime::TaskBuilder::cost). The
// unit is a task without an estimate (cost 1): the step's small tasks, a vector operation or a
// mass product over a few hundred points, take about 0.1-0.8 us on the 2-vCPU development VM, so
// 1 stands for about 0.3 us. Without estimates the partition balances task counts: on
// scenes/fem_large.scn with 2 workers one list got 619 of the 1080 element blocks of five steps
// and the other 461 plus the small CG tasks (a trace). Per item, from one traced step of
// fem_large on one thread (`settee run scenes/fem_large.scn --steps 5 --threads 1 --strategy
// static --trace t.json`, means over the blocks): addDForce 16.2 us per block of 252 elements,
// addForce 29.1 us (it also computes the rotations), a gather 14-19 us per block of about 4480
// element-node entries. Ratios matter, not the unit's exact value.
constexpr double kElementForceCost = 0.39;   // per element: 116 ns
constexpr double kElementDForceCost = 0.21;  // per element: 64 ns
constexpr double kGatherEntryCost = 0.012;   // per element-node entry: about 3.5 ns

using Method = TetrahedronFEMForceField::Method;
using Frame = TetrahedronFEMForceField::Frame;
using Element = TetrahedronFEMForceField::Element;

/// Rows: the unit first edge, the in-face direction, the face normal (SOFA's large frame).
Mat3 rotation_large(const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 ex = (b - a).normalized();
    const Vec3 ez = ex.cross(c - a).normalized();
    const Vec3 ey = ez.cross(ex);
    Mat3 r;
    r.row(0) = ex;
    r.row(1) = ey;
    r.row(2) = ez;
    return r;
}

/// The orthogonal factor of A = Q S (SVD: Q = U V^T).
Mat3 rotation_polar(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
    Mat3 m;
    m.row(0) = b - a;
    m.row(1) = c - a;
    m.row(2) = d - a;
    const Eigen::JacobiSVD<Mat3> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
    return svd.matrixU() * svd.matrixV().transpose();
}

/// (6 V) grad N_i of the tetrahedron p[0..3]: the adjugate rows of [p1-p0, p2-p0, p3-p0].
void gradients(const std::array<Vec3, 4>& p, std::array<Vec3, 4>& g) {
    const Vec3 e1 = p[1] - p[0], e2 = p[2] - p[0], e3 = p[3] - p[0];
    g[1] = e2.cross(e3);
    g[2] = e3.cross(e1);
    g[3] = e1.cross(e2);
    g[0] = -(g[1] + g[2] + g[3]);
}

/// F = B^T D B u (per node), B from `g`, D from the element's terms.
void stiffness_times(const Element& e, const std::array<Vec3, 4>& g, const std::array<Vec3, 4>& u,
                     std::array<Vec3, 4>& out) {
    double s[6] = {0, 0, 0, 0, 0, 0};  // strain: xx yy zz xy yz zx
    for (int i = 0; i < 4; ++i) {
        s[0] += g[i].x() * u[i].x();
        s[1] += g[i].y() * u[i].y();
        s[2] += g[i].z() * u[i].z();
        s[3] += g[i].y() * u[i].x() + g[i].x() * u[i].y();
        s[4] += g[i].z() * u[i].y() + g[i].y() * u[i].z();
        s[5] += g[i].z() * u[i].x() + g[i].x() * u[i].z();
    }
    const double t0 = e.d0 * s[0] + e.d1 * (s[1] + s[2]);
    const double t1 = e.d0 * s[1] + e.d1 * (s[0] + s[2]);
    const double t2 = e.d0 * s[2] + e.d1 * (s[0] + s[1]);
    const double t3 = e.d2 * s[3], t4 = e.d2 * s[4], t5 = e.d2 * s[5];
    for (int i = 0; i < 4; ++i)
        out[i] = Vec3(g[i].x() * t0 + g[i].y() * t3 + g[i].z() * t5, g[i].y() * t1 + g[i].x() * t3 + g[i].z() * t4,
                      g[i].z() * t2 + g[i].y() * t4 + g[i].x() * t5);
}

Method parse_method(const std::string& m) {
    if (m == "small") return Method::small;
    if (m == "large") return Method::large;
    if (m == "polar") return Method::polar;
    throw std::invalid_argument("method '" + m + "' is not supported (small, large and polar are)");
}

}  // namespace

TetrahedronFEMForceField::TetrahedronFEMForceField() { compute_global_matrix.alias("assembling"); }

Element TetrahedronFEMForceField::make_element(const Tetrahedron& t, std::span<const Vec3> p0, double young,
                                               double poisson, Method m, Frame& rest_frame) {
    Element e;
    e.nodes = t;
    const Vec3 &a = p0[t[0]], &b = p0[t[1]], &c = p0[t[2]], &d = p0[t[3]];
    const double volume = std::abs((b - a).dot((c - a).cross(d - a))) / 6;
    const double scale = young * (1 - poisson) / ((1 + poisson) * (1 - 2 * poisson)) / (36 * volume);
    e.d0 = scale;
    e.d1 = scale * poisson / (1 - poisson);
    e.d2 = scale * (1 - 2 * poisson) / (2 * (1 - poisson));
    Mat3 r = Mat3::Identity();
    if (m == Method::large) r = rotation_large(a, b, c);
    if (m == Method::polar) r = rotation_polar(a, b, c, d);
    for (int i = 0; i < 4; ++i) e.rest[i] = r * p0[t[i]];
    if (m != Method::polar)
        for (int i = 3; i >= 0; --i) e.rest[i] -= e.rest[0];  // relative to node a (a last)
    rest_frame.rotation = r;
    gradients(e.rest, rest_frame.grad);
    return e;
}

void TetrahedronFEMForceField::element_force(const Element& e, Method m, bool update, std::span<const Vec3> x,
                                             Frame& frame, std::array<Vec3, 4>& out) {
    const Vec3 &a = x[e.nodes[0]], &b = x[e.nodes[1]], &c = x[e.nodes[2]], &d = x[e.nodes[3]];
    std::array<Vec3, 4> u;
    if (m == Method::small) {
        u[0] = Vec3::Zero();
        u[1] = e.rest[1] - (b - a);
        u[2] = e.rest[2] - (c - a);
        u[3] = e.rest[3] - (d - a);
        stiffness_times(e, frame.grad, u, out);
        return;
    }
    std::array<Vec3, 4> q;  // the deformed element in its frame
    if (m == Method::large) {
        frame.rotation = rotation_large(a, b, c);
        const Vec3 q0 = frame.rotation * a;
        for (int i = 1; i < 4; ++i) q[i] = frame.rotation * x[e.nodes[i]] - q0;
        q[0] = Vec3::Zero();
        // b lies on the frame's x axis and c in its xy plane: only those components enter.
        u[0] = Vec3::Zero();
        u[1] = Vec3(e.rest[1].x() - q[1].x(), 0, 0);
        u[2] = Vec3(e.rest[2].x() - q[2].x(), e.rest[2].y() - q[2].y(), 0);
        u[3] = e.rest[3] - q[3];
    } else {
        frame.rotation = rotation_polar(a, b, c, d);
        for (int i = 0; i < 4; ++i) {
            q[i] = frame.rotation * x[e.nodes[i]];
            u[i] = e.rest[i] - q[i];
        }
        if (update) gradients(q, frame.grad);
    }
    std::array<Vec3, 4> local;
    stiffness_times(e, frame.grad, u, local);
    for (int i = 0; i < 4; ++i) out[i] = frame.rotation.transpose() * local[i];
}

void TetrahedronFEMForceField::element_dforce(const Element& e, const Frame& frame, std::span<const Vec3> dx, double k,
                                              std::array<Vec3, 4>& out) {
    std::array<Vec3, 4> u, local;
    for (int i = 0; i < 4; ++i) u[i] = frame.rotation * dx[e.nodes[i]];
    stiffness_times(e, frame.grad, u, local);
    for (int i = 0; i < 4; ++i) out[i] = -k * (frame.rotation.transpose() * local[i]);
}

void TetrahedronFEMForceField::add_forces(std::span<const Element> es, Method m, bool update, std::span<const Vec3> x,
                                          std::span<Frame> frames, std::span<Vec3> f) {
    std::array<Vec3, 4> out;
    for (std::size_t i = 0; i < es.size(); ++i) {
        element_force(es[i], m, update, x, frames[i], out);
        for (int c = 0; c < 4; ++c) f[es[i].nodes[c]] += out[c];
    }
}

void TetrahedronFEMForceField::add_dforces(std::span<const Element> es, std::span<const Frame> frames,
                                           std::span<const Vec3> dx, double k, std::span<Vec3> df) {
    std::array<Vec3, 4> out;
    for (std::size_t i = 0; i < es.size(); ++i) {
        element_dforce(es[i], frames[i], dx, k, out);
        for (int c = 0; c < 4; ++c) df[es[i].nodes[c]] += out[c];
    }
}

void TetrahedronFEMForceField::init(Scene& scene) {
    state_ = &vec3_state_of(*this);
    try {
        method_ = parse_method(*method);
    } catch (const std::invalid_argument& x) {
        throw error(x.what());
    }
    const double e = *young_modulus, nu = *poisson_ratio;
    if (!(e > 0)) throw error("youngModulus must be positive");
    if (!(nu >= 0 && nu < 0.5)) throw error("poissonRatio must be in [0, 0.5)");
    update_ = *update_stiffness_matrix && method_ == Method::polar;
    if (*update_stiffness_matrix && method_ == Method::large)
        scene.warn({where(), label(),
                    "updateStiffnessMatrix is ignored with method large (settee keeps the rest stiffness; SOFA "
                    "updates part of it)"});
    const Topology* topo = node()->find<Topology>();
    if (!topo) throw error("needs a topology with tetrahedra (MeshTopology) in its node");
    if (topo->tetrahedra().empty()) throw error("its topology has no tetrahedra (hexahedra are not split into tetrahedra)");
    const std::vector<Vec3>& rest = *state_->rest_position;
    elements_.clear();
    frames_.clear();
    for (const Tetrahedron& t : topo->tetrahedra()) {
        for (const std::uint32_t p : t)
            if (p >= rest.size())
                throw error("a tetrahedron refers to point " + std::to_string(p) + " of a " + std::to_string(rest.size()) +
                            "-point state");
        const Vec3 &a = rest[t[0]], &b = rest[t[1]], &c = rest[t[2]], &d = rest[t[3]];
        if (!((b - a).dot((c - a).cross(d - a)) != 0))
            throw error("tetrahedron " + std::to_string(elements_.size()) + " has no volume at rest");
        Frame fr;
        elements_.push_back(make_element(t, rest, e, nu, method_, fr));
        frames_.push_back(fr);
    }
    // Incidence: per point, the corners 4 e + c on it, e ascending (then c).
    const std::size_t n = rest.size();
    start_.assign(n + 1, 0);
    for (const Element& el : elements_)
        for (const std::uint32_t p : el.nodes) ++start_[p + 1];
    for (std::size_t p = 0; p < n; ++p) start_[p + 1] += start_[p];
    entry_.assign(start_[n], 0);
    std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
    for (std::uint32_t i = 0; i < elements_.size(); ++i)
        for (std::uint32_t c = 0; c < 4; ++c) entry_[fill[elements_[i].nodes[c]]++] = 4 * i + c;
    force_.assign(elements_.size(), {});
    dforce_.assign(elements_.size(), {});
}

bool TetrahedronFEMForceField::one_task(const StepBuilder& sb) const {
    return sb.blocks(elements_.size()) == 1 && sb.blocks(state_->size()) == 1;
}

std::vector<TetrahedronFEMForceField::ElementBlock> TetrahedronFEMForceField::element_blocks(
    const StepBuilder& sb, const runtime::DataHandle& scratch) const {
    const std::uint64_t nb = sb.blocks(elements_.size());
    std::vector<ElementBlock> out;
    out.reserve(nb);
    for (std::uint64_t k = 0; k < nb; ++k) {
        const runtime::DataHandle h = scratch.block(k, nb);
        ElementBlock blk{static_cast<std::uint32_t>(h.begin()), static_cast<std::uint32_t>(h.end()),
                         std::numeric_limits<std::uint32_t>::max(), 0};
        for (std::uint32_t i = blk.begin; i < blk.end; ++i)
            for (const std::uint32_t p : elements_[i].nodes) {
                blk.lo = std::min(blk.lo, p);
                blk.hi = std::max(blk.hi, p + 1);
            }
        out.push_back(blk);
    }
    return out;
}

void TetrahedronFEMForceField::emit_gather(StepBuilder& sb, const std::string& name, const runtime::DataHandle& scratch,
                                           const runtime::DataHandle& out) const {
    const std::uint64_t nb = sb.blocks(state_->size());
    for (std::uint64_t b = 0; b < nb; ++b) {
        const runtime::DataHandle ob = out.block(b, nb);
        const auto p0 = static_cast<std::uint32_t>(ob.begin()), p1 = static_cast<std::uint32_t>(ob.end());
        if (start_[p0] == start_[p1]) continue;  // no element touches this block
        std::uint32_t lo = std::numeric_limits<std::uint32_t>::max(), hi = 0;
        for (std::uint32_t k = start_[p0]; k < start_[p1]; ++k) {
            lo = std::min(lo, entry_[k] / 4);
            hi = std::max(hi, entry_[k] / 4 + 1);
        }
        const runtime::DataHandle fh = scratch.sub(lo, hi);
        sb.graph()
            .emit(name, [start = &start_, entry = &entry_, p0, p1, lo, fh, ob](runtime::TaskContext& ctx) {
                const auto fs = ctx.data<const std::array<Vec3, 4>>(fh);
                const auto os = ctx.data<Vec3>(ob);
                for (std::uint32_t i = p0; i < p1; ++i)
                    for (std::uint32_t k = (*start)[i]; k < (*start)[i + 1]; ++k) {
                        const std::uint32_t code = (*entry)[k];
                        os[i - p0] += fs[code / 4 - lo][code % 4];
                    }
            })
            .read(fh)
            .accumulate(ob)
            .cost(std::max(1.0, kGatherEntryCost * (start_[p1] - start_[p0])))
            .category("force");
    }
}

void TetrahedronFEMForceField::emit_add_force(StepBuilder& sb) {
    if (elements_.empty()) return;
    const std::string name = StepBuilder::qualified(*this) + ".addForce";
    const runtime::DataHandle x = sb.coord(*state_, vec::position), f = sb.deriv(*state_, vec::force);
    const runtime::DataHandle frames = sb.storage(StepBuilder::qualified(*this) + ".frames", frames_);
    const Element* es = elements_.data();
    const Method m = method_;
    const bool update = update_;
    if (one_task(sb)) {
        const std::size_t n = elements_.size();
        sb.graph()
            .emit(name, [es, n, m, update, x, f, frames](runtime::TaskContext& ctx) {
                add_forces({es, n}, m, update, ctx.data<const Vec3>(x), ctx.data<Frame>(frames), ctx.data<Vec3>(f));
            })
            .read(x)
            .write(frames)
            .accumulate(f)
            .category("force");
        return;
    }
    const runtime::DataHandle scratch = sb.storage(name + ".F", force_);
    for (const ElementBlock& k : element_blocks(sb, scratch)) {
        const runtime::DataHandle xh = x.sub(k.lo, k.hi), out = scratch.sub(k.begin, k.end);
        const runtime::DataHandle fr = frames.sub(k.begin, k.end);
        sb.graph()
            .emit(name + ".elements", [es, k, m, update, xh, out, fr](runtime::TaskContext& ctx) {
                // Element nodes index the whole state: shift the span so x[p] is point p.
                const auto xs = ctx.data<const Vec3>(xh);
                const std::span<const Vec3> whole(xs.data() - k.lo, k.hi);
                const auto os = ctx.data<std::array<Vec3, 4>>(out);
                const auto frs = ctx.data<Frame>(fr);
                for (std::uint32_t i = k.begin; i < k.end; ++i)
                    element_force(es[i], m, update, whole, frs[i - k.begin], os[i - k.begin]);
            })
            .read(xh)
            .write(fr)
            .write(out)
            .cost(std::max(1.0, kElementForceCost * (k.end - k.begin)))
            .category("force");
    }
    emit_gather(sb, name, scratch, f);
}

void TetrahedronFEMForceField::emit_add_dforce(StepBuilder& sb, int dx, int df, StepFactor k_factor) {
    if (elements_.empty()) return;
    const std::string name = StepBuilder::qualified(*this) + ".addDForce";
    const runtime::DataHandle d = sb.deriv(*state_, dx), o = sb.deriv(*state_, df);
    const runtime::DataHandle frames = sb.storage(StepBuilder::qualified(*this) + ".frames", frames_);
    const Element* es = elements_.data();
    if (one_task(sb)) {
        const std::size_t n = elements_.size();
        sb.graph()
            .emit(name, [es, n, d, o, frames, k_factor](runtime::TaskContext& ctx) {
                const double k = k_factor.at(ctx.params<const StepParams>().dt);
                add_dforces({es, n}, ctx.data<const Frame>(frames), ctx.data<const Vec3>(d), k, ctx.data<Vec3>(o));
            })
            .read(d)
            .read(frames)
            .accumulate(o)
            .category("force");
        return;
    }
    const runtime::DataHandle scratch = sb.storage(name + ".dF", dforce_);
    for (const ElementBlock& k : element_blocks(sb, scratch)) {
        const runtime::DataHandle dh = d.sub(k.lo, k.hi), out = scratch.sub(k.begin, k.end);
        const runtime::DataHandle fr = frames.sub(k.begin, k.end);
        sb.graph()
            .emit(name + ".elements", [es, k, dh, out, fr, k_factor](runtime::TaskContext& ctx) {
                const double kk = k_factor.at(ctx.params<const StepParams>().dt);
                const auto ds = ctx.data<const Vec3>(dh);
                const std::span<const Vec3> whole(ds.data() - k.lo, k.hi);
                const auto os = ctx.data<std::array<Vec3, 4>>(out);
                const auto frs = ctx.data<const Frame>(fr);
                for (std::uint32_t i = k.begin; i < k.end; ++i)
                    element_dforce(es[i], frs[i - k.begin], whole, kk, os[i - k.begin]);
            })
            .read(dh)
            .read(fr)
            .write(out)
            .cost(std::max(1.0, kElementDForceCost * (k.end - k.begin)))
            .category("force");
    }
    emit_gather(sb, name, scratch, o);
}

}  // namespace settee::sim
