// Simulation (simulation.hpp).
#include "settee/sim/simulation/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string>
#include <optional>
#include <type_traits>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <variant>

#include "settee/runtime/graph.hpp"
#include "settee/sim/collision/collision_pipeline.hpp"
#include "settee/sim/collision/contact_mapping.hpp"
#include "settee/sim/core/node.hpp"
#include "settee/sim/mechanics/behavior.hpp"
#include "settee/sim/simulation/mechanical_actions.hpp"
#include "settee/sim/solver/euler_implicit_solver.hpp"
#include "settee/sim/visual/visual_model.hpp"

namespace settee::sim {

namespace {

/// Before any solve, the force fields at nodes without a solver (the interaction force fields
/// of the talk, joining objects that different solvers integrate, as SOFA's AnimateVisitor
/// does) add their forces, at the step's start state, into vec::interaction_force of the
/// states they act on; each solver adds those into its forces as explicit forces. A solver's
/// subtree is pruned: its force fields belong to its solve. Masses add nothing here.
/// Force fields of an integration group (`grouped`) are part of its solve instead.
void emit_explicit_interactions(StepBuilder& sb, Node& node, const std::unordered_set<const ForceField*>& grouped) {
    if (node.find<OdeSolver>()) return;
    const StepBuilder ex = sb.explicit_interactions();
    for (Object* o : node.objects())
        if (auto* f = dynamic_cast<ForceField*>(o); f && !dynamic_cast<Mass*>(o) && !grouped.contains(f)) {
            StepBuilder b = ex;
            f->emit_add_force(b);
        }
    for (Node* c : node.children()) emit_explicit_interactions(sb, *c, grouped);
}

/// The node whose solve evaluates what lives at `n`: the first solver node on the way down from
/// the root (where Animate prunes), or null when `n` is under no solver.
const Node* solve_root(const Node* n) {
    const Node* found = nullptr;
    for (; n; n = n->parent())
        if (n->find<OdeSolver>()) found = n;
    return found;
}

bool in_subtree(const Node* n, const Node* root) {
    for (; n; n = n->parent())
        if (n == root) return true;
    return false;
}

/// At the start of the step, before the explicit interactions: the contact mappings whose
/// points a force field reads before any solve that holds them propagates them (see the file
/// comment of simulation.hpp). A force field of an integration group (`grouped`) is evaluated
/// inside the group's solve, which holds both sides and propagates them first.
void emit_contact_points(StepBuilder& sb, const CollisionPipeline& pipeline,
                         const std::unordered_set<const ForceField*>& grouped) {
    for (const auto& pp : pipeline.pairs()) {
        const ModelPair& p = *pp;
        if (!p.response || grouped.contains(p.response)) continue;
        const Node* solve = solve_root(p.response->node());
        for (ContactMapping* m : p.contact_mapping)
            if (!solve || !in_subtree(m->node(), solve)) {
                m->emit_apply(sb);
                // The force field read them; no solve needs them again (a contact state's
                // positions are read by its pair's force field only). Its forces still go up
                // through the mapping's J^T in the solve that holds it.
                sb.propagate_at_step_start(m);
            }
    }
}

/// The states of the scene without the contact states (state checks, detection's copy, hash).
std::vector<BaseMechanicalState*> scene_states(Node& root) {
    std::vector<BaseMechanicalState*> out;
    for (BaseMechanicalState* s : collect<BaseMechanicalState>(root))
        if (!is_contact_state(*s)) out.push_back(s);
    return out;
}

/// The nodes where Animate meets a solver (and prunes), in visiting order.
void solver_nodes(Node& node, std::vector<Node*>& out) {
    if (node.find<OdeSolver>()) {
        out.push_back(&node);
        return;
    }
    for (Node* c : node.children()) solver_nodes(*c, out);
}

/// The integration groups of the pairs with a force field (touching, or touched and still near:
/// CollisionPipeline::update_response): solver nodes joined by a contact force field
/// outside every solver's subtree, both solvers implicit (one implicit solve can integrate
/// both), merged transitively (union-find, each set named by its first node in visiting order).
/// Every solver node without a partner is a group of one (not listed).
struct IntegrationGroups {
    std::vector<SolveScope> scopes;                  // groups of two or more solver nodes
    std::unordered_map<const Node*, std::size_t> member;  // solver node -> its group in scopes
    std::unordered_set<const ForceField*> joining;   // the contact force fields solved in a group
};

IntegrationGroups find_integration_groups(Node& root, const CollisionPipeline& pipeline) {
    std::vector<Node*> nodes;
    solver_nodes(root, nodes);
    std::unordered_map<const Node*, std::size_t> index;
    for (std::size_t i = 0; i < nodes.size(); ++i) index.emplace(nodes[i], i);
    // The solver node above a model: Animate prunes at the first solver on the way down, so at
    // most one node of `nodes` is on the path to the root.
    const auto solver_of = [&](const Node* n) -> std::optional<std::size_t> {
        for (; n; n = n->parent())
            if (const auto it = index.find(n); it != index.end()) return it->second;
        return std::nullopt;
    };
    std::vector<std::size_t> up(nodes.size());
    for (std::size_t i = 0; i < up.size(); ++i) up[i] = i;
    const auto find = [&](std::size_t i) {
        while (up[i] != i) i = up[i] = up[up[i]];
        return i;
    };
    std::vector<std::pair<PenaltyContactForceField*, std::size_t>> joins;  // (force field, one end)
    for (const auto& pp : pipeline.pairs()) {
        const ModelPair& p = *pp;
        if (!p.response || !*p.first->simulated || !*p.second->simulated) continue;
        const std::optional<std::size_t> a = solver_of(p.first->node()), b = solver_of(p.second->node());
        if (!a || !b || *a == *b) continue;  // under one solver already: part of its solve
        if (!nodes[*a]->find<EulerImplicitSolver>() || !nodes[*b]->find<EulerImplicitSolver>()) continue;
        const std::size_t ra = find(*a), rb = find(*b);
        up[std::max(ra, rb)] = std::min(ra, rb);  // the root stays the first in visiting order
        joins.emplace_back(p.response, *a);
    }
    IntegrationGroups g;
    std::unordered_map<std::size_t, std::size_t> scope_of;  // union-find root -> index in scopes
    std::vector<std::size_t> size(nodes.size(), 0);
    for (std::size_t i = 0; i < nodes.size(); ++i) ++size[find(i)];
    for (std::size_t i = 0; i < nodes.size(); ++i) {
        const std::size_t r = find(i);
        if (size[r] < 2) continue;
        auto [it, fresh] = scope_of.emplace(r, g.scopes.size());
        if (fresh) g.scopes.push_back(SolveScope({}, {}));
        g.scopes[it->second].roots.push_back(nodes[i]);
        g.member.emplace(nodes[i], it->second);
    }
    for (const auto& [ff, end] : joins) {  // pair order
        g.scopes[scope_of.at(find(end))].interactions.push_back(ff);
        g.joining.insert(ff);
    }
    return g;
}

/// The Animate action: a solver's node emits its solve and prunes; other nodes recurse. A node
/// of an integration group: the group's first node emits the solve of the whole group with its
/// solver, the others nothing.
void animate(StepBuilder& sb, Node& node, const IntegrationGroups& groups) {
    if (auto* solver = node.find<OdeSolver>()) {
        if (const auto it = groups.member.find(&node); it == groups.member.end())
            solver->emit_solve(sb, node);
        else if (const SolveScope& scope = groups.scopes[it->second]; scope.roots.front() == &node)
            solver->emit_solve(sb, scope);
        return;
    }
    for (Node* c : node.children()) animate(sb, *c, groups);
}

/// After Animate: every visual mapping computes its visual model from the step's final states.
void update_visuals(StepBuilder& sb, Node& node) {
    for (Object* o : node.objects())
        if (auto* m = dynamic_cast<VisualMapping*>(o)) m->emit_update_visual(sb);
    for (Node* c : node.children()) update_visuals(sb, *c);
}

bool finite(const Vec3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }
bool finite(const RigidCoord& c) {
    return finite(c.center) && std::isfinite(c.orientation.x()) && std::isfinite(c.orientation.y()) &&
           std::isfinite(c.orientation.z()) && std::isfinite(c.orientation.w());
}
bool finite(const RigidDeriv& d) { return finite(d.linear) && finite(d.angular); }

/// Last in the step: per state, a task reading its positions and velocities sets its flag
/// (1: every component finite). The tasks only read the states, after every write of the step.
void emit_finite_checks(StepBuilder& sb, const std::vector<BaseMechanicalState*>& states,
                        const runtime::DataHandle& flags) {
    for (std::size_t k = 0; k < states.size(); ++k)
        std::visit(
            [&](auto* s) {
                using State = std::remove_pointer_t<decltype(s)>;
                const runtime::DataHandle xh = sb.coord(*s, vec::position), vh = sb.deriv(*s, vec::velocity);
                const runtime::DataHandle fk = flags.sub(k, k + 1);
                sb.graph()
                    .emit(StepBuilder::qualified(*s) + ".check_finite",
                          [xh, vh, fk](runtime::TaskContext& ctx) {
                              bool ok = true;
                              for (const auto& x : ctx.data<const typename State::Coord>(xh)) ok = ok && finite(x);
                              for (const auto& v : ctx.data<const typename State::Deriv>(vh)) ok = ok && finite(v);
                              ctx.data<std::uint8_t>(fk)[0] = ok ? 1 : 0;
                          })
                    .read(xh)
                    .read(vh)
                    .write(fk)
                    .category("check");
            },
            state_ref(*states[k]));
}

std::uint64_t mix(std::uint64_t h, double v) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    h ^= bits + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
    return h;
}

/// Adds the category times of a second run (the detection after the step graph) into `into`,
/// categories in order of first appearance.
void add_category_times(std::vector<runtime::CategoryTime>& into, const std::vector<runtime::CategoryTime>& more) {
    for (const runtime::CategoryTime& c : more) {
        auto it = std::find_if(into.begin(), into.end(), [&](const runtime::CategoryTime& x) { return x.category == c.category; });
        if (it == into.end()) {
            into.push_back(c);
        } else {
            it->tasks += c.tasks;
            it->busy_ns += c.busy_ns;
        }
    }
}

/// Adds the statistics of the detection's run to those of the step graph's: one step's record.
/// Work, span and the parallelism are summed as the two runs are sequential (the span of the
/// step is the sum of the spans).
void add_run_stats(runtime::RunStats& into, const runtime::RunStats& more) {
    into.tasks += more.tasks;
    into.edges += more.edges;
    into.work += more.work;
    into.span += more.span;
    into.parallelism = into.span > 0 ? into.work / into.span : 0;
    into.wall_ns += more.wall_ns;
    into.tasks_outside += more.tasks_outside;
    if (into.per_worker.size() < more.per_worker.size()) into.per_worker.resize(more.per_worker.size());
    for (std::size_t w = 0; w < more.per_worker.size(); ++w) {
        runtime::WorkerRunStats& a = into.per_worker[w];
        const runtime::WorkerRunStats& b = more.per_worker[w];
        a.jobs += b.jobs;
        a.steals += b.steals;
        a.steal_attempts += b.steal_attempts;
        a.parks += b.parks;
        a.idle_ns += b.idle_ns;
        a.tasks += b.tasks;
    }
}

}  // namespace

