// runtime/src/plans.cpp — derived structure of a compiled graph: paths and the strategies'
// plans.
//
// Coarse plan. Tasks map to clusters by key (a task without a key is a cluster of its own);
// the quotient graph has an edge between two clusters when any task edge crosses them. Running
// each cluster as one job in topological order is correct only if that quotient is acyclic.
// When it is not (a -> x -> b with a, b in one cluster and x in another), clusters are split
// into stages: stage(t) = max over predecessors p of stage(p) if p is in t's cluster, else
// stage(p) + 1, and the jobs are the (cluster, stage) pairs. Every edge between different jobs
// then strictly increases the stage, so the split quotient is acyclic; it is used only when
// needed, because it can split clusters that did not have to be.
//
// Static plan. Critical-path list scheduling (Hermann, Raffin, Faure, EGPGV 2009, partition
// computed once and replayed): priorities are bottom levels (cost of the costliest path from a
// task to a sink); the highest-priority ready task goes to the worker where it can start first
// (earliest task first, as in ETF/HEFT), given each worker's finish time and its predecessors'
// finish times, where a predecessor on another worker counts `comm` later: an edge between
// workers costs cache-line transfers at run time (machine-facts: ~0.3 us a round trip), so the
// schedule keeps dependent tasks together unless that costs more than two mean tasks. (Half a
// mean task, as before, let the two lists alternate: on 1e5-task random and wavefront DAGs half
// of all edges crossed; with two, a fifth to a quarter do, and half as many are counted.)
// Ties go to the worker of the latest predecessor, then the lowest index. Each worker's list
// keeps the assignment order, which is a topological order of the whole graph: the argument
// against deadlock in replay.cpp rests on it.
//
// Critical-path list scheduling balances well but, with unit costs, fragments wide graphs:
// ties between workers fall on neighbouring tasks, so on a 1e5-task wavefront half of all
// edges crossed lists, each one an atomic decrement on another core and often a wait. So a
// second partition is computed, the level split: tasks by level, each level ordered by the
// mean position of its tasks' predecessors in their levels (the barycentre heuristic of
// layered graph drawing: neighbours stay neighbours from level to level) and cut into equal-
// cost runs, one per worker; the lists run level after level, a topological order again. It is
// used when it needs fewer counted cross edges (below) than the list schedule, or as many but
// at least one, and its simulated makespan (each edge between lists `comm` late) is within 10%
// of the list schedule's. The tie rule is for data locality: phases of block tasks joined by
// reductions (a CG iteration: q = A p per block, a dot product, x and r per block, another, p
// per block) have no edge from block k of one phase to block k of the next (the reduction
// implies it and it is dropped), so the list schedule places each phase on its own (a trace
// showed even blocks on one worker and odd ones on the other in one phase, another split in the
// next: block data changing cores at every phase), while the level split cuts each phase, in
// emission order, into the same contiguous shares. `settee-bench loop` (16 blocks, 2 threads,
// static, quiet machine) took 30-37 us per iteration with the tie rule and 48 without, back to
// back. With no counted edge at all (a chain, one list's worth of work) the list schedule stays.
// On the 1e5-task benchmark DAGs with 2 workers counted edges go from 50695 to 630 (wavefront),
// 10116 to 525 (random), 3694 to 3467 (layered); narrow or unevenly costed graphs keep the list
// schedule. Inside a
// level (independent tasks) each worker first runs the tasks that feed another list, so the
// consumers on the next level do not wait for the whole level (a cut through every level
// otherwise makes the lists meet at each one), then the rest in task order, so memory indexed
// by task is swept upwards. On one worker the plan is simply this level order.
//
// The plan is then renumbered by position (list after list, each in execution order) and only
// the cross-list edges a run must count are kept: an edge b:q -> a:k (producer position q on
// list b, consumer position k on list a) is implied when an earlier position of list a already
// waits for a position q' >= q of list b, because list b runs q before q' and list a runs that
// earlier position before k. So per consumer position at most one counted edge per producer
// list remains, and only when it raises the producer position list a has waited for. On random
// DAGs most cross edges point far back and are implied.
//
// Both plans also order each relaxed-accumulate exclusion class as a chain (they have no
// tokens).
//
// Inherited lists. A graph compiled with Graph::compile(previous) may carry, per worker count,
// the list of each task that was unchanged since `previous` (StaticPins, carry_over.cpp). The
// list schedule then puts those tasks on their lists whatever their start time there, and
// chooses for the others as above. That plan is kept while its heaviest list's load (summed
// costs) is within 10% of the heaviest of a fresh plan (computed as if nothing were inherited);
// beyond that the fresh plan is taken and the pins are dropped with the old plan. Without this bound one recompile that
// removes the tasks of one list (an object gone, a contact force field dropped) would leave the
// survivors on the other list for every later recompile. Each list still keeps the assignment
// order, so the deadlock argument is unchanged.
#include <algorithm>
#include <numeric>
#include <queue>
#include <unordered_map>

