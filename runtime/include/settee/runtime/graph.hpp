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
    /// Any access. Throws std::invalid_argument for a handle of another graph or an invalid one.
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

    /// Declares a buffer; returns a handle on all of it, [0, size). The name appears in DOT.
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

    /// Emits a task running `fn` (callable as fn(TaskContext&) or fn()). The closure is moved
    /// into the graph and destroyed with the CompiledGraph. A closure that throws cancels the
    /// rest of its run (see CompiledGraph::run).
    template <class F>
    TaskBuilder emit(std::string_view name, F&& fn) {
        using D = std::decay_t<F>;
        static_assert(std::is_invocable_v<D&, TaskContext&> || std::is_invocable_v<D&>,
                      "a task closure is callable as f(TaskContext&) or f()");
        void* payload = arena_.emplace(std::forward<F>(fn));
        return TaskBuilder(*this, TaskId{tasks_.add(name, &detail::invoke_closure<D>, payload)});
    }

    /// Composition: one task that runs `sub` (to completion, as TaskContext::run does). `sub`
    /// is referenced and must outlive every run of this graph.
    TaskBuilder emit(std::string_view name, CompiledGraph& sub) {
        return emit(name, [g = &sub](TaskContext& ctx) { ctx.run(*g); }).category("graph");
    }
    /// Composition, taking ownership of `sub`.
    TaskBuilder emit(std::string_view name, CompiledGraph&& sub) {
        return emit(name, [g = std::move(sub)](TaskContext& ctx) mutable { ctx.run(g); }).category("graph");
    }

    /// A loop whose trip count depends on data: one task that evaluates `condition` (callable
    /// as c(TaskContext&) or c(), returning bool) and, while it is true, runs `body` and
    /// evaluates it again. Each run of `body` waits with Executor::suspend(), so the worker is
    /// not blocked. `body` is referenced and must outlive this graph's runs.
    template <class C>
    TaskBuilder emit_loop(std::string_view name, CompiledGraph& body, C&& condition) {
        return emit(name, [g = &body, c = std::forward<C>(condition)](TaskContext& ctx) mutable {
                   while (evaluate(c, ctx)) ctx.run(*g);
               }).category("loop");
    }
    /// As above, taking ownership of `body`.
    template <class C>
    TaskBuilder emit_loop(std::string_view name, CompiledGraph&& body, C&& condition) {
        return emit(name, [g = std::move(body), c = std::forward<C>(condition)](TaskContext& ctx) mutable {
                   while (evaluate(c, ctx)) ctx.run(g);
               }).category("loop");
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
    /// graph empty (reusable for a new stream). Throws CycleError when explicit edges close a
    /// cycle (the graph is then left as it was).
    [[nodiscard]] CompiledGraph compile(const CompileOptions& options = {});

private:
    friend class TaskBuilder;

    DataHandle typed_buffer(std::string_view name, std::uint64_t size, const std::type_info& type);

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