Simulation::Simulation(Scene& scene, std::size_t block_size) : scene_(scene), block_size_(block_size) {
    params_.dt = scene.dt;
    params_.gravity = scene.gravity;
    pipeline_ = scene.root().find<CollisionPipeline>();
    rebuild();
    // The detection graph's first emission fixes the pipeline's pairs: they exist from here on.
    if (pipeline_) compile_detection();
}

void Simulation::rebuild() {
    const auto start = std::chrono::steady_clock::now();
    // Until this rebuild succeeds the step graph may name objects the contact manager has
    // already removed: step() rebuilds first rather than run it (a throwing emission or
    // compile leaves the old graph in graph_).
    stale_ = true;
    // compile() leaves the builder empty; an emission or compile that threw may not have.
    if (!builder_empty_) builder_ = runtime::Graph("step");
    builder_empty_ = false;
    runtime::Graph& g = builder_;
    StepBuilder sb(g, block_size_);
    IntegrationGroups groups;
    if (pipeline_ && contacts_ == ContactSolve::integration_groups) groups = find_integration_groups(scene_.root(), *pipeline_);
    groups_ = groups.scopes.size();
    if (pipeline_) emit_contact_points(sb, *pipeline_, groups.joining);
    emit_explicit_interactions(sb, scene_.root(), groups.joining);
    animate(sb, scene_.root(), groups);
    update_visuals(sb, scene_.root());
    states_ = scene_states(scene_.root());
    finite_.assign(states_.size(), 1);
    if (!states_.empty()) emit_finite_checks(sb, states_, sb.storage("step.finite", finite_));
    // Detection is not part of this graph: it is the same for the whole run (simulation.hpp),
    // compiled once in detection_ and run after this graph in every step.
    // From the previous step graph: its unchanged tasks keep their learnt costs, last workers
    // and static lists (plans only; what a step computes does not depend on them).
    graph_ = g.compile(std::move(graph_));
    builder_empty_ = true;
    sb.bind(graph_);
    stale_ = false;
    if (compiles_++ > 0) recompile_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void Simulation::compile_detection() {
    runtime::Graph g("detection");
    StepBuilder sb(g, block_size_);
    pipeline_->emit_detection(sb);
    detection_ = g.compile();
    sb.bind(detection_);
}

void Simulation::prepare(runtime::Strategy strategy, unsigned workers) {
    graph_.prepare(strategy, workers);
    if (pipeline_) detection_.prepare(strategy, workers);
}

std::size_t Simulation::tasks_per_step() const noexcept {
    return graph_.task_count() + (pipeline_ ? detection_.task_count() : 0);
}

std::size_t Simulation::edges_per_step() const noexcept {
    return graph_.edge_count() + (pipeline_ ? detection_.edge_count() : 0);
}

void Simulation::set_contact_solve(ContactSolve mode) {
    if (mode == contacts_) return;
    contacts_ = mode;
    // Before the first step this only replaces the initial graph: not a recompile.
    const std::uint64_t compiles = compiles_;
    const double seconds = recompile_s_;
    rebuild();
    if (steps_ == 0) {
        compiles_ = compiles;
        recompile_s_ = seconds;
    }
}

void Simulation::detect(scheduler::Executor& exec, const runtime::RunOptions& options) {
    runtime::RunOptions o = options;
    o.trace = false;  // the step's record is that of the step graph and the detection after it
    o.stats = false;
    detection_.run(exec, o);
    if (pipeline_->update_response(scene_, true)) rebuild();
}

void Simulation::detect_contacts(scheduler::Executor& exec) {
    if (!pipeline_ || (detected_ && unchanged_since_detection())) return;
    runtime::RunOptions o;
    o.params = params_;
    detect(exec, o);
    save_detected_state();
    detected_ = true;
}

void Simulation::step(scheduler::Executor& exec, runtime::Strategy strategy) {
    runtime::RunOptions o;
    o.strategy = strategy;
    step(exec, o);
}

void Simulation::step(scheduler::Executor& exec, const runtime::RunOptions& options) {
    runtime::RunOptions o = options;
    o.params = params_;
    if (stale_) rebuild();
    if (pipeline_ && (!detected_ || !unchanged_since_detection())) detect(exec, o);
    graph_.run(exec, o);
    // Detection on the positions the next step starts from (the step graph's run wrote them).
    if (pipeline_) detection_.run(exec, o);
    // Before a rebuild replaces the graph (the step's record would go with it).
    last_categories_.clear();
    last_trace_.clear();
    if (o.trace) {
        last_categories_ = graph_.category_times();
        if (pipeline_) add_category_times(last_categories_, detection_.category_times());
        if (keep_trace_) {
            if (pipeline_) {
                const runtime::CompiledGraph* both[] = {&graph_, &detection_};
                last_trace_ = runtime::CompiledGraph::chrome_trace(both);
            } else {
                last_trace_ = graph_.chrome_trace();
            }
        }
        // The measured durations become the tasks' costs: the static plan is rebuilt from them
        // (a loop's cost is its whole run, which no estimate at emit knows), and a recompile
        // keeps them for the tasks that did not change.
        if (learn_costs_) {
            graph_.costs_from_trace();
            if (pipeline_) detection_.costs_from_trace();
        }
    }
    if (o.stats) {
        last_stats_ = graph_.last_run_stats();
        if (pipeline_) add_run_stats(last_stats_, detection_.last_run_stats());
    }
    time_ += params_.dt;
    ++steps_;
    check_finite();
    if (pipeline_) {
        // The run ended with detection on its final state: the contacts of the next step.
        if (pipeline_->update_response(scene_)) rebuild();
        save_detected_state();
        detected_ = true;
    }
}

namespace {

/// Calls `use(bytes, size)` for the positions, then the velocities, of each state in order. A
/// Vec3 is three doubles without padding, so its vectors go as they are; rigid states (a frame
/// or a few, whose Coord may hold alignment padding) go as their flattened components.
template <class Use>
void for_state_bytes(const std::vector<BaseMechanicalState*>& states, const Use& use) {
    static_assert(sizeof(Vec3) == 3 * sizeof(double));
    std::vector<double> flat;
    const auto use_flat = [&] {
        use(reinterpret_cast<const unsigned char*>(flat.data()), flat.size() * sizeof(double));
    };
    for (BaseMechanicalState* s : states) {
        if (auto* m = dynamic_cast<MechanicalObject<Vec3Types>*>(s)) {
            const std::vector<Vec3>& x = m->coord(vec::position);
            const std::vector<Vec3>& v = m->deriv(vec::velocity);
            use(reinterpret_cast<const unsigned char*>(x.data()), x.size() * sizeof(Vec3));
            use(reinterpret_cast<const unsigned char*>(v.data()), v.size() * sizeof(Vec3));
            continue;
        }
        s->flatten_position(flat);
        use_flat();
        s->flatten_velocity(flat);
        use_flat();
    }
}

}  // namespace

void Simulation::save_detected_state() {
    detected_state_.clear();
    for_state_bytes(states_, [&](const unsigned char* p, std::size_t n) { detected_state_.insert(detected_state_.end(), p, p + n); });
}

bool Simulation::unchanged_since_detection() const {
    std::size_t at = 0;
    bool same = true;
    for_state_bytes(states_, [&](const unsigned char* p, std::size_t n) {
        if (!same) return;
        same = at + n <= detected_state_.size() && (n == 0 || std::memcmp(detected_state_.data() + at, p, n) == 0);
        at += n;
    });
    return same && at == detected_state_.size();
}

void Simulation::check_finite() const {
    for (std::size_t k = 0; k < states_.size(); ++k) {
        if (finite_[k] != 0) continue;
        // Rare: find the first bad component again for the message.
        BaseMechanicalState* s = states_[k];
        std::vector<double> flat;
        s->flatten_position(flat);
        for (std::size_t i = 0; i < flat.size(); ++i)
            if (!std::isfinite(flat[i]))
                throw s->error("diverged at step " + std::to_string(steps_) + " (t = " + std::to_string(time_) +
                               "): position component " + std::to_string(i) + " is " + std::to_string(flat[i]));
        s->flatten_velocity(flat);
        for (std::size_t i = 0; i < flat.size(); ++i)
            if (!std::isfinite(flat[i]))
                throw s->error("diverged at step " + std::to_string(steps_) + " (t = " + std::to_string(time_) +
                               "): velocity component " + std::to_string(i) + " is " + std::to_string(flat[i]));
        throw s->error("diverged at step " + std::to_string(steps_) + " (t = " + std::to_string(time_) +
                       "): its check task found a non-finite value that is gone now");
    }
}

std::uint64_t Simulation::state_hash() const {
    std::uint64_t h = 0x51ed270b27c0ffeeull;
    std::vector<double> flat;
    for (BaseMechanicalState* s : scene_states(scene_.root())) {
        s->flatten_position(flat);
        for (double v : flat) h = mix(h, v);
        s->flatten_velocity(flat);
        for (double v : flat) h = mix(h, v);
    }
    return h;
}

}  // namespace settee::sim
