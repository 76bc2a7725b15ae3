// bench/graph_workload.hpp — what every runtime of `settee-bench graph` runs, and how it is checked.
//
// One GraphCase is a synthetic graph (settee/runtime/synthetic_graph.hpp) plus a topological
// order of it. Every runtime (settee's strategies, oneTBB flow_graph, OpenMP `depend` tasks, the
// serial loop) runs the same TaskBody on every task:
//
//   mine = count[t] + 1                  // this replay's number for t
//   for p in preds(t): count[p] == mine  // each predecessor already ran in this replay
//   spin(cost[t])                        // optional busy work
//   count[t] = mine                      // exactly once: after replay r every count is r
//
// So ordering is checked inside the task (a predecessor that has not finished still holds the
// previous replay's number) and exactly-once after each timed repetition (Checker::finish_rep:
// every count equals the number of replays so far, no order violation was recorded). The check
// reads only the task's own predecessors, like a real task reads its inputs: no shared counter
// that would turn every task into a cross-core cache-line transfer. The counters are relaxed
// atomics so that a broken runtime is a detected failure, not undefined behaviour; the runtimes'
// own synchronisation provides the happens-before that makes the values meaningful.
//
// Every configuration (a runtime with a strategy at a thread count) becomes a Contender of the
// harness (bench_common.hpp) with its own Checker; the contenders of one (shape, size, threads)
// are built together and their repetitions run round-robin (run_contenders), so load from
// outside hits them alike. A repetition replays the graph k times (small graphs: enough replays
// to cover --min-tasks-per-rep tasks, within --rep-budget-ms); the reported times are per replay.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "settee/runtime/synthetic_graph.hpp"

namespace settee::bench::graph {

/// The per-task body all runtimes call. Trivially copyable; call from any thread.
struct TaskBody {
    const std::uint32_t* pred_begin = nullptr;
    const std::uint32_t* preds = nullptr;
    std::atomic<std::uint32_t>* count = nullptr;
    const std::uint64_t* cost_ns = nullptr;  ///< null when every cost is zero
    const runtime::BusyWork* work = nullptr;
    std::atomic<std::uint64_t>* violations = nullptr;

    void operator()(std::uint32_t t) const noexcept {
        // relaxed: the runtime's edge p -> t orders p's store before this load.
        const std::uint32_t mine = count[t].load(std::memory_order_relaxed) + 1;
        for (std::uint32_t i = pred_begin[t], e = pred_begin[t + 1]; i < e; ++i)
            if (count[preds[i]].load(std::memory_order_relaxed) != mine) [[unlikely]]
                violations->fetch_add(1, std::memory_order_relaxed);
        if (cost_ns != nullptr) keep(work->spin(cost_ns[t]));
        // relaxed: published to successors by the runtime's completion of t.
        count[t].store(mine, std::memory_order_relaxed);
    }
};

/// Per-configuration state: one counter per task. Main thread only, between replays.
class Checker {
public:
    Checker(const runtime::SyntheticGraph& graph, const runtime::BusyWork& work);

    /// The body to run on every task.
    [[nodiscard]] TaskBody body() noexcept;

