// settee/runtime/run_params.hpp — the parameters of one run (a time step, a tolerance), handed
// to every task of the run without a captured mutable struct.
//
//   struct Step { double dt; };
//   g.emit("integrate", [&](TaskContext& ctx) { integrate(ctx.params<const Step>().dt); });
//   CompiledGraph c = g.compile();
//   Step step{1e-3};
//   c.run(exec, Strategy::fine, step);     // every task of this run sees step
//
// A RunParams is a typed, non-owning pointer: the object must outlive the run. Reading it with
// another type throws; reading a const object as mutable throws. Visibility is the run's (see
// CompiledGraph::run): what the caller wrote before run() is visible to every task; what tasks
// wrote is visible to the caller after run() returns. Tasks that write the parameters during a
// run must order themselves with data annotations like any other shared state.
#pragma once

#include <type_traits>
#include <typeinfo>

namespace settee::runtime {

/// A typed pointer to the parameters of a run, or nothing. Cheap to copy.
class RunParams {
public:
    /// No parameters: TaskContext::params<T>() throws.
    RunParams() = default;
    /// Points at `params` (not copied; it must outlive the runs it is given to).
    template <class T, class = std::enable_if_t<!std::is_same_v<std::remove_cv_t<T>, RunParams>>>
    RunParams(T& params) noexcept  // NOLINT: implicit, so run(exec, strategy, params) reads well
        : ptr_(const_cast<void*>(static_cast<const volatile void*>(&params))),
          type_(&typeid(T)),
          const_(std::is_const_v<T>) {}

    [[nodiscard]] bool empty() const noexcept { return ptr_ == nullptr; }
    /// The type given (cv-qualifiers dropped), or nullptr when empty.
    [[nodiscard]] const std::type_info* type() const noexcept { return type_; }
    /// True when given a const object.
    [[nodiscard]] bool is_const() const noexcept { return const_; }

    /// The object as T (T may be const), or nullptr when it is not a T, or T is mutable and the
    /// object was given const.
    template <class T>
    [[nodiscard]] T* get_if() const noexcept {
        if (type_ == nullptr || *type_ != typeid(T)) return nullptr;
        if (const_ && !std::is_const_v<T>) return nullptr;
        return static_cast<T*>(ptr_);
    }

private:
    void* ptr_ = nullptr;
    const std::type_info* type_ = nullptr;
    bool const_ = false;
};

}  // namespace settee::runtime
