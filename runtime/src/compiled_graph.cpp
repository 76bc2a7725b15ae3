// runtime/src/compiled_graph.cpp — CompiledGraph: run(), plans on demand, queries; TaskContext.
#include "settee/runtime/compiled_graph.hpp"

#include <chrono>
#include <span>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <typeinfo>
#if defined(__GNUG__)
#include <cstdlib>
#include <cxxabi.h>
#endif

#include "compiled_data.hpp"
#include "replay.hpp"
#include "settee/runtime/task_context.hpp"
#include "settee/scheduler/executor.hpp"
#include "settee/scheduler/wait_counter.hpp"

namespace settee::runtime {

using detail::CompiledData;

namespace {

/// A readable name of `t` (demangled where the ABI allows).
std::string type_name(const std::type_info& t) {
#if defined(__GNUG__)
    int status = 0;
    std::unique_ptr<char, void (*)(void*)> s(abi::__cxa_demangle(t.name(), nullptr, nullptr, &status), std::free);
    if (status == 0 && s) return s.get();
#endif
    return t.name();
}

void check_task(const CompiledData& d, TaskId t) {
    if (t.value >= d.size()) throw std::out_of_range("CompiledGraph: no task " + std::to_string(t.value));
}

}  // namespace

CompiledGraph::CompiledGraph() : d_(std::make_unique<CompiledData>()) {
    d_->build_fine_plan();
}
CompiledGraph::CompiledGraph(std::unique_ptr<CompiledData> d) noexcept : d_(std::move(d)) {}
CompiledGraph::~CompiledGraph() = default;
CompiledGraph::CompiledGraph(CompiledGraph&&) noexcept = default;
CompiledGraph& CompiledGraph::operator=(CompiledGraph&&) noexcept = default;

void CompiledGraph::run(scheduler::Executor& exec, Strategy strategy) {
    RunOptions options;
    options.strategy = strategy;
    run_impl(exec, options);
}

void CompiledGraph::run(scheduler::Executor& exec, const RunOptions& options) { run_impl(exec, options); }

void CompiledGraph::run(scheduler::Executor& exec, Strategy strategy, RunParams params) {
    RunOptions options;
    options.strategy = strategy;
    options.params = params;
    run_impl(exec, options);
}

void CompiledGraph::prepare(Strategy strategy, unsigned workers) {
    CompiledData& d = *d_;
    switch (strategy) {
        case Strategy::fine: d.fine->ensure_fans(); break;
        case Strategy::affinity:
            d.fine->ensure_fans();
            if (d.fine->bucket.size() < workers + 1) d.fine->bucket.assign(workers + 1, 0);
            if (d.ran_on.size() != d.size()) d.ran_on.assign(d.size(), -1);
            break;
        case Strategy::coarse: d.coarse_plan().ensure_fans(); break;
        case Strategy::static_partition: d.static_plan(workers); break;
    }
}

void CompiledGraph::run_impl(scheduler::Executor& exec, const RunOptions& options, CompiledData* parent) {
    if (!d_) throw std::logic_error("CompiledGraph::run: moved-from graph");
    CompiledData& d = *d_;
    if (d.running.exchange(true))
        throw std::logic_error("CompiledGraph::run: graph '" + d.name + "' is already running");
    struct Guard {
        std::atomic<bool>& running;
        ~Guard() { running.store(false); }
    } guard{d.running};
    if (d.size() == 0) return;
    // A sub-graph body inside a run of a graph on its table: that run checked the bindings.
    CompiledData* const bindings = parent != nullptr && parent->table != nullptr && parent->table == d.table ? parent : &d;
    const std::span<const std::uint32_t> typed =
        bindings == &d ? std::span<const std::uint32_t>(d.typed_buffers) : std::span<const std::uint32_t>();
    for (const std::uint32_t b : typed) {
        const detail::Binding& x = d.bindings[b];
        if (x.data == nullptr)
            throw std::logic_error("CompiledGraph::run: buffer '" + d.table->buffers[b].name + "' of graph '" + d.name +
                                   "' is not bound (CompiledGraph::bind)");
        if (x.still != nullptr && !x.still(x.container, x.data, x.size))
            throw std::logic_error("CompiledGraph::run: the container bound to buffer '" + d.table->buffers[b].name +
                                   "' of graph '" + d.name +
                                   "' holds other storage since bind() (reallocated or resized): bind it again");
    }

    const unsigned workers = exec.concurrency();
    // A sub-graph run by a task of a fine run (a loop body, once per iteration) is placed as
    // under affinity: each task is offered to the worker that ran it in the sub-graph's
    // previous run. A body replays many times within one run of its parent, and where its tasks
    // run decides whether their data stays in one core's cache: placed afresh each iteration
    // (who steals what first), the FEM scene's conjugate gradient ran its element tasks 27%
    // and its gathers 42% slower on 2 workers than on 1, against 19% and 31% with affinity
    // (bench/README.md). Only for a body wide enough to keep two workers busy (work / span at
    // least 2, unit costs): a narrow one gains nothing from being spread and is best left on
    // the loop's worker, where fine's local pushes keep it; offering its tasks to the workers
    // of its last run instead (a mailbox push and a wake-up each) made many_cubes, 64 loops of
    // 12-task bodies of tens of nanoseconds per task, 1.6x slower on 2 workers. Same tasks,
    // same edges: the results are the same bits either way.
    const bool sticky = options.strategy == Strategy::affinity ||
                        (parent != nullptr && options.strategy == Strategy::fine && d.stats.parallelism >= 2.0);
    detail::DagPlan* dag = nullptr;
    detail::ListPlan* list = nullptr;
    switch (options.strategy) {
        case Strategy::fine:
        case Strategy::affinity:
            dag = d.fine.get();
            if (sticky && dag->bucket.size() < workers + 1) dag->bucket.assign(workers + 1, 0);
            break;
        case Strategy::coarse: dag = &d.coarse_plan(); break;
        case Strategy::static_partition: list = &d.static_plan(workers); break;
    }
    if (options.trace && d.trace.size() != d.size()) d.trace.assign(d.size(), {});
    if (options.trace) d.block_trace.clear();
    const bool record_worker = sticky || options.trace || options.stats;
    if (record_worker && d.ran_on.size() != d.size()) d.ran_on.assign(d.size(), -1);

    detail::RunState& run = d.run;
    run.graph = &d;
    run.exec = &exec;
    run.workers = workers;
    run.strategy = options.strategy;
    run.trace = options.trace;
    run.affinity = sticky;
    run.record_worker = record_worker;
    run.nested_static = list != nullptr ? list->nested_static.data() : nullptr;
    run.params = options.params;
    run.bindings = bindings;
    // The inline lookup's table: empty when the buffer table is gone, so every lookup takes the
    // checked path and throws. Bindings change only between runs (bind() refuses a running graph).
    run.view = bindings->table != nullptr && !bindings->bindings.empty()
                   ? detail::BindingView{bindings->bindings.data(), static_cast<std::uint32_t>(bindings->bindings.size()),
                                         bindings->table->tag()}
                   : detail::BindingView{};
    run.cancelled.store(false, std::memory_order_relaxed);  // relaxed: published by the submits below
    run.failed.store(false, std::memory_order_relaxed);     // relaxed: as above
    run.error = nullptr;
    d.trace_complete = false;

    std::vector<scheduler::WorkerStats> before;
    if (options.stats) before = exec.worker_stats();
    const auto t0 = std::chrono::steady_clock::now();

    // A sub-graph too narrow to occupy two workers (work / span below 1.5: a chain, or nearly)
    // runs on the thread of the task that runs it, in topological order: no submit, no suspend
    // and resume per run. many_cubes' loops replay 12-task bodies of tens of nanoseconds per
    // task (work / span 1.09), for which those cost more than the tasks. Same order of
    // dependent tasks, same results.
    if (parent != nullptr && d.stats.parallelism < 1.5) {
        detail::run_inline(run);
        d.trace_complete = options.trace;
        if (std::exception_ptr e = std::exchange(run.error, nullptr)) std::rethrow_exception(e);
        return;
    }

    scheduler::WaitCounter done(exec, 1);
    run.done = &done;
    if (dag != nullptr) {
        dag->ensure_fans();
        // relaxed: published to the jobs by the submits in start_dag.
        run.units_left.store(dag->sinks, std::memory_order_relaxed);
        detail::start_dag(*dag, run, workers);
    } else {
        // relaxed: published by the submits in start_list.
        run.units_left.store(list->nonempty, std::memory_order_relaxed);
        detail::start_list(*list, run);
    }
    detail::run_deferred_jobs();
    exec.suspend(done);
    const auto t1 = std::chrono::steady_clock::now();

    d.trace_complete = options.trace;
    if (options.stats) {
        RunStats& s = d.last_stats;
        s.strategy = options.strategy;
        s.workers = workers;
        s.tasks = d.stats.tasks;
        s.edges = d.stats.edges;
        s.work = d.stats.work;
        s.span = d.stats.span;
        s.parallelism = d.stats.parallelism;
        s.wall_ns = static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count());
        const std::vector<scheduler::WorkerStats> after = exec.worker_stats();
        s.per_worker.assign(after.size(), {});
        for (std::size_t w = 0; w < after.size(); ++w) {
            const scheduler::WorkerStats b = w < before.size() ? before[w] : scheduler::WorkerStats{};
            s.per_worker[w].jobs = after[w].jobs - b.jobs;
            s.per_worker[w].steals = after[w].steals - b.steals;
            s.per_worker[w].steal_attempts = after[w].steal_attempts - b.steal_attempts;
            s.per_worker[w].parks = after[w].parks - b.parks;
            s.per_worker[w].idle_ns = after[w].idle_ns - b.idle_ns;
        }
        s.tasks_outside = 0;
        for (std::uint32_t t = 0; t < d.size(); ++t) {
            const int w = d.ran_on[t];
            if (w >= 0 && static_cast<std::size_t>(w) < s.per_worker.size())
                ++s.per_worker[static_cast<std::size_t>(w)].tasks;
            else if (w < 0)
                ++s.tasks_outside;
        }
    }
    if (std::exception_ptr e = std::exchange(run.error, nullptr)) std::rethrow_exception(e);
}

