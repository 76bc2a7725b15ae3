// runtime/src/graph.cpp — the builder, and compile(): inference, CSR, topological order,
// reduction, paths and the fine plan.
//
// Compile pipeline (all passes linear in tasks + annotations + edges, except the reduction,
// which is bounded by 64 predecessors looked through per predecessor):
//   1. order the accesses by task (a stable counting sort, only if they were annotated out of
//      order), run DependencyInference over them -> inferred edges grouped by successor
//   2. append explicit edges; counting sort by successor -> predecessor CSR, deduplicated
//   3. topological order: emission order when every edge points forward (inferred edges
//      always do), else Kahn; a leftover cycle is walked backwards and reported by name
//   4. one hop of transitive reduction (CompileOptions::reduce_edges)
//   5. successor CSR, levels, costs, critical path, exclusion classes, the fine plan
#include "settee/runtime/graph.hpp"

#include <algorithm>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

#include "compiled_data.hpp"
#include "dependency_inference.hpp"
#include "graph_data.hpp"
#include "settee/runtime/cycle_error.hpp"

namespace settee::runtime {

using detail::kNone;

// ---- TaskBuilder -----------------------------------------------------------------------------

TaskBuilder& TaskBuilder::access(const DataHandle& h, Access a, AccumulateOrder order) {
    detail::GraphData& g = *graph_->d_;
    if (!h.valid() || h.buffer().value >= g.buffers.size())
        throw std::invalid_argument("TaskBuilder::access: handle of no buffer of graph '" + g.name + "'");
    const detail::BufferInfo& b = g.buffers[h.buffer().value];
    if (h.end() > b.size)
        throw std::out_of_range("TaskBuilder::access: range beyond the end of buffer '" + b.name + "'");
    if (!g.accesses.empty() && g.accesses.back().task > id_.value) g.accesses_sorted = false;
    g.accesses.push_back({id_.value, h.buffer().value, h.begin(), h.end(), a, order});
    return *this;
}

TaskBuilder& TaskBuilder::precede(TaskId later) {
    graph_->precede(id_, later);
    return *this;
}

TaskBuilder& TaskBuilder::succeed(TaskId earlier) {
    graph_->precede(earlier, id_);
    return *this;
}

TaskBuilder& TaskBuilder::cluster(std::uint64_t key) {
    detail::TaskTable& t = graph_->d_->tasks;
    if (t.cluster.empty()) {
        t.cluster.assign(t.size(), 0);
        t.has_cluster.assign(t.size(), 0);
    }
    t.cluster[id_.value] = key;
    t.has_cluster[id_.value] = 1;
    return *this;
}

TaskBuilder& TaskBuilder::category(std::string_view category) {
    detail::TaskTable& t = graph_->d_->tasks;
    std::size_t index = 0;
    while (index < t.categories.size() && t.categories[index] != category) ++index;
    if (index == t.categories.size()) {
        if (index > std::numeric_limits<std::uint16_t>::max())
            throw std::length_error("TaskBuilder::category: too many distinct categories");
        t.categories.emplace_back(category);
    }
    if (t.category.empty()) {
        if (index == 0) return *this;
        t.category.assign(t.size(), 0);
    }
    t.category[id_.value] = static_cast<std::uint16_t>(index);
    return *this;
}

TaskBuilder& TaskBuilder::cost(double estimate) {
    if (!(estimate >= 0)) throw std::invalid_argument("TaskBuilder::cost: negative or NaN cost");
    detail::TaskTable& t = graph_->d_->tasks;
    if (t.cost.empty()) t.cost.assign(t.size(), 1.0);
    t.cost[id_.value] = estimate;
    return *this;
}

// ---- Graph -----------------------------------------------------------------------------------

Graph::Graph(std::string_view name) : d_(std::make_unique<detail::GraphData>()) { d_->name = name; }
Graph::~Graph() = default;
Graph::Graph(Graph&&) noexcept = default;
Graph& Graph::operator=(Graph&&) noexcept = default;

DataHandle Graph::buffer(std::string_view name, std::uint64_t size) {
    if (size == 0) throw std::invalid_argument("Graph::buffer: empty buffer '" + std::string(name) + "'");
    if (d_->buffers.size() >= std::numeric_limits<std::uint32_t>::max() - 1)
        throw std::length_error("Graph::buffer: too many buffers");
    const BufferId id{static_cast<std::uint32_t>(d_->buffers.size())};
    d_->buffers.push_back({std::string(name), size});
    return DataHandle(id, 0, size);
}

detail::CallableArena& Graph::arena() noexcept { return d_->arena; }

TaskId Graph::add_task(std::string_view name, detail::InvokeFn invoke, void* payload) {
    detail::TaskTable& t = d_->tasks;
    if (t.size() >= std::numeric_limits<std::int32_t>::max())
        throw std::length_error("Graph::emit: too many tasks");
    const auto id = static_cast<std::uint32_t>(t.size());
    t.fns.push_back({invoke, payload});
    t.name_refs.push_back({static_cast<std::uint32_t>(t.names.size()), static_cast<std::uint32_t>(name.size())});
    t.names.append(name);
    if (!t.category.empty()) t.category.push_back(0);
    if (!t.cluster.empty()) {
        t.cluster.push_back(0);
        t.has_cluster.push_back(0);
    }
    if (!t.cost.empty()) t.cost.push_back(1.0);
    return TaskId{id};
}

TaskBuilder Graph::task(TaskId id) {
    if (id.value >= d_->tasks.size()) throw std::out_of_range("Graph::task: no such task");
    return TaskBuilder(*this, id);
}

void Graph::precede(TaskId before, TaskId after) {
    const std::size_t n = d_->tasks.size();
    if (before.value >= n || after.value >= n) throw std::out_of_range("Graph::precede: no such task");
    d_->explicit_edges.emplace_back(before.value, after.value);
}

std::size_t Graph::task_count() const noexcept { return d_->tasks.size(); }
std::string_view Graph::name() const noexcept { return d_->name; }

void Graph::reserve(std::size_t tasks, std::size_t accesses, std::size_t edges) {
    detail::TaskTable& t = d_->tasks;
    t.fns.reserve(tasks);
    t.name_refs.reserve(tasks);
    t.names.reserve(tasks * 8);
    d_->accesses.reserve(accesses);
    d_->explicit_edges.reserve(edges);
}

namespace {

std::string task_name_of(const detail::TaskTable& t, std::uint32_t i) {
    const detail::NameRef r = t.name_refs[i];
    return t.names.substr(r.offset, r.length);
}

/// Builds CSR `off`/`out` (grouped by key) from pairs, keeping the pairs' order within a group.
template <class KeyOf, class ValueOf>
void counting_sort(std::size_t n, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& pairs, KeyOf key,
                   ValueOf value, std::vector<std::uint32_t>& off, std::vector<std::uint32_t>& out) {
    off.assign(n + 1, 0);
    for (const auto& p : pairs) ++off[key(p) + 1];
    for (std::size_t i = 0; i < n; ++i) off[i + 1] += off[i];
    out.resize(pairs.size());
    std::vector<std::uint32_t> fill(off.begin(), off.end() - 1);
    for (const auto& p : pairs) out[fill[key(p)]++] = value(p);
}

/// Finds a cycle among the tasks Kahn's algorithm could not order and throws CycleError.
[[noreturn]] void throw_cycle(const detail::GraphData& g, const std::vector<std::uint32_t>& pred_off,
                              const std::vector<std::uint32_t>& pred, const std::vector<std::uint32_t>& indeg) {
    const auto n = static_cast<std::uint32_t>(g.tasks.size());
    std::uint32_t v = 0;
    while (indeg[v] == 0) ++v;  // some task is left: it has an unordered predecessor
    // Walk to an unordered predecessor until a task repeats: the walk then went round a cycle.
    std::vector<std::uint32_t> seen_at(n, kNone);
    std::vector<std::uint32_t> walk;
    while (seen_at[v] == kNone) {
        seen_at[v] = static_cast<std::uint32_t>(walk.size());
        walk.push_back(v);
        std::uint32_t next = kNone;
        for (std::uint32_t k = pred_off[v]; k < pred_off[v + 1]; ++k)
            if (indeg[pred[k]] != 0) {
                next = pred[k];
                break;
            }
        v = next;
    }
    std::vector<std::uint32_t> cycle(walk.begin() + seen_at[v], walk.end());
    std::reverse(cycle.begin(), cycle.end());  // predecessor walk -> edge order
    std::vector<TaskId> ids;
    std::vector<std::string> names;
    std::string msg = "task graph '" + g.name + "' has a cycle: ";
    for (const std::uint32_t t : cycle) {
        ids.push_back(TaskId{t});
        names.push_back(task_name_of(g.tasks, t));
        msg += names.back() + " -> ";
    }
    msg += names.front();
    throw CycleError(msg, std::move(ids), std::move(names));
}

}  // namespace

CompiledGraph Graph::compile(const CompileOptions& options) {
    detail::GraphData& g = *d_;
    const auto n = static_cast<std::uint32_t>(g.tasks.size());
    auto out = std::make_unique<detail::CompiledData>();
    detail::CompiledData& c = *out;

    // 1. Accesses by task, then inference.
    if (!g.accesses_sorted)
        std::stable_sort(g.accesses.begin(), g.accesses.end(),
                         [](const detail::BuildAccess& a, const detail::BuildAccess& b) { return a.task < b.task; });
    std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
    bool has_exclusion = false;
    std::vector<std::uint32_t> exclusion_rep;
    if (!g.accesses.empty()) {
        detail::DependencyInference inference(n, static_cast<std::uint32_t>(g.buffers.size()));
        std::uint32_t current = kNone;
        for (const detail::BuildAccess& a : g.accesses) {
            if (a.task != current) {
                current = a.task;
                inference.begin_task(current);
            }
            inference.access(a.buffer, a.begin, a.end, a.access, a.order);
        }
        edges = std::move(inference.edges());
        if (inference.has_exclusion()) {
            has_exclusion = true;
            exclusion_rep.resize(n);
            for (std::uint32_t t = 0; t < n; ++t) exclusion_rep[t] = inference.find(t);
        }
    }
    c.stats.inferred_edges = edges.size();
    c.stats.explicit_edges = g.explicit_edges.size();
    edges.insert(edges.end(), g.explicit_edges.begin(), g.explicit_edges.end());

    // 2. Predecessor CSR, deduplicated (inferred edges are unique per successor already; an
    // explicit edge may repeat one).
    std::vector<std::uint32_t> pred_off, pred;
    counting_sort(n, edges, [](const auto& e) { return e.second; }, [](const auto& e) { return e.first; }, pred_off,
                  pred);
    bool forward = true;
    if (!g.explicit_edges.empty()) {
        std::vector<std::uint32_t> stamp(n, kNone);
        std::uint32_t w = 0;
        for (std::uint32_t t = 0; t < n; ++t) {
            const std::uint32_t b = pred_off[t], e = pred_off[t + 1];
            pred_off[t] = w;
            for (std::uint32_t k = b; k < e; ++k) {
                const std::uint32_t p = pred[k];
                if (stamp[p] == t) continue;
                stamp[p] = t;
                forward = forward && p < t;
                pred[w++] = p;
            }
        }
        pred_off[n] = w;
        pred.resize(w);
    }
    std::vector<std::pair<std::uint32_t, std::uint32_t>>().swap(edges);

    // 3. Topological order.
    c.topo.resize(n);
    if (forward) {
        std::iota(c.topo.begin(), c.topo.end(), 0u);
    } else {
        std::vector<std::uint32_t> succ_off, succ;
        {
            std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
            pairs.reserve(pred.size());
            for (std::uint32_t t = 0; t < n; ++t)
                for (std::uint32_t k = pred_off[t]; k < pred_off[t + 1]; ++k) pairs.emplace_back(pred[k], t);
            counting_sort(n, pairs, [](const auto& e) { return e.first; }, [](const auto& e) { return e.second; },
                          succ_off, succ);
        }
        std::vector<std::uint32_t> indeg(n);
        for (std::uint32_t t = 0; t < n; ++t) indeg[t] = pred_off[t + 1] - pred_off[t];
        std::uint32_t head = 0, tail = 0;
        for (std::uint32_t t = 0; t < n; ++t)
            if (indeg[t] == 0) c.topo[tail++] = t;
        while (head < tail) {
            const std::uint32_t t = c.topo[head++];
            for (std::uint32_t k = succ_off[t]; k < succ_off[t + 1]; ++k)
                if (--indeg[succ[k]] == 0) c.topo[tail++] = succ[k];
        }
        if (tail != n) throw_cycle(g, pred_off, pred, indeg);
    }
    c.topo_pos.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) c.topo_pos[c.topo[i]] = i;

