// scheduler/src/fiber_context_boost.cpp — FiberContext on Boost.Context (every non-Windows target).
//
// How the contract maps onto boost::context::fiber (see the design note in fiber_context.hpp):
//
// - A suspended context owns the Boost handle of its saved state (`suspended_`); a running one
//   holds a null handle. switch_to(from, to) leaves (from, hook, hook_arg) in `to`, which it owns
//   at that point, and calls to->suspended_.resume(). Boost returns the handle of the context
//   just left on the target's side (from the target's own earlier resume(), or as the argument
//   of FiberStart on first start), and it creates that handle only after `from` is completely
//   saved. The target's first act, arrive(), stores the handle into `from`, then runs the hook.
//   So by the time the hook can publish `from`, from->suspended_ is valid.
// - Why resume() and not resume_with(fn), Boost's own way to run fn on the target's side: the
//   pending fields give the same ordering, and resume_with adds ontop_fcontext's extra call and
//   mispredicted return. Measured in one process on the development machine (Boost 1.74,
//   x86-64, ns per one-way switch, medians): this switch_to 26, the same built on resume_with
//   28 to 33; bare loops of resume() 11 and of resume_with() 25. Most of the gap between 26 and
//   11 is the return out of switch_to after the stack changed, which the CPU predicts from the
//   other stack's calls; any switch that is not inlined into its caller's loop pays it.
// - Ending: final_switch does the same as switch_to; the handle stored for it is never resumed.
//   destroy() does NOT let ~fiber run on a live handle: that would resume the fiber to throw
//   boost::context::detail::forced_unwind from its suspension point, i.e. through the noexcept
//   switch_to, which terminates. Instead the handle is kept in a union that is never destroyed
//   and the stack mapping is released directly. That skips Boost's control block on the stack,
//   which is sound because its members (stack_context, the allocator, FiberStart) are trivially
//   destructible (static_assert below) and Boost keeps no other record of a fiber.
//   Consequence: forced unwinding never happens; a fiber that started and has not finished must
//   not be destroyed (asserted), and objects alive on a fiber stack at final_switch are leaked.
// - Exceptions: FiberStart calls the entry through the noexcept run_entry, so an exception that
//   escapes an entry calls std::terminate on the fiber, before Boost's trampoline sees it.
// - The guard page: protected_fixedsize_stack only asserts that its mprotect succeeded; create()
//   repeats the (idempotent) mprotect and fails with std::system_error if the guard is missing,
//   so a process short of mappings gets an error instead of an unguarded stack.
#if !defined(_WIN32)

#include "fiber_context.hpp"

#include <boost/context/fiber.hpp>
#include <boost/context/preallocated.hpp>
#include <boost/context/protected_fixedsize_stack.hpp>
#include <boost/context/stack_context.hpp>
#include <boost/context/stack_traits.hpp>

#include <sys/mman.h>

#include <algorithm>
#include <cassert>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <new>
#include <system_error>
#include <type_traits>
#include <utility>

#if defined(__SANITIZE_THREAD__)
#define SETTEE_FIBER_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define SETTEE_FIBER_TSAN 1
#endif
#endif

#if defined(__SANITIZE_ADDRESS__)
#define SETTEE_FIBER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SETTEE_FIBER_ASAN 1
#endif
#endif

#if defined(SETTEE_FIBER_TSAN)
#include <sanitizer/tsan_interface.h>
#endif
#if defined(SETTEE_FIBER_ASAN)
#include <sanitizer/asan_interface.h>
#include <sanitizer/common_interface_defs.h>
#endif

namespace settee::scheduler::detail {
namespace {

namespace bctx = boost::context;

struct BoostFiberContext final : FiberContext {
    BoostFiberContext() noexcept : suspended_{} {}
    // Deliberately leaves suspended_ alone: see "Ending" in the file comment.
    ~BoostFiberContext() {}

