// scheduler/src/event_count.hpp — sleep until "something may have changed", without lost wake-ups.
//
// Design note
// -----------
// Idle workers and waiting threads must sleep (no CPU) and must never sleep through the event
// they wait for. This is an event count (Vyukov; Eigen's EventCount is the same idea) over one
// 32-bit futex word `epoch_` and a sleeper count `sleepers_`:
//
//   sleeper                                   notifier
//   -------                                   --------
//   e = prepare_wait():                       publish the event (push a job, count a
//       sleepers_ += 1        (seq_cst RMW)       WaitCounter down, set stop_)
//       fence                 (seq_cst)       fence / seq_cst RMW
//       e = epoch_                            if sleepers_ != 0:     (seq_cst load)
//   re-check the condition                        epoch_ += 1           (seq_cst RMW)
//       (jobs? counter zero? stop?)               futex_wake(&epoch_)
//   if it holds: cancel_wait()
//   else commit_wait(e):
//       futex_wait(&epoch_, e) while epoch_ == e
//       sleepers_ -= 1
//
// Why no wake-up is lost: all the marked operations are in the single total order S. If the
// notifier's load of sleepers_ comes after the sleeper's increment in S, it sees the sleeper and
// bumps the epoch; the sleeper either read the bumped epoch (then commit_wait returns at once)
// or read the old one, and then the kernel's futex_wait compares `epoch_` with `e` atomically
// with going to sleep, so the bump + wake cannot fall between its check and its sleep. If the
// notifier's load comes before the sleeper's increment in S, the notifier's publication is
// sequenced before that load, hence before the sleeper's fence in S, so the sleeper's re-check
// (sequenced after its fence) sees the event and cancels.
//
// The notifier's fence is what costs (a locked instruction, ~6 ns). Paths that must never lose
// a wake-up (submissions from outside the pool, WaitCounter reaching zero, shutdown) pay it.
// notify_one() skips the system call when a wake-up is already in flight (`waking_` set and
// not yet cleared by a thread leaving the wait); notify_all() never skips.
// A worker pushing onto its own deque does not (notify_hint): if it misses a sleeper, the job is
// not lost — its owner is awake and pops it before it can sleep itself — only parallelism is
// delayed until the next push or the end of the pusher's current job. `waking_` keeps a burst
// of pushes from issuing one futex system call each while a woken worker is on its way up.
//
// Hazards: the epoch wraps at 2^32; a sleeper that slept through exactly 2^32 bumps would miss
// one. Not reachable in practice (each bump is a system call).
#pragma once

#include <atomic>
#include <cstdint>

#include "parking.hpp"

namespace settee::scheduler::detail {

class EventCount {
public:
    /// Announces the calling thread as a sleeper; returns the epoch to pass to commit_wait().
    /// The caller must re-check its condition after this and then call exactly one of
    /// cancel_wait() or commit_wait().
    std::uint32_t prepare_wait() noexcept {
        sleepers_.fetch_add(1, std::memory_order_seq_cst);
        std::atomic_thread_fence(std::memory_order_seq_cst);
        // relaxed: ordered after the fence; a stale epoch only makes commit_wait return early.
        return epoch_.load(std::memory_order_relaxed);
    }

    void cancel_wait() noexcept {
        // relaxed: a notifier that still counts us only makes a spurious wake-up.
        sleepers_.fetch_sub(1, std::memory_order_relaxed);
        clear_waking();
    }

    /// Sleeps until the epoch moves past `epoch` (or spuriously). Blocks.
    void commit_wait(std::uint32_t epoch) noexcept {
        // acquire: pairs with the seq_cst bump in notify(), so the notifier's event is visible.
        while (epoch_.load(std::memory_order_acquire) == epoch) futex_wait(epoch_, epoch);
        sleepers_.fetch_sub(1, std::memory_order_relaxed);  // relaxed: see cancel_wait
        clear_waking();
    }

    /// Full-strength wake-one (see the design note): after it, some sleeper is awake, or one
    /// that was woken earlier has not yet scanned for work and will see this event.
    void notify_one() noexcept {
        std::atomic_thread_fence(std::memory_order_seq_cst);
        if (sleepers_.load(std::memory_order_relaxed) == 0) return;
        // A wake-up already in flight covers us: its thread clears waking_ and fences before it
        // scans for work, so either our fence precedes that one in S and its scan sees our
        // event, or our exchange reads the cleared flag and we wake someone ourselves.
        if (waking_.exchange(true, std::memory_order_relaxed)) return;
        epoch_.fetch_add(1, std::memory_order_seq_cst);
        futex_wake_one(epoch_);
    }

    /// Wakes every sleeper (waiters on a counter, shutdown). Never throttled.
    void notify_all() noexcept {
        std::atomic_thread_fence(std::memory_order_seq_cst);
        notify_all_after_fence();
    }

    /// notify_all() for a caller whose publication was itself a seq_cst RMW (WaitCounter::done).
    void notify_all_after_fence() noexcept {
        if (sleepers_.load(std::memory_order_seq_cst) == 0) return;
        epoch_.fetch_add(1, std::memory_order_seq_cst);
        futex_wake_all(epoch_);
    }

    /// Cheap hint for a worker that just pushed onto its own deque: no fence, at most one
    /// system call per wake-up in flight. May miss a sleeper (see the design note).
    void notify_hint() noexcept {
        // relaxed: a hint; a miss costs parallelism, never progress.
        if (sleepers_.load(std::memory_order_relaxed) == 0) return;
        if (waking_.load(std::memory_order_relaxed) ||
            waking_.exchange(true, std::memory_order_relaxed))
            return;
        epoch_.fetch_add(1, std::memory_order_seq_cst);
        futex_wake_one(epoch_);
    }

    [[nodiscard]] std::uint32_t sleepers() const noexcept {
        return sleepers_.load(std::memory_order_relaxed);
    }

private:
    // Every thread leaving prepare_wait() clears the in-flight flag, then fences before it
    // scans for work again: the half of notify_one()'s throttle argument on this side.
    void clear_waking() noexcept {
        if (waking_.load(std::memory_order_relaxed)) waking_.store(false, std::memory_order_relaxed);
        std::atomic_thread_fence(std::memory_order_seq_cst);
    }

    alignas(64) std::atomic<std::uint32_t> epoch_{0};
    std::atomic<std::uint32_t> sleepers_{0};
    std::atomic<bool> waking_{false};
};

}  // namespace settee::scheduler::detail