    // 4. One hop of transitive reduction: drop p -> t when p -> q -> t for another predecessor q.
    std::size_t removed = 0;
    if (options.reduce_edges && !pred.empty()) {
        constexpr std::uint32_t kLookThrough = 64;
        std::vector<std::uint32_t> mark(n, kNone), drop(n, kNone);
        std::uint32_t w = 0;
        for (std::uint32_t t = 0; t < n; ++t) {
            const std::uint32_t b = pred_off[t], e = pred_off[t + 1];
            pred_off[t] = w;
            if (e - b >= 2) {
                for (std::uint32_t k = b; k < e; ++k) mark[pred[k]] = t;
                for (std::uint32_t k = b; k < e; ++k) {
                    const std::uint32_t q = pred[k];
                    // [pred_off[q], pred_off[q + 1]) is q's list: compacted if q < t (for
                    // q + 1 == t, pred_off[t] already holds the compacted end), untouched if
                    // q > t (compaction writes only below the current read position).
                    const std::uint32_t qb = pred_off[q], qe = pred_off[q + 1];
                    if (qe - qb > kLookThrough) continue;
                    for (std::uint32_t m = qb; m < qe; ++m)
                        if (mark[pred[m]] == t) drop[pred[m]] = t;
                }
            }
            for (std::uint32_t k = b; k < e; ++k) {
                if (drop[pred[k]] == t) {
                    ++removed;
                    continue;
                }
                pred[w++] = pred[k];
            }
        }
        pred_off[n] = w;
        pred.resize(w);
    }
    c.stats.removed_edges = removed;