namespace {

detail::Binding& typed_binding(CompiledData& d, const DataHandle& h, const char* what) {
    if (!h.valid() || d.table == nullptr || h.table_tag() != d.table->tag() || h.buffer().value >= d.table->buffers.size())
        throw std::invalid_argument(std::string(what) + ": handle of no buffer of graph '" + d.name +
                                    "' (of another graph, or kept across its compile)");
    if (d.bindings.empty() || d.bindings[h.buffer().value].type == nullptr)
        throw std::invalid_argument(std::string(what) + ": buffer '" + d.table->buffers[h.buffer().value].name +
                                    "' of graph '" + d.name + "' has no element type (declare it with Graph::buffer<T>)");
    return d.bindings[h.buffer().value];
}

}  // namespace

void CompiledGraph::bind_impl(const DataHandle& buffer, const std::type_info& type, bool read_only, void* data,
                              std::uint64_t size, const void* container,
                              bool (*still)(const void*, const void*, std::uint64_t) noexcept) {
    if (!d_) throw std::logic_error("CompiledGraph::bind: moved-from graph");
    CompiledData& d = *d_;
    detail::Binding& b = typed_binding(d, buffer, "CompiledGraph::bind");
    const detail::BufferInfo& info = d.table->buffers[buffer.buffer().value];
    if (d.running.load()) throw std::logic_error("CompiledGraph::bind: graph '" + d.name + "' is running");
    if (*b.type != type)
        throw std::invalid_argument("CompiledGraph::bind: buffer '" + info.name + "' holds " + type_name(*b.type) +
                                    ", not " + type_name(type));
    if (size != info.size)
        throw std::invalid_argument("CompiledGraph::bind: buffer '" + info.name + "' has " + std::to_string(info.size) +
                                    " elements, the storage " + std::to_string(size));
    if (data == nullptr) throw std::invalid_argument("CompiledGraph::bind: null storage for buffer '" + info.name + "'");
    b.data = data;
    b.size = size;
    b.read_only = read_only;
    b.container = container;
    b.still = still;
}