    // Valid while this context is suspended (or finished), null while it runs.
    union {
        bctx::fiber suspended_;
    };
    // The fiber's mapping (guard page included); sp == nullptr for a thread context.
    bctx::stack_context stack_{};
    Entry entry_ = nullptr;
    void* arg_ = nullptr;
    // Left by the context that switches here, read by this one when it continues: whose handle
    // Boost returns (it stores it there) and the hook to run.
    BoostFiberContext* arriving_from_ = nullptr;
    Hook pending_hook_ = nullptr;
    void* pending_hook_arg_ = nullptr;
    // Written by the fiber itself, read by destroy() after the final hook handed it over.
    bool started_ = false;
    bool finished_ = false;
#if defined(SETTEE_FIBER_TSAN)
    void* tsan_fiber_ = nullptr;
#endif
#if defined(SETTEE_FIBER_ASAN)
    // ASan's fake stack of this context while it is switched out; its stack extent (a thread
    // context learns its own from the first switch away from it).
    void* asan_fake_stack_ = nullptr;
    const void* asan_stack_bottom_ = nullptr;
    std::size_t asan_stack_size_ = 0;
#endif
};

BoostFiberContext* impl(FiberContext* c) noexcept {
    return static_cast<BoostFiberContext*>(c);
}

// Sanitizer bookkeeping, called right before the jump (leaving) and first thing on the target's
// stack (arriving). Both compile to nothing in ordinary builds.
// Leaving keeps `from`'s ASan fake stack even on a final switch: the final hook may still read
// objects on the finished fiber's frames, which live there (detect_stack_use_after_return=1).
// destroy() frees it.
void sanitizer_leave(BoostFiberContext* from, BoostFiberContext* to) noexcept {
#if defined(SETTEE_FIBER_ASAN)
    __sanitizer_start_switch_fiber(&from->asan_fake_stack_, to->asan_stack_bottom_,
                                   to->asan_stack_size_);
#else
    (void)from;
#endif
#if defined(SETTEE_FIBER_TSAN)
    __tsan_switch_to_fiber(to->tsan_fiber_, 0);
#else
    (void)to;
#endif
}

void sanitizer_arrive(BoostFiberContext* from, BoostFiberContext* to) noexcept {
#if defined(SETTEE_FIBER_ASAN)
    __sanitizer_finish_switch_fiber(to->asan_fake_stack_, &from->asan_stack_bottom_,
                                    &from->asan_stack_size_);
#else
    (void)from;
    (void)to;
#endif
}

// ASan frees a fake stack only when the context owning it leaves for good. destroy() runs on
// some other context, so it briefly takes on the dead fiber's fake stack on its own stack and
// leaves that for good, then takes its own back: two start/finish pairs that move no stack.
// Runs on the real stack so that no frame of its own lives in a fake stack while they swap.
#if defined(SETTEE_FIBER_ASAN)
__attribute__((no_sanitize_address)) void sanitizer_free_fake_stack(void* dead) noexcept {
    if (dead == nullptr) {
        return;
    }
    void* own = nullptr;
    const void* bottom = nullptr;
    std::size_t size = 0;
    __sanitizer_start_switch_fiber(&own, nullptr, 0);
    __sanitizer_finish_switch_fiber(dead, &bottom, &size);
    __sanitizer_start_switch_fiber(nullptr, bottom, size);
    __sanitizer_finish_switch_fiber(own, nullptr, nullptr);
}
#endif

// ASan leaves the redzones of frames that were switched away from poisoned (they are live
// frames of a suspended stack). A finished fiber's stack is unmapped with its last frames still
// poisoned, and ASan does not clear shadow on munmap, so the next mapping at that address would
// inherit them: clear the shadow of a stack when it is mapped and before it is unmapped.
void sanitizer_clear_stack(const bctx::stack_context& stack) noexcept {
#if defined(SETTEE_FIBER_ASAN)
    __asan_unpoison_memory_region(static_cast<char*>(stack.sp) - stack.size, stack.size);
#else
    (void)stack;
#endif
}

// The first thing a context does when it continues: `left` is the handle of the context that
// switched to it, which is completely saved by now.
void arrive(BoostFiberContext* self, bctx::fiber&& left) noexcept {
    BoostFiberContext* from = self->arriving_from_;
    sanitizer_arrive(from, self);
    assert(!from->suspended_ && "switch_to: `from` was not the running context");
    from->suspended_ = std::move(left);
    const FiberContext::Hook hook = self->pending_hook_;
    if (hook != nullptr) {
        hook(self->pending_hook_arg_);
    }
}

// Leaves what the target's arrive() needs in the target, then jumps. Returns once something
// switches back to `from`, with that context's handle.
bctx::fiber leave(BoostFiberContext* from, BoostFiberContext* to, FiberContext::Hook hook,
                  void* hook_arg) noexcept {
    assert(from != to);
    assert(to->suspended_ && "switch_to: `to` is not suspended");
    assert(!to->finished_ && "switch_to: `to` has finished");
    to->arriving_from_ = from;
    to->pending_hook_ = hook;
    to->pending_hook_arg_ = hook_arg;
    sanitizer_leave(from, to);
    return std::move(to->suspended_).resume();
}

[[noreturn]] void run_entry(BoostFiberContext* self) noexcept {
    self->started_ = true;
    self->entry_(self->arg_);
    std::fputs("settee: a FiberContext entry returned; it must end with final_switch\n", stderr);
    std::abort();
}

// Boost's context function, called on the first switch to the fiber with the switcher's handle.
struct FiberStart {
    BoostFiberContext* self;