    // 5. Successor CSR (successors ascending: predecessors are visited by ascending successor).
    c.succ_off.assign(n + 1, 0);
    for (const std::uint32_t p : pred) ++c.succ_off[p + 1];
    for (std::uint32_t i = 0; i < n; ++i) c.succ_off[i + 1] += c.succ_off[i];
    c.succ.resize(pred.size());
    {
        std::vector<std::uint32_t> fill(c.succ_off.begin(), c.succ_off.end() - 1);
        for (std::uint32_t t = 0; t < n; ++t)
            for (std::uint32_t k = pred_off[t]; k < pred_off[t + 1]; ++k) c.succ[fill[pred[k]]++] = t;
    }
    // Predecessor CSR again, from the successors, so that each list is ascending too.
    c.pred_off.assign(n + 1, 0);
    for (const std::uint32_t t : c.succ) ++c.pred_off[t + 1];
    for (std::uint32_t i = 0; i < n; ++i) c.pred_off[i + 1] += c.pred_off[i];
    c.pred.resize(c.succ.size());
    {
        std::vector<std::uint32_t> fill(c.pred_off.begin(), c.pred_off.end() - 1);
        for (std::uint32_t p = 0; p < n; ++p)
            for (std::uint32_t k = c.succ_off[p]; k < c.succ_off[p + 1]; ++k) c.pred[fill[c.succ[k]]++] = p;
    }
    std::vector<std::uint32_t>().swap(pred_off);
    std::vector<std::uint32_t>().swap(pred);