void CompiledGraph::unbind(const DataHandle& buffer) {
    if (!d_) throw std::logic_error("CompiledGraph::unbind: moved-from graph");
    if (d_->running.load()) throw std::logic_error("CompiledGraph::unbind: graph '" + d_->name + "' is running");
    detail::Binding& b = typed_binding(*d_, buffer, "CompiledGraph::unbind");
    b = detail::Binding{b.type};
}

bool CompiledGraph::bound(const DataHandle& buffer) const {
    return typed_binding(*d_, buffer, "CompiledGraph::bound").data != nullptr;
}

std::string_view CompiledGraph::name() const noexcept { return d_->name; }
std::size_t CompiledGraph::task_count() const noexcept { return d_->size(); }
std::size_t CompiledGraph::edge_count() const noexcept { return d_->succ.size(); }

std::string_view CompiledGraph::task_name(TaskId t) const {
    check_task(*d_, t);
    const detail::NameRef r = d_->tasks.name_refs[t.value];
    return std::string_view(d_->tasks.names).substr(r.offset, r.length);
}

std::string_view CompiledGraph::task_category(TaskId t) const {
    check_task(*d_, t);
    const auto& tt = d_->tasks;
    return tt.categories[tt.category.empty() ? 0 : tt.category[t.value]];
}

