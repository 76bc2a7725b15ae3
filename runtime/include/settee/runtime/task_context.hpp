// settee/runtime/task_context.hpp — what a running task may ask of the run it belongs to.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string_view>
#include <type_traits>
#include <typeinfo>

#include "settee/runtime/data_handle.hpp"
#include "settee/runtime/detail/binding.hpp"
#include "settee/runtime/run_params.hpp"
#include "settee/runtime/strategy.hpp"
#include "settee/runtime/task_id.hpp"

namespace settee::scheduler {
class Executor;
}

namespace settee::runtime {

class CompiledGraph;

/// How TaskContext::parallel_for splits its range.
struct ParallelForOptions {
    /// Hard upper bound on the blocks of one parallel_for.
    static constexpr std::uint32_t kMaxBlocks = 64;
    /// Smallest block, in elements (0 counts as 1).
    std::size_t grain = 1;
    /// At most this many blocks (clamped to [1, kMaxBlocks]).
    std::uint32_t max_blocks = kMaxBlocks;
};

namespace detail {
struct RunState;
}

/// Passed to task closures that take a `TaskContext&` (closures may also take nothing). Valid
/// only during the call; the task's own thread only.
///
///   graph.emit("solve", [&](TaskContext& ctx) {
///       while (residual() > tol) ctx.run(cg_iteration);   // sub-graph; the worker is not blocked
///   });
class TaskContext {
public:
    /// The executor the run is on.
    [[nodiscard]] scheduler::Executor& executor() const noexcept;
    /// The calling worker's index (Executor::current_worker(); -1 on a thread outside the pool).
    /// For per-worker scratch use slot(), which every thread running a task has.
    [[nodiscard]] int worker() const noexcept;
    /// The calling thread's slot in [0, worker_slots()) (Executor::current_worker_slot): while this
    /// task runs, no other task on the executor (of any graph) runs with the same slot, so
    /// scratch[ctx.slot()] is this task's. Threads outside the pool that help (the caller of
    /// run(), attached threads, central-queue waiters, serial submitters) have slots too. After
    /// ctx.run() the task may be on another thread: read the slot again, and do not keep using
    /// a slot's scratch across the call.
    ///
    ///   std::vector<Scratch> scratch(exec.worker_slots());
    ///   g.emit("narrow phase", [&](TaskContext& ctx) { collide(pairs, scratch[ctx.slot()]); });
    [[nodiscard]] unsigned slot() const noexcept;
    /// Executor::worker_slots() of the run's executor.
    [[nodiscard]] unsigned worker_slots() const noexcept;
    /// The running task.
    [[nodiscard]] TaskId task() const noexcept { return task_; }
    /// The strategy of the run.
    [[nodiscard]] Strategy strategy() const noexcept;
    /// True once another task of this run has thrown: the rest of the run is being skipped.
    [[nodiscard]] bool cancelled() const noexcept;

    /// Runs `graph` to completion as part of this task, on the same executor with the same
    /// strategy (under fine, placed as under affinity: each of its tasks is offered to the worker
    /// that ran it in `graph`'s previous run, since a loop body replays many times in one run),
    /// and rethrows its first exception. Waits with Executor::suspend(): on a fiber the
    /// worker runs other jobs meanwhile; without fibers it helps. `graph` must not be running
    /// already (std::logic_error).
    void run(CompiledGraph& graph) const;
    /// As run(graph), with its own parameters instead of this run's.
    void run(CompiledGraph& graph, RunParams params) const;

