// settee/runtime/graph.hpp — the builder: tasks with closures and data-access annotations.
//
// A Graph records a stream of tasks in emission order. Each task says what it reads and writes
// through DataHandles; Graph::compile() infers the dependencies that make any parallel execution
// equivalent to running the tasks one by one in emission order (read-after-write,
// write-after-read, write-after-write; readers run concurrently; accumulates see
// AccumulateOrder), adds the explicit edges, and produces a CompiledGraph to replay.
//
//   Graph g{"step"};
//   DataHandle x = g.buffer("x", n), f = g.buffer("f", n);
//   g.emit("forces", [&] { compute_forces(pos, force); }).read(x).write(f);
//   for (int b = 0; b < 4; ++b)
//       g.emit("integrate", [&, b] { integrate(b); }).read(f.block(b, 4)).read_write(x.block(b, 4));
//   CompiledGraph step = g.compile();
//   for (;;) step.run(exec);                       // no allocation per run
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string_view>
#include <type_traits>
#include <typeinfo>
#include <utility>

#include "settee/runtime/compiled_graph.hpp"
#include "settee/runtime/data_handle.hpp"
#include "settee/runtime/detail/callable_arena.hpp"
#include "settee/runtime/detail/task_table.hpp"
#include "settee/runtime/task_context.hpp"
#include "settee/runtime/task_id.hpp"

namespace settee::runtime {

class Graph;

namespace detail {
struct GraphData;
struct CompiledData;
}

/// Options of Graph::compile().
struct CompileOptions {
    /// Drop an edge p -> t when another predecessor q of t has the edge p -> q (one hop of
    /// transitive reduction; a predecessor with more than 64 predecessors of its own is not
    /// looked through, which keeps the cost linear). Reachability never changes.
    bool reduce_edges = true;
};

/// Fluent annotation of one task; returned by Graph::emit(). Cheap to copy; valid as long as
/// its Graph is not compiled, moved or destroyed.
class TaskBuilder {
public:
    TaskBuilder& read(const DataHandle& h) { return access(h, Access::read); }
    TaskBuilder& write(const DataHandle& h) { return access(h, Access::write); }
    TaskBuilder& read_write(const DataHandle& h) { return access(h, Access::read_write); }
    /// Adds into `h`: see AccumulateOrder.
    TaskBuilder& accumulate(const DataHandle& h, AccumulateOrder order = AccumulateOrder::deterministic) {
        return access(h, Access::accumulate, order);
    }
    /// Any access. Throws std::invalid_argument, naming the buffer and the graph, for an invalid
    /// handle, a handle of another graph, or one kept across this graph's compile().
    TaskBuilder& access(const DataHandle& h, Access a, AccumulateOrder order = AccumulateOrder::deterministic);

    /// Explicit edge this -> `later`: `later` runs after this task. May point backwards in
    /// emission order (a cycle is reported by compile()).
    TaskBuilder& precede(TaskId later);
    /// Explicit edge `earlier` -> this.
    TaskBuilder& succeed(TaskId earlier);

    /// Cluster key for Strategy::coarse (the simulation uses the integration group). Tasks never
    /// given a key each form a cluster of their own.
    TaskBuilder& cluster(std::uint64_t key);
    /// Category shown in traces ("task" unless set).
    TaskBuilder& category(std::string_view category);
    /// Estimated cost, any unit (default 1): critical path, span, static partition.
    TaskBuilder& cost(double estimate);

    [[nodiscard]] TaskId id() const noexcept { return id_; }
    operator TaskId() const noexcept { return id_; }  // NOLINT: a builder names its task

private:
    friend class Graph;
    TaskBuilder(Graph& g, TaskId id) noexcept : graph_(&g), id_(id) {}

    Graph* graph_;
    TaskId id_;
};

/// A task graph under construction. Single-threaded: emit and annotate from one thread.
class Graph {
public:
    explicit Graph(std::string_view name = "graph");
    ~Graph();
    Graph(Graph&&) noexcept;
    Graph& operator=(Graph&&) noexcept;
    Graph(const Graph&) = delete;
    Graph& operator=(const Graph&) = delete;