    // Exclusion classes: dense ids, and each class as a chain in topological order.
    if (has_exclusion) {
        std::vector<std::uint32_t> members_of(n, 0);
        for (std::uint32_t t = 0; t < n; ++t) ++members_of[exclusion_rep[t]];
        std::vector<std::uint32_t> class_id(n, kNone);
        c.exclusion.assign(n, kNone);
        std::vector<std::uint32_t> last(n, kNone);
        for (const std::uint32_t t : c.topo) {
            const std::uint32_t r = exclusion_rep[t];
            if (members_of[r] < 2) continue;
            if (class_id[r] == kNone) class_id[r] = c.exclusion_classes++;
            c.exclusion[t] = class_id[r];
            if (last[r] != kNone) c.exclusion_chain.emplace_back(last[r], t);
            last[r] = t;
        }
        if (c.exclusion_classes == 0) c.exclusion.clear();
    }

    // Move the tables over.
    c.name = g.name;
    c.buffers = std::move(g.buffers);
    c.access_off.assign(n + 1, 0);
    for (const detail::BuildAccess& a : g.accesses) ++c.access_off[a.task + 1];
    for (std::uint32_t i = 0; i < n; ++i) c.access_off[i + 1] += c.access_off[i];
    c.accesses.reserve(g.accesses.size());
    for (const detail::BuildAccess& a : g.accesses)
        c.accesses.push_back({DataHandle(BufferId{a.buffer}, a.begin, a.end), a.access, a.order});
    c.cost = g.tasks.cost.empty() ? std::vector<double>(n, 1.0) : std::move(g.tasks.cost);
    c.tasks = std::move(g.tasks);
    c.tasks.cost.clear();
    c.arena = std::move(g.arena);
    c.ran_on.assign(n, -1);

    c.stats.tasks = n;
    c.stats.edges = c.succ.size();
    c.compute_paths();
    c.build_fine_plan();

    // Leave the builder empty and reusable.
    const std::string name = g.name;
    *d_ = detail::GraphData{};
    d_->name = name;
    return CompiledGraph(std::move(out));
}

}  // namespace settee::runtime
