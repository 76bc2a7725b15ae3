// PlainStep (plain_step.hpp).
#ifdef SETTEE_BENCH_HAS_SIM
#include "plain_step.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "settee/runtime/data_handle.hpp"

#include "settee/sim/collision/collision_model.hpp"
#include "settee/sim/collision/collision_pipeline.hpp"
#include "settee/sim/constraint/fixed_projective_constraint.hpp"
#include "settee/sim/core/node.hpp"
#include "settee/sim/forcefield/mesh_spring_force_field.hpp"
#include "settee/sim/forcefield/plane_force_field.hpp"
#include "settee/sim/forcefield/spring_force_field.hpp"
#include "settee/sim/forcefield/spring_tasks.hpp"
#include "settee/sim/forcefield/tetrahedron_fem_force_field.hpp"
#include "settee/sim/loader/mesh_loader.hpp"
#include "settee/sim/mass/diagonal_mass.hpp"
#include "settee/sim/mass/uniform_mass.hpp"
#include "settee/sim/mechanics/behavior.hpp"
#include "settee/sim/simulation/mechanical_actions.hpp"
#include "settee/sim/solver/cg_linear_solver.hpp"
#include "settee/sim/solver/euler_implicit_solver.hpp"
#include "settee/sim/topology/topology.hpp"
#include "settee/sim/visual/visual_model.hpp"

namespace settee::bench {

using sim::StepFactor;
using sim::Vec3;
using State = sim::MechanicalObject<sim::Vec3Types>;

namespace {

/// One state's vectors: x and v are the state's own, the others the loop's.
struct Vectors {
    State* state;
    std::vector<Vec3> f, r, p, q, dv;
};

/// Blocks of a per-element task over n elements (StepBuilder::blocks).
std::size_t blocks_of(std::size_t n, std::size_t block_size) { return n == 0 ? 1 : (n + block_size - 1) / block_size; }

/// [begin, end) of block k of nb over n > 0 elements: the runtime's own split (DataHandle::block).
std::pair<std::size_t, std::size_t> block_range(std::size_t n, std::size_t k, std::size_t nb) {
    const runtime::DataHandle b = runtime::DataHandle(runtime::BufferId{}, 0, n).block(k, nb);
    return {static_cast<std::size_t>(b.begin()), static_cast<std::size_t>(b.end())};
}

/// A spring force field's two loops, in the order of additions of its block tasks
/// (spring_tasks.hpp), and its linearisation, kept from addForce for addDForce as the step
/// keeps it. The kernels are the library's: sim::spring_force (which fills the SpringLinear)
/// and sim::spring_dforce from a SpringLinear.
///
/// The tasks' order, per point: first the springs of the point's block (the block of their a
/// end) that reach it, in spring order (a spring whose b end is in the same block subtracts
/// its force there directly), then the springs crossing into it from another block (or from
/// the other state), in spring order. A point's sum only depends on the order of its own
/// terms, so one pass over the springs in spring order, deferring the crossing springs' -F,
/// then one pass adding the deferred terms in spring order, gives the tasks' bits. When both
/// states are one block each the step runs the plain loop (nothing deferred), and so does this.
struct SpringSet {
    const std::vector<sim::Spring>* springs = nullptr;
    std::vector<std::uint32_t> slot;       ///< per spring: its deferred slot, or kDirect
    std::vector<std::uint32_t> deferred;   ///< per slot: its spring (ascending)
    std::vector<Vec3> cross;               ///< per slot: the deferred -F (or -dF)
    std::vector<sim::SpringLinear> linear;  ///< per spring, from the last add_force

    static constexpr std::uint32_t kDirect = std::numeric_limits<std::uint32_t>::max();