    /// Declares a buffer; returns a handle on all of it, [0, size). The name appears in DOT and
    /// in errors. In a sub-graph the buffer joins the table it shares with its root.
    DataHandle buffer(std::string_view name, std::uint64_t size = DataHandle::kUnbounded);

    /// Declares a buffer of `size` elements of T whose storage is bound to the compiled graph
    /// at run time (CompiledGraph::bind) and reached by tasks with TaskContext::data<T>(), so
    /// storage that moves between runs needs a bind(), not a re-emit. Running the compiled
    /// graph before every typed buffer is bound, or after a bound container let go of its
    /// storage, throws naming the buffer.
    ///
    ///   DataHandle x = g.buffer<double>("x", n);
    ///   g.emit("scale", [x](TaskContext& ctx) { for (double& v : ctx.data<double>(x)) v *= 2; }).read_write(x);
    ///   CompiledGraph c = g.compile();
    ///   c.bind(x, positions);   // a std::vector<double> of n elements; again after it reallocates
    template <class T>
    DataHandle buffer(std::string_view name, std::uint64_t size) {
        static_assert(std::is_same_v<T, std::remove_cv_t<T>> && !std::is_reference_v<T>,
                      "Graph::buffer<T>: T is the element type, without const or reference");
        return typed_buffer(name, size, typeid(T));
    }

    /// A new, empty graph that shares this graph's buffers: handles of this graph (and buffers
    /// declared in either afterwards) are valid in both, with the same ids. Build loop bodies
    /// and composite parts with it, then hand it to emit_loop(name, std::move(sub), c) or
    /// emit(name, std::move(sub)), which derive the task's accesses from the body. The sharing
    /// ends when this graph's root is compiled (its handles then belong to the compiled graph).
    ///
    ///   Graph body = step.subgraph("cg iteration");
    ///   body.emit("update", [&] { ... }).read(p).read_write(x);     // x of the step graph
    ///   step.emit_loop("cg", std::move(body), [&] { return !converged(); });
    ///   step.emit("output", [&] { ... }).read(x);                   // ordered after the loop
    [[nodiscard]] Graph subgraph(std::string_view name) const;

    /// Emits a task running `fn` (callable as fn(TaskContext&) or fn()). The closure is moved
    /// into the graph and destroyed with the CompiledGraph. A closure that throws cancels the
    /// rest of its run (see CompiledGraph::run).
    template <class F>
    TaskBuilder emit(std::string_view name, F&& fn) {
        using D = std::decay_t<F>;
        static_assert(std::is_invocable_v<D&, TaskContext&> || std::is_invocable_v<D&>,
                      "a task closure is callable as f(TaskContext&) or f(); pass a sub-graph as std::move(sub)");
        void* payload = arena_.emplace(std::forward<F>(fn));
        return TaskBuilder(*this, TaskId{tasks_.add(name, &detail::invoke_closure<D>, payload)});
    }

    /// Composition: one task that runs `sub`, a sub-graph of this graph (subgraph()), to
    /// completion as TaskContext::run does. `sub` is compiled now; the task's accesses are the
    /// union of its tasks' accesses (per buffer, ranges merged; a range both read and modified
    /// becomes read_write, accumulates stay accumulates). Throws std::invalid_argument when
    /// `sub` does not share this graph's buffers.
    TaskBuilder emit(std::string_view name, Graph&& sub);

