// settee/runtime/strategy.hpp — how a compiled graph is mapped onto executor jobs.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "settee/runtime/run_params.hpp"

namespace settee::runtime {

/// Graph-level execution strategies. Every strategy runs every task exactly once per run, after
/// all its predecessors, so all give the same results (bitwise, with deterministic accumulates).
enum class Strategy : std::uint8_t {
    /// Every task is a job; a finishing task releases its successors, runs one of them inline
    /// and submits the others.
    fine,
    /// Tasks grouped by cluster key; each cluster is one job that runs its tasks in topological
    /// order; clusters run in parallel as their own DAG (the quotient graph).
    coarse,
    /// Critical-path list scheduling onto concurrency() workers, computed once per worker count;
    /// each worker's task list is one job, replayed in the same order every run. A loop or
    /// composite task runs its sub-graph with the sub-graph's own static plan only when no
    /// other loop or composite on another list can run beside it; otherwise as under fine.
    static_partition,
    /// As fine, but released tasks go to the worker that ran them in the previous run: grouped
    /// by that worker, each group offered (Executor::submit_to) as one job that hands the rest
    /// of its group on from there.
    affinity,
};

inline constexpr std::array<Strategy, 4> all_strategies{Strategy::fine, Strategy::coarse,
                                                        Strategy::static_partition, Strategy::affinity};

/// "fine", "coarse", "static", "affinity".
[[nodiscard]] const char* to_string(Strategy strategy) noexcept;

/// Parses the names to_string() returns (also "static_partition", "static-partition"); throws
/// std::invalid_argument naming the bad value and the accepted ones.
[[nodiscard]] Strategy parse_strategy(std::string_view name);

/// Per-run options of CompiledGraph::run().
struct RunOptions {
    Strategy strategy = Strategy::fine;
    /// Record each task's worker, start and end into per-task slots preallocated by
    /// CompiledGraph::set_tracing(true) (or on the first traced run); see chrome_trace().
    bool trace = false;
    /// Fill CompiledGraph::last_run_stats(): wall time, and per-worker tasks, steals and idle
    /// time from Executor::worker_stats(). Reading the executor's statistics allocates, so a run
    /// with stats on is outside the no-allocation guarantee.
    bool stats = false;
    /// What TaskContext::params<T>() returns in this run (see run_params.hpp).
    RunParams params;
};

}  // namespace settee::runtime