std::optional<std::uint64_t> CompiledGraph::task_cluster(TaskId t) const {
    check_task(*d_, t);
    const auto& tt = d_->tasks;
    if (tt.has_cluster.empty() || !tt.has_cluster[t.value]) return std::nullopt;
    return tt.cluster[t.value];
}

double CompiledGraph::task_cost(TaskId t) const {
    check_task(*d_, t);
    return d_->cost_of(t.value);
}

std::span<const std::uint32_t> CompiledGraph::successors(TaskId t) const {
    check_task(*d_, t);
    return {d_->succ.data() + d_->succ_off[t.value], d_->succ.data() + d_->succ_off[t.value + 1]};
}

std::span<const std::uint32_t> CompiledGraph::predecessors(TaskId t) const {
    check_task(*d_, t);
    return {d_->pred.data() + d_->pred_off[t.value], d_->pred.data() + d_->pred_off[t.value + 1]};
}

std::span<const AccessRecord> CompiledGraph::accesses(TaskId t) const {
    check_task(*d_, t);
    if (d_->access_off.empty()) return {};
    return {d_->accesses.data() + d_->access_off[t.value], d_->accesses.data() + d_->access_off[t.value + 1]};
}

std::string_view CompiledGraph::buffer_name(BufferId b) const {
    if (!d_->table || b.value >= d_->table->buffers.size())
        throw std::out_of_range("CompiledGraph::buffer_name: no such buffer");
    return d_->table->buffers[b.value].name;
}

std::span<const std::uint32_t> CompiledGraph::topological_order() const noexcept { return d_->topo; }

std::uint32_t CompiledGraph::level(TaskId t) const {
    check_task(*d_, t);
    return d_->level[t.value];
}

std::span<const std::uint32_t> CompiledGraph::critical_path() const {
    if (!d_->critical_valid) d_->compute_critical_path();
    return d_->critical;
}
const GraphStats& CompiledGraph::stats() const noexcept { return d_->stats; }

void CompiledGraph::set_cost(TaskId t, double estimate) {
    check_task(*d_, t);
    if (!(estimate >= 0)) throw std::invalid_argument("CompiledGraph::set_cost: negative or NaN cost");
    d_->learn_cost(t.value, estimate);
    d_->compute_paths();
    d_->statics.clear();
    d_->static_pins.clear();
}

bool CompiledGraph::costs_from_trace() {
    CompiledData& d = *d_;
    if (!d.trace_complete || d.trace.size() != d.size()) return false;
    for (std::uint32_t t = 0; t < d.size(); ++t)
        if (d.trace[t].start_ns >= 0) d.learn_cost(t, static_cast<double>(d.trace[t].end_ns - d.trace[t].start_ns));
    d.compute_paths();
    d.statics.clear();
    d.static_pins.clear();
    return true;
}

std::span<const std::uint32_t> CompiledGraph::static_mapping(unsigned workers) {
    return d_->static_plan(workers).owner;
}

StaticPartitionStats CompiledGraph::static_partition_stats(unsigned workers) {
    const detail::ListPlan& p = d_->static_plan(workers);
    StaticPartitionStats s{p.nonempty, p.raw_cross_edges, p.cross.size()};
    s.split_containers = p.split_containers;
    s.containers = p.containers;
    return s;
}

int CompiledGraph::last_worker(TaskId t) const {
    check_task(*d_, t);
    return d_->ran_on.empty() ? -1 : d_->ran_on[t.value];
}

void CompiledGraph::set_tracing(bool on) {
    if (on) {
        if (d_->trace.size() != d_->size()) d_->trace.assign(d_->size(), {});
    } else {
        std::vector<detail::TraceSlot>().swap(d_->trace);
        std::vector<detail::CompiledData::BlockEvent>().swap(d_->block_trace);
        d_->trace_complete = false;
    }
}

bool CompiledGraph::has_trace() const noexcept { return d_->trace.size() == d_->size() && d_->size() != 0; }

const RunStats& CompiledGraph::last_run_stats() const noexcept { return d_->last_stats; }

// ---- TaskContext -----------------------------------------------------------------------------

scheduler::Executor& TaskContext::executor() const noexcept { return *run_->exec; }
int TaskContext::worker() const noexcept { return run_->exec->current_worker(); }
unsigned TaskContext::slot() const noexcept {
    // An executor keeping the seam's contract never answers -1 inside a job.
    return static_cast<unsigned>(run_->exec->current_worker_slot());
}
unsigned TaskContext::worker_slots() const noexcept { return run_->exec->worker_slots(); }
Strategy TaskContext::strategy() const noexcept { return run_->strategy; }
bool TaskContext::cancelled() const noexcept {
    // relaxed: a hint, as in execute_task.
    return run_->cancelled.load(std::memory_order_relaxed);
}

