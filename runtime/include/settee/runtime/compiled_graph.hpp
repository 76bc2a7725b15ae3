// settee/runtime/compiled_graph.hpp — a task graph compiled to flat arrays, replayed many times.
//
// compile() turns the builder's stream into: successor lists in CSR form, predecessor counts,
// a topological order, levels, per-task cost estimates, the critical path, total work, span and
// parallelism. run() replays it on an Executor with one of the graph strategies (strategy.hpp)
// without touching the heap: every job is embedded in a node allocated at compile time (or when
// a strategy is first prepared for a worker count), every counter is reset in place. What is
// allocated on first use, once: the coarse plan, a static plan per worker count, the fan-out
// slots of the fine and coarse plans, the affinity buckets and per-task worker records
// (prepare() does all of these), trace slots
// (set_tracing(true)).
//
//   CompiledGraph step = graph.compile();
//   step.prepare(Strategy::static_partition, exec.concurrency());  // optional: plan up front
//   for (int i = 0; i < steps; ++i) step.run(exec, Strategy::static_partition);
//
// Exceptions: a task that throws cancels the rest of its run: tasks that have not started are
// skipped (not called) but still released, so the run completes. run() then rethrows the first
// exception recorded (the first to reach the run's error slot, in real time). The graph stays
// usable: the next run starts from scratch.
//
// Visibility across run(). Everything the calling thread wrote before run() (the run's
// parameters, bound storage, data the closures capture) is visible to every task of the run
// (run() submits the first jobs after its writes; a submit happens-before the job runs). Every
// write of every task is visible to the caller when run() returns (the last finishing job's
// release reaches the waiter through the run's completion counter). The same holds for a
// nested run (TaskContext::run) with the enclosing task in the caller's place: the enclosing
// task's writes before ctx.run() are visible to the sub-graph's tasks, theirs to it afterwards.
// Parameters: run(exec, strategy, params) hands every task of that run (and of the runs nested
// in it, unless they pass their own) a typed pointer, read with TaskContext::params<T>().
//
//   struct Step { double dt; };
//   Step step{1e-3};
//   c.run(exec, Strategy::fine, step);   // tasks: ctx.params<const Step>().dt
#pragma once

#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <iterator>
#include <memory>
#include <optional>
#include <ranges>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <typeinfo>
#include <vector>

#include "settee/runtime/data_handle.hpp"
#include "settee/runtime/strategy.hpp"
#include "settee/runtime/task_id.hpp"

namespace settee::scheduler {
class Executor;
}

namespace settee::runtime {

class Graph;
class TaskContext;

namespace detail {
struct CompiledData;
}

/// Shape of a compiled graph. Work and span are in the unit of the cost estimates.
struct GraphStats {
    std::size_t tasks = 0;
    std::size_t edges = 0;           ///< after deduplication and reduction
    std::size_t inferred_edges = 0;  ///< produced by dependency inference (deduplicated per task)
    std::size_t explicit_edges = 0;  ///< given with precede/succeed
    std::size_t removed_edges = 0;   ///< dropped as implied by another predecessor
    std::size_t roots = 0;           ///< tasks without predecessors
    std::size_t sinks = 0;           ///< tasks without successors
    std::size_t levels = 0;          ///< longest path, in tasks
    std::size_t clusters = 0;        ///< jobs of Strategy::coarse
    double work = 0;                 ///< sum of costs
    double span = 0;                 ///< costliest path
    double parallelism = 0;          ///< work / span (0 for an empty graph)
};

/// What one worker did during a run (stats runs only).
struct WorkerRunStats {
    std::uint64_t tasks = 0;  ///< tasks of this graph it ran (traced or stats runs)
    std::uint64_t jobs = 0;   ///< executor jobs it ran (any graph)
    std::uint64_t steals = 0;
    std::uint64_t steal_attempts = 0;
    std::uint64_t parks = 0;
    std::uint64_t idle_ns = 0;
};

/// One run, as measured by a run with RunOptions::stats.
struct RunStats {
    Strategy strategy = Strategy::fine;
    unsigned workers = 0;        ///< executor concurrency
    std::size_t tasks = 0;
    std::size_t edges = 0;
    double work = 0;
    double span = 0;
    double parallelism = 0;
    std::uint64_t wall_ns = 0;
    std::uint64_t tasks_outside = 0;  ///< tasks run by a thread outside the pool (the caller)
    std::vector<WorkerRunStats> per_worker;  ///< empty when the executor gives no statistics
};

/// The task time of one category in the last traced run (CompiledGraph::category_times).
struct CategoryTime {
    std::string category;
    std::uint64_t tasks = 0;    ///< tasks (and sub-graph tasks, parallel_for blocks) timed
    std::uint64_t busy_ns = 0;  ///< the sum of their durations
};

/// How well a static partition keeps work apart (CompiledGraph::static_partition_stats).
struct StaticPartitionStats {
    unsigned lists = 0;              ///< non-empty worker lists
    std::size_t cross_edges = 0;     ///< edges between tasks on different lists
    std::size_t counted_edges = 0;   ///< of those, the ones a run counts (the others are implied)
    /// Loop and composite tasks (emit_loop, emit with a graph) whose sub-graphs run with their
    /// own static plans over every worker; the others' run as under fine, because another such
    /// task on another list can run beside them (see Strategy::static_partition).
    std::size_t split_containers = 0;
    std::size_t containers = 0;  ///< loop and composite tasks
};

/// One access annotation as compiled (for DOT, tools and tests).
struct AccessRecord {
    DataHandle handle;
    Access access = Access::read;
    AccumulateOrder order = AccumulateOrder::deterministic;
};

/// A compiled, replayable graph. Move-only. One run at a time: run() from two threads at once,
/// or a graph that runs itself, throws std::logic_error. Queries are for quiet moments (no run).
class CompiledGraph {
public:
    /// An empty graph: run() returns at once.
    CompiledGraph();
    ~CompiledGraph();
    CompiledGraph(CompiledGraph&&) noexcept;
    CompiledGraph& operator=(CompiledGraph&&) noexcept;
    CompiledGraph(const CompiledGraph&) = delete;
    CompiledGraph& operator=(const CompiledGraph&) = delete;

