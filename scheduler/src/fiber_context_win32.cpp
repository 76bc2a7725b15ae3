// scheduler/src/fiber_context_win32.cpp — FiberContext on Windows fibers (_WIN32 targets).
//
// How the contract maps onto the Win32 fiber API (see the design note in fiber_context.hpp):
//
// - A thread context is the thread converted to a fiber (ConvertThreadToFiberEx), or the fiber
//   the thread already runs if it is one (IsThreadAFiber: an embedder may have converted it);
//   only a conversion made here is undone by destroy() (ConvertFiberToThread).
// - A fiber is CreateFiberEx with a reserve of stack_bytes. Windows commits its pages as the
//   stack grows and raises EXCEPTION_STACK_OVERFLOW when the guard region is hit.
// - FIBER_FLAG_FLOAT_SWITCH on both, so MXCSR and the x87 control word travel with the fiber as
//   they do with Boost's fcontext: a fiber that changes rounding mode keeps it when it migrates.
// - The hook. SwitchToFiber has saved the caller completely by the time the target runs, but
//   it runs nothing in between. So switch_to leaves (hook, hook_arg) in the target's context,
//   which it owns at that point (the target is suspended and was handed to this thread), and the
//   target runs it as the first thing it does: right after its own SwitchToFiber returns, or at
//   the top of fiber_start on its first run. The pending hook is cleared before it is called, so
//   it runs exactly once.
// - Ending: final_switch switches away for good; destroy() (on another fiber) calls DeleteFiber,
//   which frees the stack without unwinding it, as on POSIX.
// - Exceptions: fiber_start is noexcept, so an exception escaping an entry calls std::terminate
//   on the fiber. Exceptions thrown and caught within a fiber unwind its own stack (SEH tables
//   on x64), and that also holds after the fiber migrated.
#if defined(_WIN32)

#include "fiber_context.hpp"

#ifndef WIN32_LEAN_AND_MEAN
#define WIN32_LEAN_AND_MEAN
#endif
#ifndef NOMINMAX
#define NOMINMAX
#endif
#include <windows.h>

#include <cassert>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <system_error>

namespace settee::scheduler::detail {
namespace {

struct Win32FiberContext final : FiberContext {
    LPVOID fiber_ = nullptr;
    Entry entry_ = nullptr;
    void* arg_ = nullptr;
    // Left by the context that switches here; run by this context when it continues.
    Hook pending_hook_ = nullptr;
    void* pending_hook_arg_ = nullptr;
    bool is_thread_ = false;
    bool converted_ = false;
    // Written by the fiber itself, read by destroy() after the final hook handed it over.
    bool started_ = false;
    bool finished_ = false;
};

Win32FiberContext* impl(FiberContext* c) noexcept {
    return static_cast<Win32FiberContext*>(c);
}

[[noreturn]] void throw_last_error(const char* what) {
    throw std::system_error(static_cast<int>(::GetLastError()), std::system_category(), what);
}

// mingw-w64's GetCurrentFiber reads the TEB with __readgsqword, which GCC 12 reports as an
// out-of-bounds read (-Warray-bounds) once inlined; the read is what the function is for.
LPVOID current_fiber() noexcept {
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
    return ::GetCurrentFiber();
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
}

void run_pending_hook(Win32FiberContext* self) noexcept {
    const FiberContext::Hook hook = self->pending_hook_;
    if (hook != nullptr) {
        self->pending_hook_ = nullptr;
        hook(self->pending_hook_arg_);
    }
}

void hand_over(Win32FiberContext* from, Win32FiberContext* to, FiberContext::Hook hook,
               void* hook_arg) noexcept {
    assert(from != to);
    assert(current_fiber() == from->fiber_ && "switch_to: `from` is not the running context");
    assert(!to->finished_ && "switch_to: `to` has finished");
    to->pending_hook_ = hook;
    to->pending_hook_arg_ = hook_arg;
    ::SwitchToFiber(to->fiber_);
}

void WINAPI fiber_start(LPVOID param) noexcept {
    auto* self = static_cast<Win32FiberContext*>(param);
    run_pending_hook(self);
    self->started_ = true;
    self->entry_(self->arg_);
    std::fputs("settee: a FiberContext entry returned; it must end with final_switch\n", stderr);
    std::abort();
}

}  // namespace

FiberContext* FiberContext::adopt_current_thread() {
    auto c = std::make_unique<Win32FiberContext>();
    c->is_thread_ = true;
    if (::IsThreadAFiber()) {
        c->fiber_ = current_fiber();
    } else {
        c->fiber_ = ::ConvertThreadToFiberEx(nullptr, FIBER_FLAG_FLOAT_SWITCH);
        if (c->fiber_ == nullptr) {
            throw_last_error("ConvertThreadToFiberEx");
        }
        c->converted_ = true;
    }
    return c.release();
}

FiberContext* FiberContext::create(std::size_t stack_bytes, Entry entry, void* arg) {
    assert(entry != nullptr);
    auto c = std::make_unique<Win32FiberContext>();
    c->entry_ = entry;
    c->arg_ = arg;
    // Commit size 0: the executable's default; the reserve is the stack's real limit.
    c->fiber_ = ::CreateFiberEx(0, stack_bytes, FIBER_FLAG_FLOAT_SWITCH, &fiber_start, c.get());
    if (c->fiber_ == nullptr) {
        throw_last_error("CreateFiberEx");
    }
    return c.release();
}

void FiberContext::destroy(FiberContext* base) noexcept {
    if (base == nullptr) {
        return;
    }
    Win32FiberContext* c = impl(base);
    if (c->is_thread_) {
        assert(current_fiber() == c->fiber_ &&
               "destroy: a thread context must be the running context");
        if (c->converted_) {
            ::ConvertFiberToThread();
        }
    } else {
        assert(current_fiber() != c->fiber_ && "destroy: the fiber is running");
        assert((!c->started_ || c->finished_) && "destroy: fiber started but did not finish");
        ::DeleteFiber(c->fiber_);
    }
    delete c;
}

void FiberContext::switch_to(FiberContext* from_base, FiberContext* to_base, Hook hook,
                             void* hook_arg) noexcept {
    Win32FiberContext* from = impl(from_base);
    hand_over(from, impl(to_base), hook, hook_arg);
    // Back on `from`, possibly on another thread; whoever switched here left its hook.
    run_pending_hook(from);
}

void FiberContext::final_switch(FiberContext* from_base, FiberContext* to_base, Hook hook,
                                void* hook_arg) noexcept {
    Win32FiberContext* from = impl(from_base);
    assert(!from->is_thread_ && "final_switch: only a fiber can finish");
    from->finished_ = true;
    hand_over(from, impl(to_base), hook, hook_arg);
    std::fputs("settee: a FiberContext was resumed after final_switch\n", stderr);
    std::abort();
}

}  // namespace settee::scheduler::detail

#endif  // defined(_WIN32)