#include "compiled_data.hpp"
#include "replay.hpp"

namespace settee::runtime::detail {

void CompiledData::compute_paths() {
    const std::uint32_t n = size();
    level.assign(n, 0);
    std::uint32_t max_level = 0;
    std::size_t roots = 0, sinks = 0;
    if (cost.empty()) {
        // Every cost is 1: finish time = level + 1, span = number of levels.
        std::uint32_t last = kNone;
        for (const std::uint32_t t : topo) {
            std::uint32_t lv = 0;
            for (std::uint32_t k = pred_off[t]; k < pred_off[t + 1]; ++k) lv = std::max(lv, level[pred[k]] + 1);
            level[t] = lv;
            if (last == kNone || lv > max_level) {
                max_level = lv;
                last = t;
            }
            roots += pred_off[t] == pred_off[t + 1];
            sinks += succ_off[t] == succ_off[t + 1];
        }
        critical_end = last;
        stats.work = n;
        stats.span = n == 0 ? 0 : max_level + 1;
    } else {
        std::vector<double> finish(n, 0.0);
        double span = 0, work = 0;
        std::uint32_t last = kNone;
        for (const std::uint32_t t : topo) {
            std::uint32_t lv = 0;
            double start = 0;
            for (std::uint32_t k = pred_off[t]; k < pred_off[t + 1]; ++k) {
                lv = std::max(lv, level[pred[k]] + 1);
                start = std::max(start, finish[pred[k]]);
            }
            level[t] = lv;
            max_level = std::max(max_level, lv);
            finish[t] = start + cost[t];
            work += cost[t];
            if (last == kNone || finish[t] > span) {
                span = finish[t];
                last = t;
            }
            roots += pred_off[t] == pred_off[t + 1];
            sinks += succ_off[t] == succ_off[t + 1];
        }
        critical_end = last;
        stats.work = work;
        stats.span = span;
    }
    critical_valid = false;
    stats.parallelism = stats.span > 0 ? stats.work / stats.span : 0;
    stats.levels = n == 0 ? 0 : max_level + 1;
    stats.roots = roots;
    stats.sinks = sinks;
}

void CompiledData::compute_critical_path() {
    critical.clear();
    const std::uint32_t n = size();
    if (n == 0) return;
    if (cost.empty()) {
        // Backwards from the deepest task, each step to a predecessor one level lower.
        for (std::uint32_t t = critical_end; t != kNone;) {
            critical.push_back(t);
            std::uint32_t prev = kNone;
            for (std::uint32_t k = pred_off[t]; k < pred_off[t + 1] && prev == kNone; ++k)
                if (level[pred[k]] + 1 == level[t]) prev = pred[k];
            t = prev;
        }
    } else {
        std::vector<double> finish(n, 0.0);
        for (const std::uint32_t t : topo) {
            double start = 0;
            for (std::uint32_t k = pred_off[t]; k < pred_off[t + 1]; ++k) start = std::max(start, finish[pred[k]]);
            finish[t] = start + cost[t];
        }
        // Backwards from the latest finish, each step to the predecessor that finishes last.
        for (std::uint32_t t = critical_end; t != kNone;) {
            critical.push_back(t);
            std::uint32_t prev = kNone;
            double best = -1;
            for (std::uint32_t k = pred_off[t]; k < pred_off[t + 1]; ++k)
                if (finish[pred[k]] > best) {
                    best = finish[pred[k]];
                    prev = pred[k];
                }
            t = prev;
        }
    }
    std::reverse(critical.begin(), critical.end());
    critical_valid = true;
}

void CompiledData::set_cost(std::uint32_t t, double c) {
    if (cost.empty()) cost.assign(size(), 1.0);
    cost[t] = c;
}

void CompiledData::learn_cost(std::uint32_t t, double c) {
    set_cost(t, c);
    if (cost_learnt.empty()) cost_learnt.assign(size(), 0);
    cost_learnt[t] = 1;
}

void CompiledData::build_fine_plan() {
    const std::uint32_t n = size();
    fine = std::make_unique<DagPlan>();
    DagPlan& p = *fine;
    p.run = &run;
    p.graph = this;
    p.identity = true;
    p.size = n;
    p.nodes = std::make_unique<DagNode[]>(n);
    p.pending = std::make_unique_for_overwrite<std::int32_t[]>(n);
    p.init = std::make_unique_for_overwrite<std::int32_t[]>(n);
    p.succ_off = succ_off.data();
    p.succ = succ.data();
    for (std::uint32_t t = 0; t < n; ++t) {
        DagNode& node = p.nodes[t];
        node.fn = &dag_node_job;
        node.plan = &p;
        const auto preds = static_cast<std::int32_t>(pred_off[t + 1] - pred_off[t]);
        p.init[t] = p.pending[t] = preds;
        if (preds == 0) p.roots.push_back(t);
    }
    p.sinks = static_cast<std::uint32_t>(stats.sinks);
    p.root_seq = p.roots;
    p.chunks.resize(p.roots.size());
    for (RootChunk& c : p.chunks) {
        c.fn = &root_chunk_job;
        c.plan = &p;
    }
    if (!exclusion.empty()) {
        p.exclusion = exclusion.data();
        p.tokens = std::make_unique<ExclusionToken[]>(exclusion_classes);
    }
}

void DagPlan::ensure_fans() {
    if (fans_built) return;
    // Built aside and moved in once complete: an allocation that throws leaves the plan as it
    // was (no fans: every release is submitted one by one), and the next run tries again.
    std::vector<std::uint32_t> base(size, kNone);
    std::uint32_t slots = 0;
    for (std::uint32_t i = 0; i < size; ++i) {
        const std::uint32_t degree = succ_off[i + 1] - succ_off[i];
        if (degree < kFanMin) continue;
        base[i] = slots;
        slots += degree;  // under affinity a node may keep none of them
    }
    if (slots != 0) {
        fan = std::make_unique_for_overwrite<std::uint32_t[]>(slots);
        fan_base = std::move(base);
    }
    fans_built = true;
}

void CompiledData::ordering_successors(std::vector<std::uint32_t>& off, std::vector<std::uint32_t>& out) const {
    const std::uint32_t n = size();
    if (exclusion_chain.empty()) {
        off = succ_off;
        out = succ;
        return;
    }
    off.assign(n + 1, 0);
    for (std::uint32_t t = 0; t < n; ++t) off[t + 1] = succ_off[t + 1] - succ_off[t];
    for (const auto& [a, b] : exclusion_chain) ++off[a + 1];
    for (std::uint32_t t = 0; t < n; ++t) off[t + 1] += off[t];
    out.resize(off[n]);
    std::vector<std::uint32_t> fill(off.begin(), off.end() - 1);
    for (std::uint32_t t = 0; t < n; ++t)
        for (std::uint32_t k = succ_off[t]; k < succ_off[t + 1]; ++k) out[fill[t]++] = succ[k];
    for (const auto& [a, b] : exclusion_chain) out[fill[a]++] = b;
    // Sort and deduplicate each list (a chain edge may repeat a graph edge).
    std::uint32_t w = 0;
    for (std::uint32_t t = 0; t < n; ++t) {
        const std::uint32_t b = off[t], e = off[t + 1];
        std::sort(out.begin() + b, out.begin() + e);
        off[t] = w;
        for (std::uint32_t k = b; k < e; ++k)
            if (k == b || out[k] != out[k - 1]) out[w++] = out[k];
    }
    off[n] = w;
    out.resize(w);
}

namespace {

/// Quotient edges (deduplicated, CSR) of the task graph under `cluster`; false if cyclic.
bool build_quotient(std::uint32_t clusters, const std::vector<std::uint32_t>& cluster,
                    const std::vector<std::uint32_t>& off, const std::vector<std::uint32_t>& succ,
                    std::vector<std::uint32_t>& q_off, std::vector<std::uint32_t>& q_succ,
                    std::vector<std::int32_t>& q_indeg) {
    std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
    const auto n = static_cast<std::uint32_t>(cluster.size());
    for (std::uint32_t t = 0; t < n; ++t)
        for (std::uint32_t k = off[t]; k < off[t + 1]; ++k)
            if (cluster[t] != cluster[succ[k]]) pairs.emplace_back(cluster[t], cluster[succ[k]]);
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    q_off.assign(clusters + 1, 0);
    q_indeg.assign(clusters, 0);
    for (const auto& [a, b] : pairs) {
        ++q_off[a + 1];
        ++q_indeg[b];
    }
    for (std::uint32_t c = 0; c < clusters; ++c) q_off[c + 1] += q_off[c];
    q_succ.resize(pairs.size());
    for (std::size_t k = 0; k < pairs.size(); ++k) q_succ[k] = pairs[k].second;  // sorted by source
    // Kahn on the quotient.
    std::vector<std::int32_t> indeg = q_indeg;
    std::vector<std::uint32_t> queue;
    queue.reserve(clusters);
    for (std::uint32_t c = 0; c < clusters; ++c)
        if (indeg[c] == 0) queue.push_back(c);
    for (std::size_t h = 0; h < queue.size(); ++h)
        for (std::uint32_t k = q_off[queue[h]]; k < q_off[queue[h] + 1]; ++k)
            if (--indeg[q_succ[k]] == 0) queue.push_back(q_succ[k]);
    return queue.size() == clusters;
}

/// The cross-list edges a run must count, as (producer, consumer) positions, where list w
/// holds positions [sum of the sizes before w, + its size). Consumer positions are visited in
/// order; `seen[b]` is the latest position of producer list b that the consumer's list already
/// waited for. An edge from a position of b not after seen[b] is implied (that producer ran
/// before the earlier producer, which ran before the consumer's earlier task), so it is left
/// out; of a task's edges from one list only the latest counts.
std::vector<std::pair<std::uint32_t, std::uint32_t>> counted_cross_edges(
    const std::vector<std::vector<std::uint32_t>>& lists, const std::vector<std::uint32_t>& owner,
    const std::vector<std::uint32_t>& off, const std::vector<std::uint32_t>& out) {
    const auto n = static_cast<std::uint32_t>(owner.size());
    const auto workers = static_cast<unsigned>(lists.size());
    std::vector<std::uint32_t> pos(n), list_of(n);
    std::uint32_t k = 0;
    for (unsigned w = 0; w < workers; ++w)
        for (const std::uint32_t t : lists[w]) {
            list_of[k] = w;
            pos[t] = k++;
        }
    std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;  // (consumer, producer) positions
    for (std::uint32_t t = 0; t < n; ++t)
        for (std::uint32_t e = off[t]; e < off[t + 1]; ++e)
            if (owner[out[e]] != owner[t]) edges.emplace_back(pos[out[e]], pos[t]);
    std::sort(edges.begin(), edges.end());
    std::vector<std::pair<std::uint32_t, std::uint32_t>> kept;
    std::vector<std::int64_t> seen(workers, -1), best(workers, -1);
    unsigned consumer_list = workers;
    for (std::size_t e = 0; e < edges.size();) {
        const std::uint32_t c = edges[e].first;
        if (list_of[c] != consumer_list) {
            consumer_list = list_of[c];
            std::fill(seen.begin(), seen.end(), -1);
        }
        std::size_t f = e;
        for (; f < edges.size() && edges[f].first == c; ++f) {
            const std::uint32_t b = list_of[edges[f].second];
            best[b] = std::max<std::int64_t>(best[b], edges[f].second);
        }
        for (std::size_t g = e; g < f; ++g) {
            const std::uint32_t b = list_of[edges[g].second];
            if (best[b] < 0) continue;  // already handled for this consumer
            if (best[b] > seen[b]) {
                kept.emplace_back(static_cast<std::uint32_t>(best[b]), c);
                seen[b] = best[b];
            }
            best[b] = -1;
        }
        e = f;
    }
    return kept;
}

}  // namespace

DagPlan& CompiledData::coarse_plan() {
    if (coarse) return *coarse;
    const std::uint32_t n = size();
    std::vector<std::uint32_t> off, out;
    ordering_successors(off, out);

    // Clusters by key, numbered in order of first appearance.
    std::vector<std::uint32_t> cluster(n);
    std::uint32_t clusters = 0;
    {
        std::unordered_map<std::uint64_t, std::uint32_t> by_key;
        for (std::uint32_t t = 0; t < n; ++t) {
            if (!tasks.has_cluster.empty() && tasks.has_cluster[t]) {
                auto [it, fresh] = by_key.try_emplace(tasks.cluster[t], clusters);
                if (fresh) ++clusters;
                cluster[t] = it->second;
            } else {
                cluster[t] = clusters++;
            }
        }
    }
    std::vector<std::uint32_t> q_off, q_succ;
    std::vector<std::int32_t> q_indeg;
    if (!build_quotient(clusters, cluster, off, out, q_off, q_succ, q_indeg)) {
        // Split into (cluster, stage) jobs; see the design note.
        std::vector<std::uint32_t> stage(n, 0);
        for (const std::uint32_t t : topo)
            for (std::uint32_t k = off[t]; k < off[t + 1]; ++k) {
                const std::uint32_t s = out[k];
                stage[s] = std::max(stage[s], stage[t] + (cluster[t] == cluster[s] ? 0u : 1u));
            }
        std::unordered_map<std::uint64_t, std::uint32_t> by_pair;
        std::uint32_t split = 0;
        for (std::uint32_t t = 0; t < n; ++t) {
            const std::uint64_t key = std::uint64_t{cluster[t]} * (std::uint64_t{n} + 1) + stage[t];
            auto [it, fresh] = by_pair.try_emplace(key, split);
            if (fresh) ++split;
            cluster[t] = it->second;
        }
        clusters = split;
        build_quotient(clusters, cluster, off, out, q_off, q_succ, q_indeg);
    }

    coarse = std::make_unique<DagPlan>();
    DagPlan& p = *coarse;
    p.run = &run;
    p.graph = this;
    p.identity = false;
    p.size = clusters;
    // Members of each cluster in topological order.
    p.member_off.assign(clusters + 1, 0);
    for (std::uint32_t t = 0; t < n; ++t) ++p.member_off[cluster[t] + 1];
    for (std::uint32_t c = 0; c < clusters; ++c) p.member_off[c + 1] += p.member_off[c];
    p.members.resize(n);
    {
        std::vector<std::uint32_t> fill(p.member_off.begin(), p.member_off.end() - 1);
        for (const std::uint32_t t : topo) p.members[fill[cluster[t]]++] = t;
    }
    p.own_succ_off = std::move(q_off);
    p.own_succ = std::move(q_succ);
    p.succ_off = p.own_succ_off.data();
    p.succ = p.own_succ.data();
    p.nodes = std::make_unique<DagNode[]>(clusters);
    p.pending = std::make_unique_for_overwrite<std::int32_t[]>(clusters);
    p.init = std::make_unique_for_overwrite<std::int32_t[]>(clusters);
    for (std::uint32_t c = 0; c < clusters; ++c) {
        DagNode& node = p.nodes[c];
        node.fn = &dag_node_job;
        node.plan = &p;
        p.init[c] = p.pending[c] = q_indeg[c];
        if (q_indeg[c] == 0) p.roots.push_back(c);
        p.sinks += p.succ_off[c] == p.succ_off[c + 1];
    }
    p.root_seq = p.roots;
    p.chunks.resize(p.roots.size());
    for (RootChunk& c : p.chunks) {
        c.fn = &root_chunk_job;
        c.plan = &p;
    }
    stats.clusters = clusters;
    return p;
}

ListPlan& CompiledData::static_plan(unsigned workers) {
    if (workers == 0) workers = 1;
    for (auto& sp : statics)
        if (sp->workers == workers) return *sp;
    const std::uint32_t n = size();
    std::vector<std::uint32_t> off, out;
    ordering_successors(off, out);
    std::vector<std::uint32_t> indeg(n, 0);
    for (const std::uint32_t s : out) ++indeg[s];
    // Lists inherited from the graph this one replaced (carry_over.cpp): those tasks stay on
    // them, the list schedule chooses only for the others.
    const std::vector<std::uint32_t>* pins = nullptr;
    for (const StaticPins& sp : static_pins)
        if (sp.workers == workers && sp.owner.size() == n) pins = &sp.owner;

    // Bottom levels, in reverse topological order (valid for the chains too: they follow it).
    std::vector<double> bottom(n, 0.0);
    for (std::uint32_t i = n; i-- > 0;) {
        const std::uint32_t t = topo[i];
        double best = 0;
        for (std::uint32_t k = off[t]; k < off[t + 1]; ++k) best = std::max(best, bottom[out[k]]);
        bottom[t] = best + cost_of(t);
    }

    // List scheduling, with the tasks of `pinned` (kNone: free) on their lists whatever their
    // start time there.
    std::vector<std::uint32_t> topo_pos(n);
    for (std::uint32_t i = 0; i < n; ++i) topo_pos[topo[i]] = i;
    auto lower_priority = [&](std::uint32_t a, std::uint32_t b) {
        if (bottom[a] != bottom[b]) return bottom[a] < bottom[b];
        return topo_pos[a] > topo_pos[b];
    };
    const double comm = n == 0 ? 0 : 2.0 * stats.work / n;
    auto list_schedule = [&](const std::vector<std::uint32_t>* pinned, std::vector<std::vector<std::uint32_t>>& lists,
                             std::vector<std::uint32_t>& owner, std::vector<std::uint32_t>& etf_order) {
        std::vector<std::uint32_t> left = indeg;
        std::priority_queue<std::uint32_t, std::vector<std::uint32_t>, decltype(lower_priority)> ready(lower_priority);
        // Per task, from its predecessors assigned so far: the latest finish (m1) and its worker
        // (o1), and the latest finish on other workers (m2): it may start on o1 at max(m1, m2 +
        // comm), elsewhere at m1 + comm (approximate when o1 changes; a heuristic only).
        constexpr double kNever = -1;
        std::vector<double> m1(n, kNever), m2(n, kNever), free_at(workers, 0.0);
        std::vector<std::uint32_t> o1(n, kNone);
        owner.assign(n, 0);
        lists.assign(workers, {});
        etf_order.clear();
        etf_order.reserve(n);
        for (std::uint32_t t = 0; t < n; ++t)
            if (left[t] == 0) ready.push(t);
        while (!ready.empty()) {
            const std::uint32_t t = ready.top();
            ready.pop();
            auto start_on = [&](unsigned w) {
                double at = 0;
                if (o1[t] != kNone) at = w == o1[t] ? std::max(m1[t], m2[t] < 0 ? 0 : m2[t] + comm) : m1[t] + comm;
                return std::max(free_at[w], at);
            };
            const std::uint32_t pin = pinned != nullptr ? (*pinned)[t] : kNone;
            unsigned best = pin != kNone ? pin : o1[t] != kNone ? o1[t] : 0;
            double best_start = start_on(best);
            for (unsigned w = 0; w < workers && pin == kNone; ++w) {
                const double start = start_on(w);
                if (start < best_start) {
                    best = w;
                    best_start = start;
                }
            }
            const double finish = best_start + cost_of(t);
            free_at[best] = finish;
            owner[t] = best;
            lists[best].push_back(t);
            etf_order.push_back(t);
            for (std::uint32_t k = off[t]; k < off[t + 1]; ++k) {
                const std::uint32_t s = out[k];
                if (o1[s] == kNone) {
                    m1[s] = finish;
                    o1[s] = best;
                } else if (o1[s] == best) {
                    m1[s] = std::max(m1[s], finish);
                } else if (finish > m1[s]) {
                    m2[s] = std::max(m2[s], m1[s]);
                    m1[s] = finish;
                    o1[s] = best;
                } else {
                    m2[s] = std::max(m2[s], finish);
                }
                if (--left[s] == 0) ready.push(s);
            }
        }
    };

    // The level split: levels over the ordering edges; each level ordered by the mean position
    // of its tasks' predecessors in their own levels (the barycentre heuristic of layered graph
    // drawing), then cut into `workers` runs of equal cost.
    // A task without predecessors has no barycentre: it is placed by the data it touches, the
    // mean position of its accessed ranges in their buffers (in [0, 1]), so that the blocks k
    // of several root tasks (a CG iteration's p, M dx and w updates, which all read the
    // previous iteration's vectors) land on one worker. By emission order they did not: a
    // traced FEM step had every p block on one worker and the M dx blocks of the same points on
    // the other, and those vector tasks ran 3-4x slower than on one worker. Tasks with no
    // ranged access keep their place in the level (`fallback`).
    auto data_key = [&](std::uint32_t t, double fallback) {
        if (access_off.empty() || table == nullptr) return fallback;
        double sum = 0;
        unsigned used = 0;
        for (std::uint32_t k = access_off[t]; k < access_off[t + 1]; ++k) {
            const DataHandle& h = accesses[k].handle;
            const std::uint64_t size = table->buffers[h.buffer().value].size;
            if (size <= 1) continue;
            sum += (static_cast<double>(h.begin()) + static_cast<double>(h.end())) / (2.0 * static_cast<double>(size));
            ++used;
        }
        return used != 0 ? sum / used : fallback;
    };
    auto level_split = [&](std::vector<std::uint32_t>& order, std::vector<std::uint32_t>& own) {
        std::vector<std::uint32_t> lv(n, 0);
        std::uint32_t levels = 0;
        for (const std::uint32_t t : topo) {
            levels = std::max(levels, lv[t] + 1);
            for (std::uint32_t k = off[t]; k < off[t + 1]; ++k) lv[out[k]] = std::max(lv[out[k]], lv[t] + 1);
        }
        std::vector<std::uint32_t> lv_off(levels + 1, 0);
        for (std::uint32_t t = 0; t < n; ++t) ++lv_off[lv[t] + 1];
        for (std::uint32_t l = 0; l < levels; ++l) lv_off[l + 1] += lv_off[l];
        order.resize(n);
        {
            std::vector<std::uint32_t> fill(lv_off.begin(), lv_off.end() - 1);
            for (const std::uint32_t t : topo) order[fill[lv[t]]++] = t;
        }
        std::vector<double> sum(n, 0.0), key(n, 0.0);
        std::vector<std::uint32_t> count(n, 0);
        own.assign(n, 0);
        for (std::uint32_t l = 0; l < levels; ++l) {
            const std::uint32_t b = lv_off[l], e = lv_off[l + 1];
            for (std::uint32_t i = b; i < e; ++i) {
                const std::uint32_t t = order[i];
                key[t] = count[t] != 0 ? sum[t] / count[t] : data_key(t, (i - b + 0.5) / (e - b));
            }
            std::stable_sort(order.begin() + b, order.begin() + e,
                             [&](std::uint32_t x, std::uint32_t y) { return key[x] < key[y]; });
            double total = 0;
            for (std::uint32_t i = b; i < e; ++i) total += cost_of(order[i]);
            double prefix = 0;
            for (std::uint32_t i = b; i < e; ++i) {
                const std::uint32_t t = order[i];
                const double mid = total > 0 ? (prefix + 0.5 * cost_of(t)) / total : (i - b + 0.5) / (e - b);
                prefix += cost_of(t);
                own[t] = std::min(workers - 1, static_cast<unsigned>(mid * workers));
                const double rank = (i - b + 0.5) / (e - b);
                for (std::uint32_t k = off[t]; k < off[t + 1]; ++k) {
                    sum[out[k]] += rank;
                    ++count[out[k]];
                }
            }
        }
        // Within a level tasks are independent. Each worker's share runs its tasks that feed
        // another list first, so a consumer on the next level finds them done even while that
        // list is still on this level (without this, both lists meet at every level, in lock
        // step); then in task order, so memory indexed by task is swept upwards.
        std::vector<std::uint8_t> feeds(n, 0);
        for (std::uint32_t t = 0; t < n; ++t)
            for (std::uint32_t k = off[t]; k < off[t + 1]; ++k) feeds[t] |= own[out[k]] != own[t];
        for (std::uint32_t l = 0; l < levels; ++l)
            std::sort(order.begin() + lv_off[l], order.begin() + lv_off[l + 1], [&](std::uint32_t x, std::uint32_t y) {
                if (own[x] != own[y]) return own[x] < own[y];
                if (feeds[x] != feeds[y]) return feeds[x] > feeds[y];
                return x < y;
            });
    };
    // Makespan of a partition run in `order` (topological, each list a subsequence of it), an
    // edge between lists delaying its consumer by `comm`.
    auto simulate = [&](const std::vector<std::uint32_t>& order, const std::vector<std::uint32_t>& own) {
        std::vector<double> ready_at(n, 0.0), busy(workers, 0.0);
        double span = 0;
        for (const std::uint32_t t : order) {
            const unsigned w = own[t];
            const double finish = std::max(busy[w], ready_at[t]) + cost_of(t);
            busy[w] = finish;
            span = std::max(span, finish);
            for (std::uint32_t k = off[t]; k < off[t + 1]; ++k)
                ready_at[out[k]] = std::max(ready_at[out[k]], finish + (own[out[k]] != w ? comm : 0));
        }
        return span;
    };
    std::vector<std::vector<std::uint32_t>> lists;
    std::vector<std::uint32_t> owner, etf_order;
    if (workers == 1) {
        // Every topological order takes the same time on one worker: take the level order.
        std::vector<std::uint32_t> lv_order;
        level_split(lv_order, owner);
        lists.assign(1, std::move(lv_order));
    } else {
        // A fresh plan: the list schedule, or the level split when it counts fewer cross edges
        // (or as many, at least one) and is within 10% of the list schedule's makespan.
        list_schedule(nullptr, lists, owner, etf_order);
        std::vector<std::uint32_t> lv_order, lv_owner;
        level_split(lv_order, lv_owner);
        std::vector<std::vector<std::uint32_t>> lv_lists(workers);
        for (const std::uint32_t t : lv_order) lv_lists[lv_owner[t]].push_back(t);
        const std::size_t etf_counted = counted_cross_edges(lists, owner, off, out).size();
        const std::size_t lv_counted = counted_cross_edges(lv_lists, lv_owner, off, out).size();
        if ((lv_counted < etf_counted || (lv_counted == etf_counted && lv_counted > 0)) &&
            simulate(lv_order, lv_owner) <= 1.1 * simulate(etf_order, owner)) {
            lists = std::move(lv_lists);
            owner = std::move(lv_owner);
        }
        // Inherited lists keep their tasks where they ran, unless that loads the heaviest list
        // more than 10% beyond the fresh plan's heaviest: a recompile that removed one list's
        // tasks (an object gone) would otherwise leave the survivors on the other list for
        // good. Loads, not simulated makespans: an unchanged stream inherits the very partition
        // a fresh plan would choose (equal loads), but the pinned list schedule orders it
        // differently from the level split, which alone moves the simulated makespan by up to
        // about 10%.
        if (pins != nullptr) {
            std::vector<std::vector<std::uint32_t>> pin_lists;
            std::vector<std::uint32_t> pin_owner, pin_order;
            list_schedule(pins, pin_lists, pin_owner, pin_order);
            auto heaviest = [&](const std::vector<std::uint32_t>& own) {
                std::vector<double> load(workers, 0.0);
                for (std::uint32_t t = 0; t < n; ++t) load[own[t]] += cost_of(t);
                return *std::max_element(load.begin(), load.end());
            };
            if (heaviest(pin_owner) <= 1.1 * heaviest(owner)) {
                lists = std::move(pin_lists);
                owner = std::move(pin_owner);
            }
        }
    }

    auto plan = std::make_unique<ListPlan>();
    ListPlan& p = *plan;
    p.run = &run;
    p.graph = this;
    p.workers = workers;
    p.list_off.assign(workers + 1, 0);
    for (unsigned w = 0; w < workers; ++w) {
        p.list_off[w + 1] = p.list_off[w] + static_cast<std::uint32_t>(lists[w].size());
        p.tasks.insert(p.tasks.end(), lists[w].begin(), lists[w].end());
        p.nonempty += !lists[w].empty();
    }
    p.owner = std::move(owner);
    p.fns.resize(n);
    for (std::uint32_t k = 0; k < n; ++k) p.fns[k] = tasks.fns[p.tasks[k]];
    std::vector<std::uint32_t> list_of(n);
    for (unsigned w = 0; w < workers; ++w)
        for (std::uint32_t k = p.list_off[w]; k < p.list_off[w + 1]; ++k) list_of[k] = w;
    for (std::uint32_t t = 0; t < n; ++t)
        for (std::uint32_t k = off[t]; k < off[t + 1]; ++k) p.raw_cross_edges += p.owner[out[k]] != p.owner[t];
    std::vector<std::pair<std::uint32_t, std::uint32_t>> kept = counted_cross_edges(lists, p.owner, off, out);
    std::sort(kept.begin(), kept.end());
    p.init.assign(n, 0);
    p.cross_off.assign(n + 1, 0);
    p.cross.reserve(kept.size());
    for (const auto& [producer, consumer] : kept) {
        ++p.cross_off[producer + 1];
        ++p.init[consumer];
        p.cross.push_back({consumer, list_of[consumer]});
    }
    for (std::uint32_t k = 0; k < n; ++k) p.cross_off[k + 1] += p.cross_off[k];
    p.pending = std::make_unique<std::int32_t[]>(n);
    for (std::uint32_t k = 0; k < n; ++k) {
        if (p.init[k] != 0) ++p.init[k];  // + the runner's arrival
        p.pending[k] = p.init[k];
    }
    // Nested runs: a loop or composite task (marked as such by emit_loop and emit with a
    // graph, whatever category it was given afterwards) runs its sub-graph with that
    // sub-graph's own static plan, over every worker, only when every other such task on
    // another list is its ancestor or descendant (so none can run beside it). Where loops of several objects can run side by side (22 CG loops on
    // 2 workers in SOFA's torus chain), each body split over both workers made every body wait
    // on the other list and moved its blocks between workers: a traced step had 509 of 544
    // body runs on both workers, the bodies' tasks 1.6-3x slower than under fine, and steps
    // 2.6x longer. Those bodies now run as under fine (on the loop's worker, their tasks kept
    // where they last ran); a lone loop (a large FEM object, the CG benchmark) keeps its split.
    // Ancestry by bitsets of containers propagated in topological order; past 512 containers
    // (or 4M words of bits) every container counts as running beside another.
    p.nested_static.assign(n, 1);
    {
        const std::vector<std::uint32_t>& containers = container_tasks;
        std::vector<std::uint32_t> index(containers.empty() ? 0 : n, kNone);
        for (std::uint32_t i = 0; i < containers.size(); ++i) index[containers[i]] = i;
        const std::size_t c = containers.size(), words = (c + 63) / 64;
        p.containers = c;
        if (c > 512 || static_cast<std::size_t>(n) * words > (std::size_t{1} << 22)) {
            for (const std::uint32_t t : containers) p.nested_static[t] = 0;
        } else if (c > 1) {
            std::vector<std::uint64_t> anc(static_cast<std::size_t>(n) * words, 0);  // containers above each task
            for (const std::uint32_t t : topo) {
                const std::uint64_t* from = anc.data() + static_cast<std::size_t>(t) * words;
                for (std::uint32_t k = off[t]; k < off[t + 1]; ++k) {
                    std::uint64_t* to = anc.data() + static_cast<std::size_t>(out[k]) * words;
                    for (std::size_t w = 0; w < words; ++w) to[w] |= from[w];
                    if (index[t] != kNone) to[index[t] / 64] |= std::uint64_t{1} << (index[t] % 64);
                }
            }
            auto above = [&](std::uint32_t t, std::uint32_t i) {
                return (anc[static_cast<std::size_t>(t) * words + i / 64] >> (i % 64) & 1) != 0;
            };
            for (std::uint32_t i = 0; i < c; ++i)
                for (std::uint32_t j = 0; j < c; ++j) {
                    const std::uint32_t a = containers[i], b = containers[j];
                    if (p.owner[a] == p.owner[b] || above(a, j) || above(b, i)) continue;
                    p.nested_static[a] = 0;  // b can run beside a, on another worker
                    break;
                }
        }
        for (const std::uint32_t t : containers) p.split_containers += p.nested_static[t];
    }
    p.runners.resize(workers);
    for (unsigned w = 0; w < workers; ++w) {
        p.runners[w].fn = &list_runner_job;
        p.runners[w].plan = &p;
        p.runners[w].list = w;
    }
    statics.push_back(std::move(plan));
    return *statics.back();
}

}  // namespace settee::runtime::detail