    /// After `replays` more replays: checks every count and the violation counter. Returns the
    /// task count when everything is right; otherwise prints the first bad task to stderr and
    /// returns a value with the top bit set (the Reporter then aborts).
    std::uint64_t finish_rep(unsigned replays, const char* who);

private:
    const runtime::SyntheticGraph& graph_;
    const runtime::BusyWork& work_;
    std::unique_ptr<std::atomic<std::uint32_t>[]> count_;
    std::atomic<std::uint64_t> violations_{0};
    std::uint32_t replays_done_ = 0;
};

/// Build time of a graph. The graph that is replayed is built first, after fresh_heap() (as an
/// application builds its graph once); that build is `cold_ns` (it pays for first-touch page
/// faults). Then a spare copy is built once untimed and three times timed, destroyed in between:
/// `median_ns` and `min_ns` of those are the warm build cost.
struct BuildTiming {
    double median_ns = -1;  ///< < 0: nothing was built
    double min_ns = -1;
    double cold_ns = -1;
};

/// One benchmark instance: the graph, a topological order, and how the repetitions are sized.
struct GraphCase {
    runtime::SyntheticGraph graph;
    std::vector<std::uint32_t> order;
    /// Replays per timed repetition: enough to cover --min-tasks-per-rep tasks...
    unsigned max_replays_per_rep = 1;
    /// ...but fewer when that many replays would take longer than this (slow peers).
    double rep_budget_ns = 20e6;
    const runtime::BusyWork* work = nullptr;
    /// The settee runner's annotation build timing, measured once per graph (it does not depend
    /// on the thread count).
    mutable std::optional<BuildTiming> annotated_build;
};

/// Options of the settee runner (graph_settee.cpp).
struct SetteeOptions {
    /// Graph strategies to run on the first selected executor strategy.
    std::vector<std::string> graph_strategies{"fine", "coarse", "static", "affinity"};
    /// Graph strategies to run on the other executor strategies.
    std::vector<std::string> other_executor_strategies{"fine"};
    /// Tasks per cluster for the coarse strategy (consecutive runs of a topological order).
    std::uint32_t cluster_tasks = 64;
    /// Graphs larger than this are not also built from annotations (that build is timed only).
    std::uint32_t annotation_build_max_tasks = 200000;
    /// If not empty: a folder where one traced replay of each settee configuration is written
    /// as Chrome Trace Event JSON (after the timed repetitions; not timed).
    std::string trace_dir;
};

/// Adds the settee runner's options to the graph subcommand.
void add_settee_options(CLI::App& sub, SetteeOptions& options);

/// The (shape, size, thread count) the contenders being built are for.
struct RunSpec {
    BenchContext* ctx = nullptr;
    const SetteeOptions* settee = nullptr;
    const GraphCase* gc = nullptr;
    unsigned threads = 1;
};

/// Makes the heap predictable for the whole graph subcommand (glibc: every allocation from the
/// main heap, no automatic trimming), so that a freed graph's memory stays mapped and a rebuild
/// does not pay page faults again: warm builds measure the builder, not the kernel.
void configure_heap() noexcept;

/// Returns freed heap memory to the system (glibc: malloc_trim), so that the graph built next is
/// laid out on fresh memory whatever ran before it. Called before each runtime builds the graph
/// it replays: a oneTBB graph built on the scattered free lists a destroyed graph leaves behind
/// replays 3-5x slower than one built on fresh memory.
void fresh_heap() noexcept;

/// See BuildTiming. `build_spare()` builds the spare copy and returns its build time in ns,
/// `destroy_spare()` destroys it. Fewer timed builds when one takes longer than half a second (none
/// after the first when that one does).
template <class Build, class Destroy>
BuildTiming time_builds(double cold_ns, Build&& build_spare, Destroy&& destroy_spare) {
    const double first = build_spare();
    if (first > 5e8) {  // too slow to repeat: the first build is all there is
        destroy_spare();
        return {first, first, cold_ns};
    }
    std::vector<double> ns;
    for (int i = 0; i < 3; ++i) {
        destroy_spare();
        ns.push_back(build_spare());
        if (ns.back() > 5e8) break;
    }
    destroy_spare();
    std::sort(ns.begin(), ns.end());
    return {ns[ns.size() / 2], ns.front(), cold_ns};
}

/// What a runner hands to add_contender for one configuration.
struct ContenderSpec {
    std::string runtime;   ///< settee, tbb, omp, serial
    std::string strategy;  ///< the construct or strategy label
    unsigned threads = 1;
    std::shared_ptr<Checker> checker;  ///< the configuration's own counters
    /// One replay of the graph (capturing whatever resources it needs by shared_ptr).
    std::function<void()> replay;
    BuildTiming build;     ///< how long building took (median_ns < 0: no build step)
    Json extra = Json::object();
    /// Called once after the timed repetitions, before the record is reported (traces).
    std::function<void(Record&)> after;
};

/// Sizes the configuration's repetitions (two untimed, validated replays: the faster one decides
/// how many replays a repetition holds), then appends its Contender to `out`. The contender
/// reports per-replay times and the graph fields (shape, edges, cost, seed, replays_per_rep,
/// replays_per_s, build_*).
void add_contender(const RunSpec& spec, ContenderSpec cs, std::vector<Contender>& out);

/// Runs `replays` more replays' worth of checks on `checker` outside the timed repetitions
/// (traced runs); aborts on a failure (the Checker has printed what went wrong).
void check_or_abort(const GraphCase& gc, Checker& checker, unsigned replays, const char* who);

// ---- the runtimes (one file each): each appends its configurations to `out` ----
void add_serial(const RunSpec& spec, std::vector<Contender>& out);  // graph_main.cpp
void add_settee(const RunSpec& spec, std::vector<Contender>& out);  // graph_settee.cpp: every selected strategy
#ifdef SETTEE_BENCH_HAS_TBB
void add_tbb(const RunSpec& spec, std::vector<Contender>& out);  // graph_tbb.cpp
#endif
#ifdef SETTEE_BENCH_HAS_OMP
void add_omp(const RunSpec& spec, std::vector<Contender>& out);  // graph_omp.cpp
#endif

}  // namespace settee::bench::graph
