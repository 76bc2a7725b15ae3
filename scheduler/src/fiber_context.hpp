// scheduler/src/fiber_context.hpp — stackful context switch: the thread's own stack or a fiber.
//
// Design note
// ===========
//
// Problem. A job that has to wait (Executor::suspend, a WaitCounter that is not yet zero) must
// not block its worker: the worker should go on running other jobs, and when the wait is over
// any worker (not necessarily the one it started on) should pick the job up where it stopped.
// That needs the job's call stack to outlive the worker's attention: the job runs on a fiber,
// i.e. on a stack of its own, and "waiting" means saving its registers and jumping to another
// stack. FiberContext is that primitive and nothing more: no queue, no scheduling policy, no
// thread-local "current fiber". The pool builds those on top.
//
//     worker thread W (its own stack = adopt_current_thread())
//        |  switch_to(W, F1)           F1 runs job a; a must wait
//        |<-------------------------  switch_to(F1, W, hook=publish F1)
//        |  switch_to(W, F2)           F2 runs job b ...
//        ...                           later, on worker X: switch_to(X, F1); a continues on X
//
// Invariant. Every context is in exactly one of three states: running (on exactly one thread),
// suspended (fully saved; no thread is on it), finished (switched away with final_switch). Only
// a suspended context may be the target of a switch; only a never-started or finished fiber may
// be destroyed.
//
// The hook protocol. A fiber that suspends has to tell the world "I may be resumed now" (push
// itself on a queue, store itself into a wait list). If it did so before switching, another
// thread could switch to it while its registers are still being saved: two threads on one
// stack. If it did so after switching it could not: it is no longer running. So switch_to takes
// a hook that the implementation runs for it on the target's side, after `from` has been
// completely saved and before the target's own code continues:
//
//     thread A                                         thread B
//     F: switch_to(F, W_A, publish, F)
//        save F's registers and stack pointer into F
//        load W_A's stack pointer
//     [now on W_A's stack] publish(F)  --- release ---> acquire: F is suspended
//     W_A continues                                    switch_to(W_B, F)
//                                                      F continues on B
//
// The hook is the only thing that makes `from` visible, and it runs only once `from` is saved,
// so no thread can observe `from` half-saved. The release/acquire pair between publisher and
// resumer is the caller's (the hook's) business; the switch itself needs no atomics because a
// context is only ever touched by the thread that runs it or by the one thread that switches to
// it after the hook handed it over. Hooks run in every case, the first start of a fiber
// included, on the thread that continues with the target. A hook must not throw, must not switch
// and should be short (it runs with the target not yet continued).
//
// Backends.
// Both backends use the same scheme: the switcher leaves (from, hook, hook_arg) in the target's
// context, which it owns at that moment, and jumps; the target's first act when it continues
// (right after its own earlier switch returns, or at the top of the fiber's start routine) is
// to finish the bookkeeping for `from` and run the hook.
// - POSIX (fiber_context_boost.cpp): Boost.Context `fiber::resume()`. Boost hands the target
//   the handle of the context just left, which exists only once that context is completely
//   saved; the target stores it into `from`, then runs the hook. Stacks come from
//   protected_fixedsize_stack. (resume_with could run the same code on the target's stack but
//   costs more per switch; the backend's file comment has the numbers.)
// - Windows (fiber_context_win32.cpp): SwitchToFiber has saved the caller by the time the
//   target runs; the target runs the hook.
//
// Ending a fiber. An entry never returns: it ends with final_switch, after which someone else
// calls destroy(). destroy() releases the stack without unwinding it, so objects still alive on
// the fiber's stack when it calls final_switch are never destroyed: close their scopes first
// (the entry's body is typically `{ run the job } final_switch(...)`). Destroying a fiber that
// started and has not finished is forbidden (asserted in debug builds): the pool never does it,
// and unwinding it (Boost's forced_unwind) would throw through a noexcept switch_to.
// Exceptions must not escape an entry: the entry is called from a noexcept frame, so one that
// escapes calls std::terminate on the fiber.
//
// Hazards.
// - Thread-local state across a switch. switch_to may return on another OS thread. The compiler
//   assumes a function stays on one thread, so it may compute the address of a thread_local
//   once and reuse it after the call, and reuse the result of functions declared const. Seen
//   with GCC 12 -O2: under -fPIC, `a = tls; switch(); b = tls;` calls __tls_get_addr once and
//   reads b through the old thread's address (MinGW's __emutls_get_address likewise); and
//   `get_id() == (switch(), get_id())` compiles to `true`, because glibc declares pthread_self
//   const. Code that can suspend must therefore: never keep a pointer or reference to a
//   thread_local across switch_to; read
//   thread-local state only through an accessor marked SETTEE_FIBER_OPAQUE (below), which the
//   optimizer can neither inline nor treat as pure, and call it again after every switch.
//   This layer itself keeps no thread-local state (Boost's fcontext and the Win32 fiber calls
//   need none from it), so its own code cannot be miscompiled this way. With MSVC also build
//   the scheduler with /GT (fiber-safe TLS).
// - Switching while an exception is being handled. The C++ runtime keeps the list of caught
//   exceptions and the uncaught count per thread. Suspending inside a catch handler (or in a
//   destructor run by unwinding) and resuming on another thread corrupts both threads' lists.
//   Leave the handler first: keep a std::exception_ptr, rethrow it after the switch.
// - A thread context (adopt_current_thread) should only be resumed on its own thread, and
//   destroyed there while it is the running context. The pool uses it as the worker's loop.
// - Sanitizers. TSan and ASan keep per-stack bookkeeping. The POSIX backend tells them about
//   every switch (TSan's __tsan_*_fiber, ASan's __sanitizer_*_switch_fiber) when built with
//   -fsanitize=thread or -fsanitize=address, so fiber code is checked like thread code.
//
// Stack sizing. create() gets one mapping of stack_bytes (rounded up to pages) plus one
// PROT_NONE guard page below it on POSIX; on Windows stack_bytes is the reserve and pages are
// committed as the stack grows behind Windows' own guard page. Either way memory is committed on
// first touch, so a 256 KiB stack that a job uses 10 KiB of costs about 12 KiB of RAM but 256 KiB
// of address space. Overflow touches the guard and faults (SIGSEGV; EXCEPTION_STACK_OVERFLOW)
// instead of corrupting the neighbouring mapping; a frame larger than a page can jump over the
// guard, which GCC's -fstack-clash-protection prevents. The top few hundred bytes of the stack
// hold Boost's control block, so the usable size is a little under stack_bytes (POSIX enforces
// at least stack_traits::minimum_size()). Each POSIX fiber costs two kernel VMAs, so the default
// vm.max_map_count (65530) caps live fibers near 32k. Size for the deepest job: glibc's printf
// wants several KiB, recursive traversals more, and ASan builds use two to three times the stack.
//
// Usage (a worker running one job on a fiber):
//
//     struct Job { FiberContext* worker; FiberContext* self; bool done = false; };
//     void job_entry(void* p) {
//         auto* job = static_cast<Job*>(p);
//         { /* the job's work; it may switch_to(job->self, job->worker, ...) and back */ }
//         FiberContext::final_switch(job->self, job->worker, &mark_done, job);
//     }
//     FiberContext* worker = FiberContext::adopt_current_thread();
//     Job job{worker, nullptr};
//     job.self = FiberContext::create(256 * 1024, &job_entry, &job);
//     FiberContext::switch_to(worker, job.self);   // returns when the job switches back
//     ...                                          // once mark_done ran: destroy(job.self)
//     FiberContext::destroy(worker);
#pragma once