    SpringSet(const std::vector<sim::Spring>& sp, std::size_t na, std::size_t nb, bool same, std::size_t block_size)
        : springs(&sp), slot(sp.size(), kDirect), linear(sp.size()) {
        const std::size_t ba = blocks_of(na, block_size), bb = same ? ba : blocks_of(nb, block_size);
        std::vector<std::uint32_t> block(na, 0);  // the block of each point of state a
        for (std::size_t k = 0; k < ba && na > 0; ++k) {
            const auto [lo, hi] = block_range(na, k, ba);
            for (std::size_t i = lo; i < hi; ++i) block[i] = static_cast<std::uint32_t>(k);
        }
        const bool one_block_each = ba == 1 && bb == 1;
        for (std::uint32_t s = 0; s < sp.size(); ++s)
            if (!one_block_each && (!same || block[sp[s].a] != block[sp[s].b])) {
                slot[s] = static_cast<std::uint32_t>(deferred.size());
                deferred.push_back(s);
            }
        cross.assign(deferred.size(), Vec3::Zero());
    }

    // The loops read through local pointers: the stores into the force vectors would otherwise
    // make the compiler reload every vector's bounds per spring (as plain code, the task
    // bodies do the same with the spans they are handed).
    void add_force(std::span<const Vec3> xa, std::span<const Vec3> va, std::span<const Vec3> xb,
                   std::span<const Vec3> vb, std::span<Vec3> fa, std::span<Vec3> fb) {
        const sim::Spring* sp = springs->data();
        const std::uint32_t n = static_cast<std::uint32_t>(springs->size());
        const std::uint32_t* sl = slot.data();
        sim::SpringLinear* lin = linear.data();
        Vec3* cr = cross.data();
        for (std::uint32_t s = 0; s < n; ++s) {
            const sim::Spring& q = sp[s];
            const Vec3 f = sim::spring_force(q, xa[q.a], va[q.a], xb[q.b], vb[q.b], lin[s]);
            fa[q.a] += f;
            if (sl[s] == kDirect)
                fb[q.b] -= f;
            else
                cr[sl[s]] = -f;  // added below: o + (-f) has the bits of o - f
        }
        add_deferred(fb);
    }

    /// dfa, dfb += k K (dxa, dxb) at the linearisation of the last add_force.
    void add_dforce(std::span<const Vec3> dxa, std::span<const Vec3> dxb, std::span<Vec3> dfa, std::span<Vec3> dfb,
                    double k) {
        const sim::Spring* sp = springs->data();
        const std::uint32_t n = static_cast<std::uint32_t>(springs->size());
        const std::uint32_t* sl = slot.data();
        const sim::SpringLinear* lin = linear.data();
        Vec3* cr = cross.data();
        for (std::uint32_t s = 0; s < n; ++s) {
            const sim::Spring& q = sp[s];
            const Vec3 f = sim::spring_dforce(lin[s], dxa[q.a], dxb[q.b], k);
            dfa[q.a] += f;
            if (sl[s] == kDirect)
                dfb[q.b] -= f;
            else
                cr[sl[s]] = -f;
        }
        add_deferred(dfb);
    }

    void add_deferred(std::span<Vec3> fb) const {
        const sim::Spring* sp = springs->data();
        const std::uint32_t* d = deferred.data();
        const Vec3* cr = cross.data();
        for (std::size_t j = 0, m = deferred.size(); j < m; ++j) fb[sp[d[j]].b] += cr[j];
    }
};

/// A TetrahedronFEMForceField's two loops with the library's kernels: element_force per
/// element in addForce (which leaves each element's Frame, R and B, for addDForce) and
/// pair_dforce two elements at a time in every product, on Frames laid out as the force field
/// lays them out for its tasks (TetrahedronFEMForceField::Lanes). Each element's four nodal
/// forces are added in element order, then corner order: the order of the tasks' gather
/// (a point's corners in increasing element), so the bits are the tasks'.
struct FemSet {
    using Fem = sim::TetrahedronFEMForceField;
    std::span<const Fem::Element> elements;
    Fem::Method method;
    bool update;
    std::vector<Fem::Lanes> lanes;  ///< element 2 p + l in lane l of lanes[p]