    /// Composition with a compiled graph: one task that runs `sub`. `sub` is referenced and must
    /// outlive every run of this graph. The task's accesses are written by hand on the returned
    /// builder; when `sub` was compiled from a sub-graph of this graph, compile() checks them
    /// against `sub`'s (an access of `sub` they do not cover throws std::invalid_argument naming
    /// the task and the buffer). A `sub` with accesses on buffers of another graph throws here.
    TaskBuilder emit(std::string_view name, CompiledGraph& sub) {
        const detail::CompiledData* body = checked_body(sub, name);
        TaskBuilder t = emit(name, [g = &sub](TaskContext& ctx) { ctx.run(*g); }).category("graph");
        mark_container(t);
        check_later(t, body);
        note_reference(t, sub);
        return t;
    }
    /// As above, taking ownership of `sub`.
    TaskBuilder emit(std::string_view name, CompiledGraph&& sub) {
        const detail::CompiledData* body = checked_body(sub, name);
        TaskBuilder t = emit(name, [g = std::move(sub)](TaskContext& ctx) mutable { ctx.run(g); }).category("graph");
        mark_container(t);
        check_later(t, body);
        return t;
    }

    /// A loop whose trip count depends on data: one task that evaluates `condition` (callable
    /// as c(TaskContext&) or c(), returning bool) and, while it is true, runs `body` and
    /// evaluates it again. Each run of `body` waits with Executor::suspend(), so the worker is
    /// not blocked; in a fine run the body's tasks keep to the workers that ran them in the
    /// previous iteration (TaskContext::run). `body` is a sub-graph of this graph (subgraph()), compiled now; the loop's
    /// accesses are derived from it as for emit(name, Graph&&). What `condition` reads is not
    /// seen: annotate it on the returned builder.
    template <class C>
    TaskBuilder emit_loop(std::string_view name, Graph&& body, C&& condition) {
        CompiledGraph compiled = compile_body(name, std::move(body));
        const detail::CompiledData* data = body_data(compiled);
        TaskBuilder t = emit_loop_task(name, std::move(compiled), std::forward<C>(condition));
        derive_accesses(t, data);
        return t;
    }
    /// A loop over a compiled body, referenced (it must outlive this graph's runs). Its accesses
    /// are written by hand and checked as for emit(name, CompiledGraph&).
    template <class C>
    TaskBuilder emit_loop(std::string_view name, CompiledGraph& body, C&& condition) {
        const detail::CompiledData* data = checked_body(body, name);
        TaskBuilder t = emit(name, [g = &body, c = std::forward<C>(condition)](TaskContext& ctx) mutable {
                            while (evaluate(c, ctx)) ctx.run(*g);
                        }).category("loop");
        mark_container(t);
        check_later(t, data);
        note_reference(t, body);
        return t;
    }
    /// As above, taking ownership of `body`.
    template <class C>
    TaskBuilder emit_loop(std::string_view name, CompiledGraph&& body, C&& condition) {
        const detail::CompiledData* data = checked_body(body, name);
        TaskBuilder t = emit_loop_task(name, std::move(body), std::forward<C>(condition));
        check_later(t, data);
        return t;
    }

    /// The builder of an already emitted task, to annotate it later. Accesses are ordered by
    /// task, so annotating an earlier task after later ones were emitted is fine.
    [[nodiscard]] TaskBuilder task(TaskId id);

    /// Explicit edge: `after` runs after `before`.
    void precede(TaskId before, TaskId after);

    [[nodiscard]] std::size_t task_count() const noexcept;
    [[nodiscard]] std::string_view name() const noexcept;

    /// Reserves room to avoid regrowth while emitting.
    void reserve(std::size_t tasks, std::size_t accesses = 0, std::size_t edges = 0);

    /// Infers the dependencies and compiles. Moves the closures into the result and leaves this
    /// graph empty (reusable for a new stream). A root graph also hands its buffers over: the
    /// handles it gave out are then stale (annotating with one throws) and buffer() starts a new
    /// table; a sub-graph keeps sharing its root's. Throws CycleError when explicit edges close
    /// a cycle, std::invalid_argument when a hand-written loop or composite summary misses an
    /// access of its body (the graph is then left as it was). The graph keeps the memory of
    /// the dependency inference for its next compile (a recompile of a same-sized graph then
    /// faults in no fresh pages) and, for a root graph, reserves room for as many tasks, names,
    /// accesses and buffers as this stream had (a re-emit of the same step grows no column);
    /// destroying the Graph frees both.
    [[nodiscard]] CompiledGraph compile(const CompileOptions& options = {});