    bctx::fiber operator()(bctx::fiber&& left) const {
        arrive(self, std::move(left));
        run_entry(self);
    }
};

using StackAllocator = bctx::protected_fixedsize_stack;

// destroy() skips the destructor of Boost's control block on the fiber stack; these are its
// members besides the stack_context.
static_assert(std::is_trivially_destructible_v<StackAllocator>);
static_assert(std::is_trivially_destructible_v<FiberStart>);
static_assert(std::is_trivially_destructible_v<bctx::stack_context>);

}  // namespace

FiberContext* FiberContext::adopt_current_thread() {
    auto c = std::make_unique<BoostFiberContext>();
#if defined(SETTEE_FIBER_TSAN)
    c->tsan_fiber_ = __tsan_get_current_fiber();
#endif
    return c.release();
}

FiberContext* FiberContext::create(std::size_t stack_bytes, Entry entry, void* arg) {
    assert(entry != nullptr);
    auto c = std::make_unique<BoostFiberContext>();
    c->entry_ = entry;
    c->arg_ = arg;

    StackAllocator allocator(std::max(stack_bytes, bctx::stack_traits::minimum_size()));
    c->stack_ = allocator.allocate();  // throws std::bad_alloc
    void* guard = static_cast<char*>(c->stack_.sp) - c->stack_.size;
    if (::mprotect(guard, bctx::stack_traits::page_size(), PROT_NONE) != 0) {
        const int error = errno;
        allocator.deallocate(c->stack_);
        throw std::system_error(error, std::generic_category(), "fiber stack guard page");
    }
    sanitizer_clear_stack(c->stack_);

#if defined(SETTEE_FIBER_TSAN)
    // Boost enters the new stack once while constructing (and parks there): let TSan account that
    // frame to the new fiber instead of leaving it on this thread's shadow stack.
    void* const creator = __tsan_get_current_fiber();
    c->tsan_fiber_ = __tsan_create_fiber(0);
    __tsan_switch_to_fiber(c->tsan_fiber_, 0);
#endif
    c->suspended_ = bctx::fiber(std::allocator_arg,
                                bctx::preallocated(c->stack_.sp, c->stack_.size, c->stack_),
                                allocator, FiberStart{c.get()});
#if defined(SETTEE_FIBER_TSAN)
    __tsan_switch_to_fiber(creator, 0);
#endif
#if defined(SETTEE_FIBER_ASAN)
    c->asan_stack_bottom_ = guard;
    c->asan_stack_size_ = c->stack_.size;
#endif
    return c.release();
}

void FiberContext::destroy(FiberContext* base) noexcept {
    if (base == nullptr) {
        return;
    }
    BoostFiberContext* c = impl(base);
    if (c->stack_.sp == nullptr) {
        assert(!c->suspended_ && "destroy: a thread context must be the running context");
    } else {
        assert((!c->started_ || c->finished_) && "destroy: fiber started but did not finish");
#if defined(SETTEE_FIBER_TSAN)
        __tsan_destroy_fiber(c->tsan_fiber_);
#endif
#if defined(SETTEE_FIBER_ASAN)
        sanitizer_free_fake_stack(c->asan_fake_stack_);
#endif
        sanitizer_clear_stack(c->stack_);
        StackAllocator{}.deallocate(c->stack_);
    }
    delete c;
}

void FiberContext::switch_to(FiberContext* from_base, FiberContext* to_base, Hook hook,
                             void* hook_arg) noexcept {
    BoostFiberContext* from = impl(from_base);
    bctx::fiber left = leave(from, impl(to_base), hook, hook_arg);
    // Back on `from`, possibly on another thread.
    arrive(from, std::move(left));
}

void FiberContext::final_switch(FiberContext* from_base, FiberContext* to_base, Hook hook,
                                void* hook_arg) noexcept {
    BoostFiberContext* from = impl(from_base);
    assert(from->stack_.sp != nullptr && "final_switch: only a fiber can finish");
    from->finished_ = true;
    bctx::fiber left = leave(from, impl(to_base), hook, hook_arg);
    (void)left;
    std::fputs("settee: a FiberContext was resumed after final_switch\n", stderr);
    std::abort();
}

}  // namespace settee::scheduler::detail

#endif  // !defined(_WIN32)