    /// Runs every task once and returns when all have finished; rethrows the first exception.
    /// Call from any thread; inside a task prefer TaskContext::run (same executor and strategy).
    /// Waits with Executor::suspend (a pool worker on a fiber runs other jobs meanwhile). The
    /// first run with a strategy and worker count prepares its plan (allocates); later runs do
    /// not allocate. A moved-from graph throws std::logic_error.
    void run(scheduler::Executor& exec, Strategy strategy = Strategy::fine);
    void run(scheduler::Executor& exec, const RunOptions& options);
    /// As run(exec, strategy), with `params` readable by every task (TaskContext::params).
    void run(scheduler::Executor& exec, Strategy strategy, RunParams params);

    /// Builds the plan of `strategy` for `workers` workers now, so that the first run does not
    /// allocate. Static partition plans are kept per worker count; a later prepare or run with
    /// another count computes a new one.
    void prepare(Strategy strategy, unsigned workers);

    // ---- storage bound at run time -----------------------------------------------------------
    /// Binds `storage` to the typed buffer of `buffer` (declared with Graph::buffer<T>): tasks
    /// reach it with TaskContext::data<T>(). Its size must be the buffer's; span<const T> binds
    /// it read-only. Not while running. Throws std::invalid_argument naming the buffer for a
    /// wrong element type, size, or an untyped buffer. Nothing watches a span: rebind it when
    /// the memory moves.
    template <class T>
    void bind(const DataHandle& buffer, std::span<T> storage) {
        bind_impl(buffer, typeid(std::remove_cv_t<T>), std::is_const_v<T>,
                  const_cast<void*>(static_cast<const void*>(storage.data())), storage.size(), nullptr, nullptr);
    }
    /// Binds the storage `container` (a std::vector, std::array, ...) holds now, and watches
    /// it: a run that finds it holding other storage (reallocated, resized) throws naming the
    /// buffer until bind() is called again. The container must outlive the graph's runs (or
    /// be rebound). A const container binds read-only.
    template <class C>
        requires(std::ranges::contiguous_range<C&> && std::ranges::sized_range<C&> &&
                 !std::is_same_v<std::remove_cvref_t<C>, std::span<std::remove_reference_t<std::ranges::range_reference_t<C&>>>>)
    void bind(const DataHandle& buffer, C& container) {
        using E = std::remove_reference_t<std::ranges::range_reference_t<C&>>;
        bind_impl(buffer, typeid(std::remove_cv_t<E>), std::is_const_v<E>,
                  const_cast<void*>(static_cast<const void*>(std::ranges::data(container))),
                  std::ranges::size(container), &container,
                  [](const void* c, const void* data, std::uint64_t size) noexcept {
                      C& cc = *static_cast<C*>(const_cast<void*>(c));
                      return static_cast<const void*>(std::ranges::data(cc)) == data &&
                             static_cast<std::uint64_t>(std::ranges::size(cc)) == size;
                  });
    }
    /// Forgets the storage of `buffer`'s typed buffer: the next run throws until it is bound.
    void unbind(const DataHandle& buffer);
    /// True when `buffer`'s typed buffer is bound (a watched container may have moved since).
    [[nodiscard]] bool bound(const DataHandle& buffer) const;