    /// A recompile: as compile(), and every task with the same name and the same accesses
    /// (the same buffers compared by name, ranges, modes and accumulate orders, in the same
    /// order) as a task of `previous` keeps what `previous` learnt about it: its cost when that
    /// was set (CompiledGraph::set_cost) or measured (costs_from_trace) there, replacing the
    /// estimate given at emit; the worker of its last recorded run (affinity); and its list in
    /// every static partition `previous` had built or inherited (the new plan places only the
    /// other tasks there, unless that loads a list more than 10% beyond a fresh plan's heaviest;
    /// then it is a fresh plan). Tasks with equal descriptions match in emission order (the k-th
    /// with the k-th). A task that changed starts fresh, as in compile(). Only plans and
    /// history carry over, never closures, bindings or results: a run computes the same as
    /// after compile(). Leaves `previous` moved-from when the compile succeeds and untouched
    /// when it throws (CycleError, std::invalid_argument as compile()); throws
    /// std::logic_error, compiling nothing, while `previous` is running, and
    /// std::invalid_argument, compiling nothing, when a task of this graph runs `previous` by
    /// reference (emit or emit_loop with a CompiledGraph&: that task would find a moved-from
    /// graph and fail at the first run). Only direct references are checked: a body that runs
    /// `previous` by reference in turn is not seen. Same thread rules as compile(). See runtime/src/carry_over.cpp.
    ///
    ///   step = g.compile(std::move(step));  // after re-emitting a changed step into g
    [[nodiscard]] CompiledGraph compile(CompiledGraph&& previous, const CompileOptions& options = {});

private:
    friend class TaskBuilder;

    DataHandle typed_buffer(std::string_view name, std::uint64_t size, const std::type_info& type);

    template <class C>
    TaskBuilder emit_loop_task(std::string_view name, CompiledGraph&& body, C&& condition) {
        TaskBuilder t = emit(name, [g = std::move(body), c = std::forward<C>(condition)](TaskContext& ctx) mutable {
                            while (evaluate(c, ctx)) ctx.run(g);
                        }).category("loop");
        mark_container(t);
        return t;
    }
    /// Records that task t runs a sub-graph (GraphData::containers).
    void mark_container(TaskBuilder t);

    CompiledGraph compile_impl(const CompileOptions& options, const detail::CompiledData* previous);
    /// Compiles a sub-graph handed to emit/emit_loop; throws unless it shares this graph's table.
    CompiledGraph compile_body(std::string_view task, Graph&& body);
    /// Adds the union of `body`'s accesses to task t.
    void derive_accesses(TaskBuilder t, const detail::CompiledData* body);
    /// The body of a hand-summarised task, to check at compile() (null: nothing to check);
    /// throws when it has accesses on buffers of another table.
    const detail::CompiledData* checked_body(const CompiledGraph& body, std::string_view task) const;
    /// Records that task t's accesses must cover `body`'s (no-op for null).
    void check_later(TaskBuilder t, const detail::CompiledData* body);
    /// Records that task t runs `body` by reference, so compile(previous) can refuse to
    /// destroy a `previous` that the new graph would run.
    void note_reference(TaskBuilder t, const CompiledGraph& body);
    static const detail::CompiledData* body_data(const CompiledGraph& g) noexcept { return g.d_.get(); }

    template <class C>
    static bool evaluate(C& c, TaskContext& ctx) {
        if constexpr (std::is_invocable_v<C&, TaskContext&>)
            return static_cast<bool>(c(ctx));
        else
            return static_cast<bool>(c());
    }

    detail::CallableArena arena_;
    detail::TaskTable tasks_;
    std::unique_ptr<detail::GraphData> d_;
};

}  // namespace settee::runtime