    FemSet(const Fem& f, std::span<const Vec3> rest)
        : elements(f.elements()),
          method(f.resolved_method()),
          update(*f.update_stiffness_matrix && f.resolved_method() == Fem::Method::polar),
          lanes((f.elements().size() + 1) / 2) {
        // The Frames start as the rest frames, as the force field's do; every addForce then
        // writes what it changes (R, and B with `update`).
        for (std::size_t i = 0; i < elements.size(); ++i) {
            Fem::Frame rest_frame;
            static_cast<void>(Fem::make_element(elements[i].nodes, rest, *f.young_modulus, *f.poisson_ratio, method,
                                                rest_frame));
            Fem::Lanes& p = lanes[i / 2];
            const int l = static_cast<int>(i % 2);
            store(rest_frame, p, l);
            p.d[0][l] = elements[i].d0;
            p.d[1][l] = elements[i].d1;
            p.d[2][l] = elements[i].d2;
            for (int j = 0; j < 4; ++j) p.nodes[j][l] = p.nodes[j][1] = elements[i].nodes[j];  // lane 1 until its own
        }
    }

    /// Lane l of p as a Frame, and back (the layout Lanes documents).
    static Fem::Frame load(const Fem::Lanes& p, int l) {
        Fem::Frame f;
        for (int j = 0; j < 9; ++j) f.rotation.data()[j] = p.rotation[j][l];
        for (int i = 0; i < 4; ++i) f.grad[i] = Vec3(p.grad[3 * i][l], p.grad[3 * i + 1][l], p.grad[3 * i + 2][l]);
        return f;
    }
    static void store(const Fem::Frame& f, Fem::Lanes& p, int l) {
        for (int j = 0; j < 9; ++j) p.rotation[j][l] = f.rotation.data()[j];
        for (int i = 0; i < 4; ++i)
            for (int c = 0; c < 3; ++c) p.grad[3 * i + c][l] = f.grad[i][c];
    }

    void add_force(std::span<const Vec3> x, std::span<Vec3> f) {
        std::array<Vec3, 4> out;
        for (std::size_t i = 0; i < elements.size(); ++i) {
            Fem::Lanes& p = lanes[i / 2];
            const int l = static_cast<int>(i % 2);
            Fem::Frame frame = load(p, l);
            Fem::element_force(elements[i], method, update, x, frame, out);
            store(frame, p, l);
            for (int c = 0; c < 4; ++c) f[elements[i].nodes[c]] += out[c];
        }
    }

    void add_dforce(std::span<const Vec3> dx, std::span<Vec3> df, double k) const {
        std::array<Vec3, 4> out[2];
        const std::size_t n = elements.size();
        for (std::size_t p = 0; p < lanes.size(); ++p) {
            const int count = 2 * p + 1 < n ? 2 : 1;
            Fem::pair_dforce(lanes[p], dx.data(), k, out, count);
            for (int l = 0; l < count; ++l)
                for (int c = 0; c < 4; ++c) df[lanes[p].nodes[c][l]] += out[l][c];
        }
    }
};

/// A force field or mass in the graph's order, and the states it touches.
struct Force {
    enum Kind { gravity, lumped_gravity, springs, plane, fem } kind;
    const sim::Object* object;
    std::size_t a, b;  ///< indices into the group's vectors
    std::size_t set = 0;  ///< springs, fem: index into the group's spring or FEM sets
};

enum class Which { f, r, p, q, dv, v };

std::vector<Vec3>& vec(Vectors& s, Which w) {
    switch (w) {
    case Which::f: return s.f;
    case Which::r: return s.r;
    case Which::p: return s.p;
    case Which::q: return s.q;
    case Which::dv: return s.dv;
    case Which::v: break;
    }
    return s.state->deriv(sim::vec::velocity);
}

/// ScalarReduction's tree over partials [lo, hi).
double tree(const std::vector<double>& p, std::size_t lo, std::size_t hi) {
    if (hi - lo == 1) return p[lo];
    const std::size_t mid = lo + (hi - lo) / 2;
    return tree(p, lo, mid) + tree(p, mid, hi);
}

}  // namespace

struct PlainStep::Group {
    const sim::EulerImplicitSolver* solver = nullptr;
    double rk = 0, rm = 0, tolerance = 0, threshold = 0;
    unsigned max_iterations = 0;
    std::vector<Vectors> states;
    std::vector<Force> forces;                                 // collect<ForceField> order
    std::vector<SpringSet> spring_sets;
    std::vector<FemSet> fem_sets;
    /// A mass in collect<Mass> order: UniformMass's point mass, or DiagonalMass's per point.
    struct MassTerm {
        double uniform = 0;
        const double* lumped = nullptr;
        std::size_t state = 0;
    };
    std::vector<MassTerm> masses;
    std::vector<std::pair<const sim::FixedProjectiveConstraint*, std::size_t>> fixed;
    std::vector<double> partials;
    std::size_t block_size = 256;