#include <cstddef>

/// Put on a function that reads thread-local state (a thread_local, errno, pthread_self) and is
/// called from code that may switch: the optimizer may not inline it or reuse its result.
#if defined(__clang__)
#define SETTEE_FIBER_OPAQUE __attribute__((noinline, optnone))
#elif defined(__GNUC__)
#define SETTEE_FIBER_OPAQUE __attribute__((noipa))
#elif defined(_MSC_VER)
#define SETTEE_FIBER_OPAQUE __declspec(noinline)
#else
#define SETTEE_FIBER_OPAQUE
#endif

namespace settee::scheduler::detail {

/// A saved execution context: a thread's own stack, or a fiber with its own stack.
/// Not thread-safe by itself: a context is touched only by the thread running it and by the
/// one thread that switches to it after it was handed over (see the hook protocol above).
class FiberContext {
public:
    /// Must never return; it ends by switching away for the last time (final_switch).
    using Entry = void (*)(void* arg);
    /// Runs on the target's side of a switch; must not throw or switch.
    using Hook = void (*)(void* arg);

    FiberContext(const FiberContext&) = delete;
    FiberContext& operator=(const FiberContext&) = delete;

    /// Context object for the calling thread's own stack. Call once per thread before
    /// switching; no switch happens. Destroy it on that thread, while it is running, when done.
    /// Throws std::bad_alloc / std::system_error on failure.
    static FiberContext* adopt_current_thread();

    /// New fiber with its own stack of `stack_bytes` that starts in entry(arg) on the first
    /// switch to it, on whichever thread makes that switch. Any thread may call it.
    /// Throws std::bad_alloc / std::system_error on failure.
    static FiberContext* create(std::size_t stack_bytes, Entry entry, void* arg);

    /// Frees a fiber that is not running and either never started or has finished (switched
    /// away for the last time with final_switch); any thread may call it once the hook of that
    /// final switch ran. Frees a thread context likewise (must be the calling thread's and the
    /// running context). Null is ignored.
    static void destroy(FiberContext* c) noexcept;

    /// Switches from `from` (MUST be the context running on this thread) to `to` (must be
    /// suspended). Returns when something switches back to `from`, possibly on another OS thread.
    /// If `hook` is non-null, hook(hook_arg) runs right after `from` has been completely saved,
    /// on the target's side, before `to` continues.
    static void switch_to(FiberContext* from, FiberContext* to, Hook hook = nullptr,
                          void* hook_arg = nullptr) noexcept;

    /// Like switch_to, but `from` (a fiber) will never be resumed: it is destroyed by someone
    /// else after the hook ran.
    [[noreturn]] static void final_switch(FiberContext* from, FiberContext* to,
                                          Hook hook = nullptr, void* hook_arg = nullptr) noexcept;

protected:
    FiberContext() = default;
    ~FiberContext() = default;
};

}  // namespace settee::scheduler::detail