    /// The run's parameters as T (see run_params.hpp): ask for `const T` to read an object
    /// given const or not. Throws std::invalid_argument naming the task and both types when
    /// the run has none, or they are not a T, or T is mutable and they were given const.
    template <class T>
    [[nodiscard]] T& params() const {
        if (T* p = run_params().template get_if<T>()) return *p;
        throw_bad_params(typeid(T), !std::is_const_v<T>);
    }
    /// Runs fn over [0, count) split into parallel_for_blocks(count, options) nearly equal
    /// blocks (the first count % blocks one longer, as DataHandle::block), as part of this task:
    /// fn(begin, end) or fn(begin, end, block) once per block, on this thread and on others of
    /// the executor (up to concurrency() - 1 helper jobs). The split depends on the count and
    /// the options only, never on the workers, so per-block partials combined in block order
    /// are deterministic. Returns when every block has run; waits without blocking the worker
    /// (Executor::suspend, as run()); the task may continue on another thread. A block that
    /// throws makes the blocks not yet started skip, and parallel_for rethrows the first
    /// exception (then the task fails as any task does). Traced runs show each block as a
    /// "parallel_for" event. No allocation, except in traced runs.
    ///
    ///   ctx.parallel_for("narrow phase", pairs.size(), [&](std::size_t b, std::size_t e) {
    ///       for (std::size_t i = b; i < e; ++i) test_pair(pairs[i]);
    ///   }, {.grain = 64});
    template <class F>
    void parallel_for(std::string_view name, std::size_t count, F&& fn, const ParallelForOptions& options = {}) const {
        using D = std::remove_reference_t<F>;
        static_assert(std::is_invocable_v<D&, std::size_t, std::size_t> ||
                          std::is_invocable_v<D&, std::size_t, std::size_t, std::uint32_t>,
                      "a parallel_for body is callable as f(begin, end) or f(begin, end, block)");
        parallel_for_impl(name, count, options,
                          [](void* f, std::size_t b, std::size_t e, std::uint32_t k) {
                              D& body = *static_cast<D*>(f);
                              if constexpr (std::is_invocable_v<D&, std::size_t, std::size_t, std::uint32_t>)
                                  body(b, e, k);
                              else
                                  body(b, e);
                          },
                          const_cast<void*>(static_cast<const volatile void*>(std::addressof(fn))));
    }
    /// The number of blocks parallel_for splits `count` elements into: 0 for 0, else
    /// min(max_blocks, ceil(count / grain)) with the clamps of ParallelForOptions.
    [[nodiscard]] static std::uint32_t parallel_for_blocks(std::size_t count, const ParallelForOptions& options = {}) noexcept;

    /// The run's parameters, untyped.
    [[nodiscard]] const RunParams& run_params() const noexcept;

    /// The storage bound to the range `h` of a typed buffer (Graph::buffer<T>,
    /// CompiledGraph::bind): element h.begin() is the span's first. Ask for `const T` to read a
    /// buffer bound read-only. Throws std::invalid_argument naming the buffer for another T, a
    /// mutable T on read-only storage, an untyped buffer; std::out_of_range past its end. It
    /// does not check that the task annotated an access to `h`: annotate it as usual.
    template <class T>
    [[nodiscard]] std::span<T> data(const DataHandle& h) const {
        // Inline, the checks that pass: a handle of this run's table, in range, of a typed
        // buffer of T (the same type_info object, as in one program; else compared by name),
        // writable if T is. Anything else goes to the checked path, which throws the message.
        using U = std::remove_cv_t<T>;
        const std::uint32_t i = h.buffer().value;
        if (h.table_tag() == view_->tag && i < view_->count && h.valid()) [[likely]] {
            const detail::Binding& b = view_->bindings[i];
            if (b.type != nullptr && (b.type == &typeid(U) || *b.type == typeid(U)) && h.end() <= b.size &&
                (std::is_const_v<T> || !b.read_only)) [[likely]]
                return {static_cast<T*>(b.data) + h.begin(), static_cast<std::size_t>(h.size())};
        }
        const detail::Binding& b = binding(h);
        if (*b.type != typeid(U) || (b.read_only && !std::is_const_v<T>)) throw_bad_data(h, typeid(U));
        return {static_cast<T*>(b.data) + h.begin(), static_cast<std::size_t>(h.size())};
    }

    /// Built by the runtime for each task it runs. `moved`, if given, is set when the task may
    /// have continued on another thread (it ran a graph, which may suspend its fiber).
    /// `view`: the run's binding table (RunState::view), read by data<T>() inline.
    TaskContext(detail::RunState& run, const detail::BindingView& view, std::uint32_t task,
                bool* moved = nullptr) noexcept
        : run_(&run), view_(&view), task_{task}, moved_(moved) {}

private:
    using BlockFn = void (*)(void* fn, std::size_t begin, std::size_t end, std::uint32_t block);
    void parallel_for_impl(std::string_view name, std::size_t count, const ParallelForOptions& options, BlockFn invoke,
                           void* fn) const;
    [[noreturn]] void throw_bad_params(const std::type_info& wanted, bool wanted_mutable) const;
    [[nodiscard]] const detail::Binding& binding(const DataHandle& h) const;
    [[noreturn]] void throw_bad_data(const DataHandle& h, const std::type_info& wanted) const;

    detail::RunState* run_;
    const detail::BindingView* view_;
    TaskId task_;
    bool* moved_;
    mutable std::uint32_t sub_runs_ = 0;  ///< sub-graph runs so far (traced runs number their events)
};

}  // namespace settee::runtime
