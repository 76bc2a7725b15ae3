// settee/scheduler/wait_counter.hpp — "N things still to finish", waited on by an Executor.
//
// Design note
// -----------
// A WaitCounter is what a thread waits on (Executor::wait, Executor::suspend). It counts
// outstanding work; whoever brings it to zero must make sure a waiter that went to sleep, or a
// fiber that suspended on it, learns about it. Two hazards shape the layout:
//
//  * Use after free (SOFA #6116 shape): the waiter may return and destroy the counter the moment
//    it observes zero. So `done()` reads everything it needs (the executor to notify) *before*
//    its decrement, and after the decrement touches the counter only when a suspended fiber is
//    registered: a suspended waiter cannot return before it is resumed, so the counter is alive.
//  * Lost wake-up: the decrement is a seq_cst RMW; the executor's notify_waiters() reads its
//    sleeper count with seq_cst. A parking waiter announces itself (seq_cst RMW) before
//    re-reading the counter. In the single total order either the notifier sees the sleeper, or
//    the sleeper's re-read sees zero. (Proof sketch in scheduler/src/event_count.hpp.)
//
// state_ = (count << 1) | kSuspended. kSuspended is set by the executor, on the suspended
// fiber's behalf, only after its context has been saved (see Pool::suspend), and only while the
// count is non-zero; `resume_` then holds the job that resumes that fiber.
#pragma once

#include <atomic>
#include <cassert>
#include <cstdint>

#include "settee/scheduler/detail/sync_point.hpp"
#include "settee/scheduler/job.hpp"

namespace settee::scheduler {

class Executor;

/// Counts outstanding work for one waiter. Construct with the executor whose threads wait on it.
/// add() and done() may be called from any thread; exactly one waiter at a time.
///
///   WaitCounter pending{exec, 2};
///   exec.submit(a); exec.submit(b);   // each job calls pending.done() last
///   exec.wait(pending);               // helps run jobs until both are done
class WaitCounter {
public:
    explicit WaitCounter(Executor& exec, std::int64_t initial = 0) noexcept
        : exec_(&exec), state_(static_cast<std::uint64_t>(initial) << 1) {}
    WaitCounter(const WaitCounter&) = delete;
    WaitCounter& operator=(const WaitCounter&) = delete;

    /// Adds n outstanding items. Call before the work that will call done() is submitted.
    void add(std::int64_t n = 1) noexcept {
        // relaxed: the submit that follows publishes the job (and with it this increment) to
        // whichever thread will later call done(); the waiter only reads after that submit.
        SETTEE_SYNC_POINT();
        state_.fetch_add(static_cast<std::uint64_t>(n) << 1, std::memory_order_relaxed);
    }

    /// Sets the count to n. Only while no other thread can reach the counter (before the work is
    /// submitted, after it is all done): it is a plain store, the cheap path of Task::fork().
    void reset(std::int64_t n) noexcept {
        // relaxed: published with the job by the submit that follows.
        state_.store(static_cast<std::uint64_t>(n) << 1, std::memory_order_relaxed);
    }

    /// Marks one item finished. Must be the last access of the finishing job to anything the
    /// waiter owns: the waiter may destroy this counter as soon as it observes zero.
    void done() noexcept;

    /// True when nothing is outstanding. acquire: pairs with the seq_cst decrement in done(), so
    /// everything the finished work wrote is visible to the waiter.
    [[nodiscard]] bool is_zero() const noexcept {
        SETTEE_SYNC_POINT();
        return (state_.load(std::memory_order_acquire) >> 1) == 0;
    }

    [[nodiscard]] std::int64_t count() const noexcept {
        return static_cast<std::int64_t>(state_.load(std::memory_order_acquire) >> 1);
    }

    [[nodiscard]] Executor& executor() const noexcept { return *exec_; }

    // ---- executor-side protocol (used by Pool::suspend; not for users) ----

    /// Registers `resume` to be submitted when the count reaches zero. Returns false (and
    /// registers nothing) when the count is already zero. Called after the waiting context is
    /// saved, from the thread that switched away from it.
    bool try_register_resume(Job& resume) noexcept {
        resume_ = &resume;
        // acquire (load and CAS failure): when we read zero, the caller resumes the waiter
        // itself, and the waiter must see everything the finished work wrote; this pairs with
        // the seq_cst decrements in done(), as is_zero() does.
        SETTEE_SYNC_POINT();
        std::uint64_t s = state_.load(std::memory_order_acquire);
        while ((s >> 1) != 0) {
            assert((s & kSuspended) == 0 && "one waiter per WaitCounter");
            // release: publishes resume_ to the done() whose seq_cst decrement reads this bit.
            SETTEE_SYNC_POINT();
            if (state_.compare_exchange_weak(s, s | kSuspended, std::memory_order_release,
                                             std::memory_order_acquire))
                return true;
        }
        return false;
    }

private:
    static constexpr std::uint64_t kSuspended = 1;

    Executor* const exec_;
    std::atomic<std::uint64_t> state_;
    Job* resume_ = nullptr;
};

}  // namespace settee::scheduler

#include "settee/scheduler/executor.hpp"

namespace settee::scheduler {

inline void WaitCounter::done() noexcept {
    Executor* const exec = exec_;  // read before the decrement: see the design note.
    // seq_cst: orders this decrement against the sleeper-count read in notify_waiters() below,
    // and against a parking waiter's announcement (the lost-wake-up argument above). It also
    // releases the finished work to the waiter's acquire load in is_zero().
    SETTEE_SYNC_POINT();
    const std::uint64_t old = state_.fetch_sub(2, std::memory_order_seq_cst);
    assert((old >> 1) != 0 && "WaitCounter::done() without matching add()");
    if ((old >> 1) != 1) return;
    // Touches only the calling thread's perturbation state, never the counter (which the
    // waiter may already be destroying when no fiber is suspended on it).
    SETTEE_SYNC_POINT();
    if (old & kSuspended) {
        // The waiter is a suspended fiber; it cannot run (or free this counter) until we
        // submit its resume job. The RMW above synchronises with the release CAS that set the
        // bit, so resume_ is visible.
        state_.store(0, std::memory_order_relaxed);
        SETTEE_SYNC_POINT();
        exec->submit(*resume_);
        return;
    }
    exec->notify_waiters();
}

}  // namespace settee::scheduler
