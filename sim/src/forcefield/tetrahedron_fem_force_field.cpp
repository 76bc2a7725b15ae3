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
// element-node entries. Ratios matter, not the unit's exact value. The pair kernel of addDForce
// (the top of the header) halved its blocks: about 8 us per block in the same trace.
constexpr double kElementForceCost = 0.39;   // per element: 116 ns
constexpr double kElementDForceCost = 0.1;   // per element: about 31 ns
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

using Lanes = TetrahedronFEMForceField::Lanes;

Frame frame_of(const Lanes& p, int l) {
    Frame f;
    for (int j = 0; j < 9; ++j) f.rotation.data()[j] = p.rotation[j][l];
    for (int i = 0; i < 4; ++i) f.grad[i] = Vec3(p.grad[3 * i][l], p.grad[3 * i + 1][l], p.grad[3 * i + 2][l]);
    return f;
}

void store_frame(const Frame& f, Lanes& p, int l) {
    for (int j = 0; j < 9; ++j) p.rotation[j][l] = f.rotation.data()[j];
    for (int i = 0; i < 4; ++i)
        for (int c = 0; c < 3; ++c) p.grad[3 * i + c][l] = f.grad[i][c];
}

/// element_force of element `e`, whose Frame is lane `l` of `p` (read, then written back).
void lane_force(const Element& e, Method m, bool update, std::span<const Vec3> x, Lanes& p, int l,
                std::array<Vec3, 4>& out) {
    Frame f = frame_of(p, l);
    TetrahedronFEMForceField::element_force(e, m, update, x, f, out);
    store_frame(f, p, l);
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

void TetrahedronFEMForceField::pair_dforce(const Lanes& p, const Vec3* dx, double k, std::array<Vec3, 4>* out,
                                           int count) {
    // element_dforce's steps on two lanes. Eigen's R * v (Mat3 times Vec3, SSE2) sums rows 0 and 1
    // as (a0 + a1) + a2 and row 2 as a0 + (a1 + a2); -k * (R^T l) scales R's entries first, then
    // sums each row of the transpose as (a0 + a1) + a2.
    constexpr int W = 2;
    double ux[4][W], uy[4][W], uz[4][W];
    for (int i = 0; i < 4; ++i) {
        double v0[W], v1[W], v2[W];
        for (int l = 0; l < W; ++l) {
            const Vec3& v = dx[p.nodes[i][l]];
            v0[l] = v.x();
            v1[l] = v.y();
            v2[l] = v.z();
        }
        for (int l = 0; l < W; ++l) {
            ux[i][l] = (p.rotation[0][l] * v0[l] + p.rotation[3][l] * v1[l]) + p.rotation[6][l] * v2[l];
            uy[i][l] = (p.rotation[1][l] * v0[l] + p.rotation[4][l] * v1[l]) + p.rotation[7][l] * v2[l];
            uz[i][l] = p.rotation[2][l] * v0[l] + (p.rotation[5][l] * v1[l] + p.rotation[8][l] * v2[l]);
        }
    }
    // stiffness_times, lane by lane.
    double s0[W]{}, s1[W]{}, s2[W]{}, s3[W]{}, s4[W]{}, s5[W]{};
    for (int i = 0; i < 4; ++i)
        for (int l = 0; l < W; ++l) {
            const double gx = p.grad[3 * i][l], gy = p.grad[3 * i + 1][l], gz = p.grad[3 * i + 2][l];
            s0[l] += gx * ux[i][l];
            s1[l] += gy * uy[i][l];
            s2[l] += gz * uz[i][l];
            s3[l] += gy * ux[i][l] + gx * uy[i][l];
            s4[l] += gz * uy[i][l] + gy * uz[i][l];
            s5[l] += gz * ux[i][l] + gx * uz[i][l];
        }
    double t0[W], t1[W], t2[W], t3[W], t4[W], t5[W];
    for (int l = 0; l < W; ++l) {
        const double d0 = p.d[0][l], d1 = p.d[1][l], d2 = p.d[2][l];
        t0[l] = d0 * s0[l] + d1 * (s1[l] + s2[l]);
        t1[l] = d0 * s1[l] + d1 * (s0[l] + s2[l]);
        t2[l] = d0 * s2[l] + d1 * (s0[l] + s1[l]);
        t3[l] = d2 * s3[l];
        t4[l] = d2 * s4[l];
        t5[l] = d2 * s5[l];
    }
    const double n = -k;
    double m[9][W];
    for (int j = 0; j < 9; ++j)
        for (int l = 0; l < W; ++l) m[j][l] = n * p.rotation[j][l];
    for (int i = 0; i < 4; ++i) {
        double o0[W], o1[W], o2[W];
        for (int l = 0; l < W; ++l) {
            const double gx = p.grad[3 * i][l], gy = p.grad[3 * i + 1][l], gz = p.grad[3 * i + 2][l];
            const double l0 = gx * t0[l] + gy * t3[l] + gz * t5[l];
            const double l1 = gy * t1[l] + gx * t3[l] + gz * t4[l];
            const double l2 = gz * t2[l] + gy * t4[l] + gx * t5[l];
            // column c of R is row c of R^T: entries m[3 c .. 3 c + 2]
            o0[l] = (m[0][l] * l0 + m[1][l] * l1) + m[2][l] * l2;
            o1[l] = (m[3][l] * l0 + m[4][l] * l1) + m[5][l] * l2;
            o2[l] = (m[6][l] * l0 + m[7][l] * l1) + m[8][l] * l2;
        }
        for (int l = 0; l < count; ++l) out[l][i] = Vec3(o0[l], o1[l], o2[l]);
    }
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
    lanes_.assign((topo->tetrahedra().size() + 1) / 2, Lanes{});
    for (const Tetrahedron& t : topo->tetrahedra()) {
        for (const std::uint32_t p : t)
            if (p >= rest.size())
                throw error("a tetrahedron refers to point " + std::to_string(p) + " of a " + std::to_string(rest.size()) +
                            "-point state");
        const Vec3 &a = rest[t[0]], &b = rest[t[1]], &c = rest[t[2]], &d = rest[t[3]];
        if (!((b - a).dot((c - a).cross(d - a)) != 0))
            throw error("tetrahedron " + std::to_string(elements_.size()) + " has no volume at rest");
        Frame fr;
        const std::size_t i = elements_.size();
        elements_.push_back(make_element(t, rest, e, nu, method_, fr));
        Lanes& p = lanes_[i / 2];
        const int l = static_cast<int>(i % 2);
        store_frame(fr, p, l);
        p.d[0][l] = elements_.back().d0;
        p.d[1][l] = elements_.back().d1;
        p.d[2][l] = elements_.back().d2;
        for (int j = 0; j < 4; ++j) p.nodes[j][l] = p.nodes[j][1] = t[j];  // lane 1 valid until its own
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
    blocks_for_ = 0;
}

bool TetrahedronFEMForceField::one_task(const StepBuilder& sb) const {
    return sb.blocks(elements_.size()) == 1 && sb.blocks(state_->size()) == 1;
}

const std::vector<TetrahedronFEMForceField::ElementBlock>& TetrahedronFEMForceField::element_blocks(
    const StepBuilder& sb) const {
    if (blocks_for_ == sb.block_size()) return element_blocks_;
    // sb.blocks(n) nearly equal blocks of whole pairs (the bits do not depend on the split).
    const auto n = static_cast<std::uint32_t>(elements_.size());
    const std::uint64_t pairs = lanes_.size();
    const std::uint64_t nb = std::min<std::uint64_t>(sb.blocks(n), pairs);
    const std::uint64_t q = pairs / nb, r = pairs % nb;
    std::vector<ElementBlock>& out = element_blocks_;
    out.clear();
    out.reserve(nb);
    for (std::uint64_t k = 0; k < nb; ++k) {
        const std::uint64_t p0 = k * q + std::min(k, r), p1 = p0 + q + (k < r ? 1 : 0);
        ElementBlock blk{static_cast<std::uint32_t>(2 * p0), static_cast<std::uint32_t>(std::min<std::uint64_t>(2 * p1, n)),
                         std::numeric_limits<std::uint32_t>::max(), 0};
        for (std::uint32_t i = blk.begin; i < blk.end; ++i)
            for (const std::uint32_t p : elements_[i].nodes) {
                blk.lo = std::min(blk.lo, p);
                blk.hi = std::max(blk.hi, p + 1);
            }
        out.push_back(blk);
    }
    // The gather blocks: the state's point blocks (split as DataHandle::block splits) that some
    // element touches, and the elements whose scratch each reads.
    gather_blocks_.clear();
    const std::uint64_t pb = sb.blocks(state_->size());
    for (std::uint64_t b = 0; b < pb; ++b) {
        const std::uint64_t size = state_->size(), qq = size / pb, rr = size % pb;
        const auto p0 = static_cast<std::uint32_t>(b * qq + std::min(b, rr));
        const auto p1 = static_cast<std::uint32_t>(p0 + qq + (b < rr ? 1 : 0));
        if (start_[p0] == start_[p1]) continue;  // no element touches this block
        GatherBlock g{p0, p1, std::numeric_limits<std::uint32_t>::max(), 0};
        for (std::uint32_t k = start_[p0]; k < start_[p1]; ++k) {
            g.lo = std::min(g.lo, entry_[k] / 4);
            g.hi = std::max(g.hi, entry_[k] / 4 + 1);
        }
        gather_blocks_.push_back(g);
    }
    blocks_for_ = sb.block_size();
    return element_blocks_;
}

void TetrahedronFEMForceField::emit_gather(StepBuilder& sb, const std::string& name, const runtime::DataHandle& scratch,
                                           const runtime::DataHandle& out) const {
    static_cast<void>(element_blocks(sb));  // computes the gather blocks too
    for (const GatherBlock& g : gather_blocks_) {
        const std::uint32_t p0 = g.p0, p1 = g.p1, lo = g.lo;
        const runtime::DataHandle ob = out.sub(p0, p1);
        const runtime::DataHandle fh = scratch.sub(lo, g.hi);
        sb.graph()
            .emit(name, [start = &start_, entry = &entry_, p0, p1, lo, fh, ob](runtime::TaskContext& ctx) {
                const auto fs = ctx.data<const std::array<Vec3, 4>>(fh);
                const auto os = ctx.data<Vec3>(ob);
                // The sum in a local: through os[i] each addition waited for the previous store
                // (the compiler cannot tell os from fs). The same additions in the same order.
                for (std::uint32_t i = p0; i < p1; ++i) {
                    Vec3 o = os[i - p0];
                    for (std::uint32_t k = (*start)[i]; k < (*start)[i + 1]; ++k) {
                        const std::uint32_t code = (*entry)[k];
                        o += fs[code / 4 - lo][code % 4];
                    }
                    os[i - p0] = o;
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
    const runtime::DataHandle frames = sb.storage(StepBuilder::qualified(*this) + ".frames", lanes_);
    const Element* es = elements_.data();
    const Method m = method_;
    const bool update = update_;
    if (one_task(sb)) {
        const std::size_t n = elements_.size();
        sb.graph()
            .emit(name, [es, n, m, update, x, f, frames](runtime::TaskContext& ctx) {
                // add_forces' loop on the Lanes
                const auto xs = ctx.data<const Vec3>(x);
                const auto fs = ctx.data<Vec3>(f);
                const auto ls = ctx.data<Lanes>(frames);
                std::array<Vec3, 4> out;
                for (std::size_t i = 0; i < n; ++i) {
                    lane_force(es[i], m, update, xs, ls[i / 2], static_cast<int>(i % 2), out);
                    for (int c = 0; c < 4; ++c) fs[es[i].nodes[c]] += out[c];
                }
            })
            .read(x)
            .write(frames)
            .accumulate(f)
            .category("force");
        return;
    }
    const runtime::DataHandle scratch = sb.storage(name + ".F", force_);
    for (const ElementBlock& k : element_blocks(sb)) {
        const runtime::DataHandle xh = x.sub(k.lo, k.hi), out = scratch.sub(k.begin, k.end);
        const runtime::DataHandle fr = frames.sub(k.begin / 2, (k.end + 1) / 2);
        sb.graph()
            .emit(name + ".elements", [es, k, m, update, xh, out, fr](runtime::TaskContext& ctx) {
                // Element nodes index the whole state: shift the span so x[p] is point p.
                const auto xs = ctx.data<const Vec3>(xh);
                const std::span<const Vec3> whole(xs.data() - k.lo, k.hi);
                const auto os = ctx.data<std::array<Vec3, 4>>(out);
                const auto ls = ctx.data<Lanes>(fr);
                for (std::uint32_t i = k.begin; i < k.end; ++i)
                    lane_force(es[i], m, update, whole, ls[(i - k.begin) / 2], static_cast<int>(i % 2), os[i - k.begin]);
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
    const runtime::DataHandle frames = sb.storage(StepBuilder::qualified(*this) + ".frames", lanes_);
    if (one_task(sb)) {
        const std::size_t n = elements_.size();
        sb.graph()
            .emit(name, [n, d, o, frames, k_factor](runtime::TaskContext& ctx) {
                // add_dforces' loop by pairs: each pair's elements scatter in element order.
                const double k = k_factor.at(ctx.params<const StepParams>().dt);
                const auto ds = ctx.data<const Vec3>(d);
                const auto os = ctx.data<Vec3>(o);
                const auto ls = ctx.data<const Lanes>(frames);
                std::array<Vec3, 4> out[2];
                for (std::size_t p = 0; p < ls.size(); ++p) {
                    const int count = 2 * p + 1 < n ? 2 : 1;
                    pair_dforce(ls[p], ds.data(), k, out, count);
                    for (int l = 0; l < count; ++l)
                        for (int c = 0; c < 4; ++c) os[ls[p].nodes[c][l]] += out[l][c];
                }
            })
            .read(d)
            .read(frames)
            .accumulate(o)
            .category("force");
        return;
    }
    const runtime::DataHandle scratch = sb.storage(name + ".dF", dforce_);
    for (const ElementBlock& k : element_blocks(sb)) {
        const runtime::DataHandle dh = d.sub(k.lo, k.hi), out = scratch.sub(k.begin, k.end);
        const runtime::DataHandle fr = frames.sub(k.begin / 2, (k.end + 1) / 2);
        sb.graph()
            .emit(name + ".elements", [k, dh, out, fr, k_factor](runtime::TaskContext& ctx) {
                const double kk = k_factor.at(ctx.params<const StepParams>().dt);
                const auto ds = ctx.data<const Vec3>(dh);
                const Vec3* whole = ds.data() - k.lo;  // indexed by point
                const auto os = ctx.data<std::array<Vec3, 4>>(out);
                const auto ls = ctx.data<const Lanes>(fr);
                for (std::uint32_t i = k.begin; i < k.end; i += 2)
                    pair_dforce(ls[(i - k.begin) / 2], whole, kk, &os[i - k.begin], k.end - i >= 2 ? 2 : 1);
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