    std::size_t index_of(const State& s) const {
        for (std::size_t i = 0; i < states.size(); ++i)
            if (states[i].state == &s) return i;
        return states.size();
    }

    void zero(Which w) {
        for (Vectors& s : states)
            for (Vec3& x : std::span<Vec3>(vec(s, w))) x = Vec3::Zero();
    }

    /// The dot product of a and b over the (state, block) pieces, as emit_dot computes it.
    double dot(Which a, Which b) {
        partials.clear();
        for (Vectors& s : states) {
            const std::span<const Vec3> as = vec(s, a), bs = vec(s, b);
            const std::size_t n = as.size();
            const std::size_t nb = blocks_of(n, block_size);
            for (std::size_t k = 0; k < nb; ++k) {
                const auto [lo, hi] = n == 0 ? std::pair<std::size_t, std::size_t>{0, 0} : block_range(n, k, nb);
                double sum = 0;
                for (std::size_t i = lo; i < hi; ++i) sum += as[i].dot(bs[i]);
                partials.push_back(sum);
            }
        }
        return tree(partials, 0, partials.size());
    }

    void add_force(const sim::StepParams& params) {
        for (const Force& f : forces) {
            Vectors& a = states[f.a];
            Vectors& b = states[f.b];
            const auto& xa = a.state->coord(sim::vec::position);
            const auto& va = a.state->deriv(sim::vec::velocity);
            switch (f.kind) {
            case Force::gravity: {
                const Vec3 mg = static_cast<const sim::UniformMass*>(f.object)->point_mass() * params.gravity;
                for (Vec3& v : a.f) v += mg;
                break;
            }
            case Force::lumped_gravity: {
                const double* m = static_cast<const sim::DiagonalMass*>(f.object)->point_masses().data();
                const Vec3 g = params.gravity;
                const std::span<Vec3> fs = a.f;
                for (std::size_t i = 0; i < fs.size(); ++i) fs[i] += m[i] * g;
                break;
            }
            case Force::fem: fem_sets[f.set].add_force(xa, a.f); break;
            case Force::springs:
                spring_sets[f.set].add_force(xa, va, b.state->coord(sim::vec::position),
                                             b.state->deriv(sim::vec::velocity), a.f, b.f);
                break;
            case Force::plane: static_cast<const sim::PlaneForceField*>(f.object)->add_forces(xa, va, a.f); break;
            }
        }
    }

    /// out += k K in for every force field, k = `factor` at dt.
    void add_dforce(Which in, Which out, StepFactor factor, double dt) {
        const double k = factor.at(dt);
        for (const Force& f : forces) {
            Vectors& a = states[f.a];
            Vectors& b = states[f.b];
            switch (f.kind) {
            case Force::gravity:
            case Force::lumped_gravity: break;
            case Force::fem: fem_sets[f.set].add_dforce(vec(a, in), vec(a, out), k); break;
            case Force::springs: spring_sets[f.set].add_dforce(vec(a, in), vec(b, in), vec(a, out), vec(b, out), k); break;
            case Force::plane: {
                const auto& pl = *static_cast<const sim::PlaneForceField*>(f.object);
                const auto& xa = a.state->coord(sim::vec::position);
                const double kk = k * *pl.stiffness;
                const Vec3 n = *pl.normal;
                const auto& ds = vec(a, in);
                auto& os = vec(a, out);
                for (std::size_t i = 0; i < xa.size(); ++i) {
                    const double dist = xa[i].dot(n) - *pl.d;
                    if (dist >= 0 && !*pl.bilateral) continue;
                    os[i] -= kk * n.dot(ds[i]) * n;
                }
                break;
            }
            }
        }
    }

    void add_mdx(Which in, Which out, StepFactor factor, double dt) {
        for (const MassTerm& m : masses) {
            const std::span<const Vec3> ds = vec(states[m.state], in);
            const std::span<Vec3> os = vec(states[m.state], out);
            if (m.lumped) {
                const double k = factor.at(dt);
                for (std::size_t i = 0; i < ds.size(); ++i) os[i] += k * m.lumped[i] * ds[i];
            } else {
                const double k = m.uniform * factor.at(dt);
                for (std::size_t i = 0; i < ds.size(); ++i) os[i] += k * ds[i];
            }
        }
    }