    // ---- structure ---------------------------------------------------------------------------
    [[nodiscard]] std::string_view name() const noexcept;
    [[nodiscard]] std::size_t task_count() const noexcept;
    [[nodiscard]] std::size_t edge_count() const noexcept;
    [[nodiscard]] bool empty() const noexcept { return task_count() == 0; }
    [[nodiscard]] std::string_view task_name(TaskId t) const;
    [[nodiscard]] std::string_view task_category(TaskId t) const;
    /// The cluster key given with TaskBuilder::cluster, if any.
    [[nodiscard]] std::optional<std::uint64_t> task_cluster(TaskId t) const;
    [[nodiscard]] double task_cost(TaskId t) const;
    /// Successors / predecessors of t, as task indices ascending.
    [[nodiscard]] std::span<const std::uint32_t> successors(TaskId t) const;
    [[nodiscard]] std::span<const std::uint32_t> predecessors(TaskId t) const;
    [[nodiscard]] std::span<const AccessRecord> accesses(TaskId t) const;
    [[nodiscard]] std::string_view buffer_name(BufferId b) const;
    /// All tasks, predecessors before successors: emission order when no explicit edge points
    /// backwards, else Kahn's order.
    [[nodiscard]] std::span<const std::uint32_t> topological_order() const noexcept;
    /// Level of t: 0 for roots, else 1 + the largest level of its predecessors.
    [[nodiscard]] std::uint32_t level(TaskId t) const;
    /// The costliest path, root first (computed on the first call after compile or a cost
    /// change).
    [[nodiscard]] std::span<const std::uint32_t> critical_path() const;
    [[nodiscard]] const GraphStats& stats() const noexcept;

    /// Replaces a cost estimate (for instance by a measured duration); span, critical path and
    /// static partition plans are recomputed. Set and measured costs (not those given at emit)
    /// carry over to the same task of a graph compiled with Graph::compile(previous).
    void set_cost(TaskId t, double estimate);
    /// Sets every task's cost to its duration in the last traced run (ns; skipped tasks keep
    /// theirs). Returns false, changing nothing, when no traced run has completed.
    bool costs_from_trace();

    // ---- strategies --------------------------------------------------------------------------
    /// The static partition for `workers` workers: the worker each task is mapped to (computed
    /// on first use for that count).
    [[nodiscard]] std::span<const std::uint32_t> static_mapping(unsigned workers);
    /// Cross-list edges of that partition: all of them, and those a run synchronises on (one
    /// atomic decrement each); computed on first use for that count, as static_mapping.
    [[nodiscard]] StaticPartitionStats static_partition_stats(unsigned workers);
    /// The worker that ran t in the last run that recorded it (affinity, traced and stats runs),
    /// -1 when unknown or when it ran outside the pool. Before this graph's first such run, a
    /// graph compiled with Graph::compile(previous) has the record of the same task there.
    [[nodiscard]] int last_worker(TaskId t) const;

    // ---- observability -----------------------------------------------------------------------
    /// Preallocates the per-task trace slots (on) or frees them (off).
    void set_tracing(bool on);
    [[nodiscard]] bool has_trace() const noexcept;
    /// Chrome Trace Event JSON of the last traced run: one "X" event per task that ran (name,
    /// category, start and duration in microseconds, tid = worker, the caller's thread after the
    /// workers), with thread-name metadata. Opens in Perfetto and chrome://tracing.
    void write_chrome_trace(std::ostream& out) const;
    [[nodiscard]] std::string chrome_trace() const;
    /// The same for the last traced runs of several graphs run one after another (a step and
    /// the detection that follows it): one trace on one time base, so each run's tasks appear
    /// where they ran; the args of each event also name its graph. An untraced graph adds no
    /// events. Throws std::invalid_argument for a null or moved-from graph.
    static void write_chrome_trace(std::ostream& out, std::span<const CompiledGraph* const> graphs);
    [[nodiscard]] static std::string chrome_trace(std::span<const CompiledGraph* const> graphs);
    /// Task time per category in the last run, when it was traced (else empty), categories in
    /// order of first appearance (this graph's tasks, then the sub-graph tasks and blocks they
    /// ran). A task that ran a sub-graph (a loop, a composite) or parallel_for blocks is left
    /// out and what it ran is counted instead, each sub-graph task under its own category and
    /// the blocks under "parallel_for", so no time counts twice and a loop's iterations count as
    /// the force, vector and other tasks of its body; the container's own time outside them
    /// (a loop's condition, the work before a parallel_for) is not counted. A task that blocks
    /// counts its wait. Busy time, not wall time: on several workers the sums can exceed the
    /// run's wall time.
    [[nodiscard]] std::vector<CategoryTime> category_times() const;
    /// Graphviz DOT: a node per task labelled with its name and its reads and writes, an edge
    /// per dependency.
    void write_dot(std::ostream& out) const;
    [[nodiscard]] std::string dot() const;
    /// Statistics of the last run made with RunOptions::stats.
    [[nodiscard]] const RunStats& last_run_stats() const noexcept;

private:
    friend class Graph;
    friend class TaskContext;
    explicit CompiledGraph(std::unique_ptr<detail::CompiledData> d) noexcept;
    /// `parent`: the graph whose task runs this one (TaskContext::run), if any; a graph built
    /// on the same buffer table (a sub-graph body) uses the parent run's bindings.
    void run_impl(scheduler::Executor& exec, const RunOptions& options, detail::CompiledData* parent = nullptr);
    void bind_impl(const DataHandle& buffer, const std::type_info& type, bool read_only, void* data,
                   std::uint64_t size, const void* container,
                   bool (*still)(const void*, const void*, std::uint64_t) noexcept);

    std::unique_ptr<detail::CompiledData> d_;
};

}  // namespace settee::runtime
