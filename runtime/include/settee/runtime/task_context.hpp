// settee/runtime/task_context.hpp — what a running task may ask of the run it belongs to.
#pragma once

#include <cstdint>
#include <span>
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
    [[nodiscard]] int worker() const noexcept;
    /// The running task.
    [[nodiscard]] TaskId task() const noexcept { return task_; }
    /// The strategy of the run.
    [[nodiscard]] Strategy strategy() const noexcept;
    /// True once another task of this run has thrown: the rest of the run is being skipped.
    [[nodiscard]] bool cancelled() const noexcept;

    /// Runs `graph` to completion as part of this task, on the same executor with the same
    /// strategy, and rethrows its first exception. Waits with Executor::suspend(): on a fiber the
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
    /// The run's parameters, untyped.
    [[nodiscard]] const RunParams& run_params() const noexcept;

    /// The storage bound to the range `h` of a typed buffer (Graph::buffer<T>,
    /// CompiledGraph::bind): element h.begin() is the span's first. Ask for `const T` to read a
    /// buffer bound read-only. Throws std::invalid_argument naming the buffer for another T, a
    /// mutable T on read-only storage, an untyped buffer; std::out_of_range past its end. It
    /// does not check that the task annotated an access to `h`: annotate it as usual.
    template <class T>
    [[nodiscard]] std::span<T> data(const DataHandle& h) const {
        const detail::Binding& b = binding(h);
        if (*b.type != typeid(std::remove_cv_t<T>) || (b.read_only && !std::is_const_v<T>))
            throw_bad_data(h, typeid(std::remove_cv_t<T>));
        return {static_cast<T*>(b.data) + h.begin(), static_cast<std::size_t>(h.size())};
    }

    /// Built by the runtime for each task it runs. `moved`, if given, is set when the task may
    /// have continued on another thread (it ran a graph, which may suspend its fiber).
    TaskContext(detail::RunState& run, std::uint32_t task, bool* moved = nullptr) noexcept
        : run_(&run), task_{task}, moved_(moved) {}

private:
    [[noreturn]] void throw_bad_params(const std::type_info& wanted, bool wanted_mutable) const;
    [[nodiscard]] const detail::Binding& binding(const DataHandle& h) const;
    [[noreturn]] void throw_bad_data(const DataHandle& h, const std::type_info& wanted) const;

    detail::RunState* run_;
    TaskId task_;
    bool* moved_;
};

}  // namespace settee::runtime