    void project(Which w) {
        for (const auto& [c, s] : fixed) {
            auto& v = vec(states[s], w);
            for (std::uint32_t i : c->fixed()) v[i] = Vec3::Zero();
        }
    }

    /// y += k x (emit_peq_blocks' kernel).
    static void peq(std::span<Vec3> y, std::span<const Vec3> x, double k) {
        for (std::size_t i = 0; i < y.size(); ++i) y[i] += k * x[i];
    }

    void step(const sim::StepParams& params) {
        const double h = params.dt;
        zero(Which::f);
        add_force(params);
        zero(Which::r);
        add_dforce(Which::v, Which::r, StepFactor{0, rk, 1}, h);
        add_mdx(Which::v, Which::r, StepFactor{0, -rm, 0}, h);
        for (Vectors& s : states) peq(s.r, s.f, StepFactor{0, 1, 0}.at(h));
        project(Which::r);
        zero(Which::dv);
        zero(Which::p);
        sim::EulerImplicitSolver::CgState c;
        c.rho = c.normb2 = dot(Which::r, Which::r);
        const auto more = [&] {
            if (c.iterations == 0) return true;
            if (c.stop || c.iterations >= max_iterations) return false;
            return c.normb2 > 0 && std::sqrt(c.rho / c.normb2) > tolerance;
        };
        while (more()) {
            for (Vectors& s : states) {
                const double beta = c.beta;
                const std::span<const Vec3> rs = s.r;
                const std::span<Vec3> ps = s.p;
                for (std::size_t i = 0; i < ps.size(); ++i) ps[i] = rs[i] + beta * ps[i];
            }
            zero(Which::q);
            add_mdx(Which::p, Which::q, StepFactor{1, rm, 0}, h);
            add_dforce(Which::p, Which::q, StepFactor{0, -rk, -1}, h);
            project(Which::q);
            const double den = dot(Which::p, Which::q);
            if (std::abs(den) < threshold) {
                c.stop = true;
                c.alpha = 0;
            } else {
                c.alpha = c.rho / den;
            }
            if (!c.stop)
                for (Vectors& s : states) {
                    const double a = c.alpha;
                    const std::span<Vec3> xs = s.dv, rs = s.r;
                    const std::span<const Vec3> ps = s.p, qs = s.q;
                    for (std::size_t i = 0; i < xs.size(); ++i) {
                        xs[i] += a * ps[i];
                        rs[i] -= a * qs[i];
                    }
                }
            const double rr = dot(Which::r, Which::r);
            ++c.iterations;
            if (c.stop) continue;
            c.rho_old = c.rho;
            c.rho = rr;
            c.beta = c.rho_old != 0 ? c.rho / c.rho_old : 0;
        }
        for (Vectors& s : states) {
            peq(s.state->deriv(sim::vec::velocity), s.dv, StepFactor{1, 0, 0}.at(h));
            peq(s.state->coord(sim::vec::position), s.state->deriv(sim::vec::velocity), StepFactor{0, 1, 0}.at(h));
        }
    }
};

PlainStep::PlainStep() = default;
PlainStep::~PlainStep() = default;

namespace {

/// The first object under `node` that the plain loop does not model, or nullptr. Everything a
/// step computes comes from an object of the scene, so a scene made of these only is one whose
/// step the plain loop computes entirely; anything else (collision models and pipeline, other
/// solvers, force fields, masses, constraints, mappings, visual mappings) may add work or
/// change states, and a ratio against a loop without it would not be the runtime's overhead.
/// Topologies, loaders and visual models are data the step does not touch (a visual model
/// changes only through a visual mapping, which is not modelled), and so are collision models
/// when the root holds no CollisionPipeline (the simulation detects only through the root's;
/// `pipeline`: whether there is one).
const sim::Object* first_unmodelled(sim::Node& node, bool pipeline) {
    for (sim::Object* o : node.objects()) {
        const bool modelled = dynamic_cast<sim::EulerImplicitSolver*>(o) || dynamic_cast<sim::CGLinearSolver*>(o) ||
                              dynamic_cast<State*>(o) || dynamic_cast<sim::UniformMass*>(o) ||
                              dynamic_cast<sim::DiagonalMass*>(o) || dynamic_cast<sim::TetrahedronFEMForceField*>(o) ||
                              dynamic_cast<sim::SpringForceField*>(o) || dynamic_cast<sim::MeshSpringForceField*>(o) ||
                              dynamic_cast<sim::PlaneForceField*>(o) ||
                              dynamic_cast<sim::FixedProjectiveConstraint*>(o) || dynamic_cast<sim::Topology*>(o) ||
                              dynamic_cast<sim::MeshLoader*>(o) || dynamic_cast<sim::VisualModel*>(o) ||
                              (!pipeline && dynamic_cast<sim::CollisionModel*>(o));
        if (!modelled) return o;
    }
    for (sim::Node* c : node.children())
        if (const sim::Object* o = first_unmodelled(*c, pipeline)) return o;
    return nullptr;
}

/// Adds the groups of the Animate action's solver nodes under `node`; false with `why` set
/// when something is not supported.
bool collect_groups(sim::Node& node, std::size_t block_size, std::vector<std::unique_ptr<PlainStep::Group>>& out,
                    std::string& why) {
    auto* solver = node.find<sim::OdeSolver>();
    if (!solver) {
        for (sim::Object* o : node.objects())
            if (dynamic_cast<sim::ForceField*>(o)) {
                why = "the plain loop has no interaction force fields outside solvers (" + o->label() + ")";
                return false;
            }
        for (sim::Node* c : node.children())
            if (!collect_groups(*c, block_size, out, why)) return false;
        return true;
    }
    auto* implicit = dynamic_cast<sim::EulerImplicitSolver*>(solver);
    if (!implicit) {
        why = "the plain loop implements EulerImplicitSolver only, not " + solver->label();
        return false;
    }
    auto g = std::make_unique<PlainStep::Group>();
    g->solver = implicit;
    g->block_size = block_size;
    g->rk = *implicit->rayleigh_stiffness;
    g->rm = *implicit->rayleigh_mass;
    const auto* cg = node.find<sim::CGLinearSolver>();
    g->max_iterations = *cg->iterations;
    g->tolerance = *cg->tolerance;
    g->threshold = *cg->threshold;
    if (!sim::collect<sim::Mapping>(node).empty()) {
        why = "the plain loop has no mappings";
        return false;
    }
    if (sim::collect<sim::OdeSolver>(node).size() != 1) {
        why = "the plain loop has no nested solvers";
        return false;
    }
    for (sim::BaseMechanicalState* s : sim::collect<sim::BaseMechanicalState>(node)) {
        auto* v = dynamic_cast<State*>(s);
        if (!v) {
            why = "the plain loop has Vec3 states only, not " + s->label();
            return false;
        }
        g->states.push_back({v, {}, {}, {}, {}, {}});
        for (std::vector<Vec3>* w : {&g->states.back().f, &g->states.back().r, &g->states.back().p,
                                     &g->states.back().q, &g->states.back().dv})
            w->assign(v->size(), Vec3::Zero());
    }
    const auto index = [&](const sim::Object& o) { return g->index_of(sim::vec3_state_of(o)); };
    for (sim::ForceField* f : sim::collect<sim::ForceField>(node)) {
        if (auto* m = dynamic_cast<sim::UniformMass*>(f)) {
            g->forces.push_back({Force::gravity, m, index(*m), index(*m)});
        } else if (auto* dm = dynamic_cast<sim::DiagonalMass*>(f)) {
            g->forces.push_back({Force::lumped_gravity, dm, index(*dm), index(*dm)});
        } else if (auto* fem = dynamic_cast<sim::TetrahedronFEMForceField*>(f)) {
            const std::size_t a = index(*fem);
            g->forces.push_back({Force::fem, fem, a, a, g->fem_sets.size()});
            g->fem_sets.emplace_back(*fem, *g->states[a].state->rest_position);
        } else if (auto* s = dynamic_cast<sim::SpringForceField*>(f)) {
            const std::size_t a = g->index_of(s->state1()), b = g->index_of(s->state2());
            if (a == g->states.size() || b == g->states.size()) {
                why = "the plain loop needs " + s->label() + "'s states inside its solver's subtree";
                return false;
            }
            g->forces.push_back({Force::springs, s, a, b, g->spring_sets.size()});
            g->spring_sets.emplace_back(s->springs(), s->state1().size(), s->state2().size(), a == b, block_size);
        } else if (auto* ms = dynamic_cast<sim::MeshSpringForceField*>(f)) {
            const std::size_t a = index(*ms);
            g->forces.push_back({Force::springs, ms, a, a, g->spring_sets.size()});
            const std::size_t n = g->states[a].state->size();
            g->spring_sets.emplace_back(ms->springs(), n, n, true, block_size);
        } else if (auto* p = dynamic_cast<sim::PlaneForceField*>(f)) {
            g->forces.push_back({Force::plane, p, index(*p), index(*p)});
        } else {
            why = "the plain loop does not implement " + f->label();
            return false;
        }
    }
    for (sim::Mass* m : sim::collect<sim::Mass>(node)) {
        if (auto* u = dynamic_cast<sim::UniformMass*>(m)) {
            g->masses.push_back({u->point_mass(), nullptr, index(*u)});
        } else if (auto* d = dynamic_cast<sim::DiagonalMass*>(m)) {
            g->masses.push_back({0, d->point_masses().data(), index(*d)});
        } else {
            why = "the plain loop does not implement the mass " + m->label();
            return false;
        }
    }
    for (sim::ProjectiveConstraint* c : sim::collect<sim::ProjectiveConstraint>(node)) {
        auto* fc = dynamic_cast<sim::FixedProjectiveConstraint*>(c);
        if (!fc) {
            why = "the plain loop does not implement the constraint " + c->label();
            return false;
        }
        g->fixed.emplace_back(fc, index(*fc));
    }
    out.push_back(std::move(g));
    return true;
}

}  // namespace

std::unique_ptr<PlainStep> PlainStep::make(sim::Scene& scene, std::size_t block_size, std::string& why_not) {
    auto p = std::make_unique<PlainStep>();
    p->block_size_ = block_size;
    if (const sim::Object* o = first_unmodelled(scene.root(), scene.root().find<sim::CollisionPipeline>() != nullptr)) {
        const auto* s = dynamic_cast<const sim::BaseMechanicalState*>(o);
        why_not = s ? "the plain loop has Vec3 states only, not " + o->label() + " (" + std::string(s->template_name()) + ")"
                    : "the plain loop does not implement " + o->label();
        return nullptr;
    }
    if (!collect_groups(scene.root(), block_size, p->groups_, why_not)) return nullptr;
    if (p->groups_.empty()) {
        why_not = "the scene has no solver";
        return nullptr;
    }
    for (sim::BaseMechanicalState* s : sim::collect<sim::BaseMechanicalState>(scene.root())) {
        auto* v = dynamic_cast<State*>(s);
        if (!v) {
            why_not = "the plain loop has Vec3 states only, not " + s->label();
            return nullptr;
        }
        p->states_.push_back(v);
    }
    p->finite_.assign(p->states_.size(), 1);
    return p;
}

namespace {

bool finite(const Vec3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

}  // namespace

void PlainStep::step(const sim::StepParams& params) {
    for (auto& g : groups_) g->step(params);
    // The step's last tasks: a flag per state, set when its positions and velocities are all
    // finite; the simulation throws on a cleared one after the run.
    for (std::size_t k = 0; k < states_.size(); ++k) {
        bool ok = true;
        for (const Vec3& x : states_[k]->coord(sim::vec::position)) ok = ok && finite(x);
        for (const Vec3& v : states_[k]->deriv(sim::vec::velocity)) ok = ok && finite(v);
        finite_[k] = ok ? 1 : 0;
    }
    for (std::size_t k = 0; k < states_.size(); ++k)
        if (finite_[k] == 0) throw std::runtime_error(states_[k]->label() + ": a position or velocity is not finite");
}

}  // namespace settee::bench

#endif  // SETTEE_BENCH_HAS_SIM