void TaskContext::run(CompiledGraph& graph) const { run(graph, run_->params); }

void TaskContext::run(CompiledGraph& graph, RunParams params) const {
    if (moved_ != nullptr) *moved_ = true;
    RunOptions options;
    options.strategy = run_->strategy;
    // Under static, a body beside other loops of its graph runs as under fine (plans.cpp,
    // "Nested runs"): split over both workers it would take the other loops' worker too.
    if (run_->nested_static != nullptr && run_->nested_static[task_.value] == 0) options.strategy = Strategy::fine;
    // A traced run traces its sub-graphs too: without that a loop shows in the trace as one
    // long task, whatever its body did on the workers. The body's events are copied into this
    // run's graph after each of its runs (allocation: traced runs with sub-graphs only).
    options.trace = run_->trace;
    options.params = params;
    graph.run_impl(*run_->exec, options, run_->bindings);
    if (options.trace) {
        const CompiledData& sub = *graph.d_;
        CompiledData& g = *run_->graph;
        const std::uint32_t index = sub_runs_++;
        // Several tasks of this run may run sub-graphs at once: the lock parallel_for's tracing uses.
        const std::lock_guard<std::mutex> lock(g.trace_mutex);
        std::vector<bool> container;
        if (!sub.block_trace.empty()) {
            container.assign(sub.size(), false);
            for (const CompiledData::BlockEvent& e : sub.block_trace) container[e.task] = true;
        }
        for (std::uint32_t t = 0; t < sub.size(); ++t) {
            const detail::TraceSlot& slot = sub.trace[t];
            if (slot.start_ns < 0) continue;
            const detail::NameRef r = sub.tasks.name_refs[t];
            g.block_trace.push_back({slot, task_.value, t, sub.size(),
                                     std::string(std::string_view(sub.tasks.names).substr(r.offset, r.length)),
                                     sub.tasks.categories[sub.tasks.category.empty() ? 0 : sub.tasks.category[t]],
                                     true, index, !container.empty() && container[t]});
        }
        // What the sub-graph's own tasks ran inside them (nested loops, parallel_for blocks).
        for (const CompiledData::BlockEvent& e : sub.block_trace) {
            g.block_trace.push_back(e);
            g.block_trace.back().task = task_.value;
        }
    }
}

const RunParams& TaskContext::run_params() const noexcept { return run_->params; }

const detail::Binding& TaskContext::binding(const DataHandle& h) const {
    CompiledData& d = *run_->bindings;
    const detail::Binding& b = typed_binding(d, h, "TaskContext::data");
    if (h.end() > b.size)
        throw std::out_of_range("TaskContext::data: range beyond the end of buffer '" + d.table->buffers[h.buffer().value].name +
                                "'");
    return b;
}

void TaskContext::throw_bad_data(const DataHandle& h, const std::type_info& wanted) const {
    CompiledData& d = *run_->bindings;
    const detail::Binding& b = d.bindings[h.buffer().value];
    const std::string& name = d.table->buffers[h.buffer().value].name;
    if (*b.type != wanted)
        throw std::invalid_argument("TaskContext::data: buffer '" + name + "' holds " + type_name(*b.type) + ", not " +
                                    type_name(wanted));
    throw std::invalid_argument("TaskContext::data: buffer '" + name + "' is bound read-only: ask for const " +
                                type_name(wanted));
}

void TaskContext::throw_bad_params(const std::type_info& wanted, bool wanted_mutable) const {
    const RunParams& p = run_->params;
    const std::string task = "task '" + std::string(run_->graph->tasks.name(task_.value)) + "' of graph '" +
                             run_->graph->name + "'";
    if (p.empty())
        throw std::invalid_argument("TaskContext::params: " + task + " asked for " + type_name(wanted) +
                                    ", but its run has no parameters");
    if (*p.type() != wanted)
        throw std::invalid_argument("TaskContext::params: " + task + " asked for " + type_name(wanted) +
                                    ", but its run's parameters are a " + type_name(*p.type()));
    (void)wanted_mutable;
    throw std::invalid_argument("TaskContext::params: " + task + " asked for a mutable " + type_name(wanted) +
                                ", but its run's parameters were given const");
}

}  // namespace settee::runtime
