// scheduler/src/event_count.hpp — sleep until "something may have changed", without lost wake-ups.
//
// Design note
// -----------
// Idle workers and waiting threads must sleep (no CPU) and must never sleep through the event
// they wait for. This is an event count (Vyukov; Eigen's EventCount is the same idea): one
// 64-bit word `state_` holding two counts, and one 32-bit futex word `epoch_`:
//
//   state_ = signals << 32 | sleepers
//     sleepers  threads between prepare_wait() and their leaving (cancel_wait() or the end of
//               commit_wait())
//     signals   wake-ups issued to them and not yet taken; invariant signals <= sleepers
//
//   sleeper                                   notifier (notify_one)
//   -------                                   --------
//   prepare_wait():                           publish the event (push a job, fill a mailbox)
//     sleepers += 1                 (RMW)     fence
//     fence                                   s = state_
//     e = epoch_                              if signals(s) == sleepers(s): return
//   re-check the condition                    CAS signals += 1       (retry on change)
//     (jobs? counter zero? stop?)             epoch_ += 1
//   if it holds: cancel_wait() = leave()      futex_wake_one(&epoch_)
//   else commit_wait(e):
//     if signals > 0: leave()   (CAS: take it, do not sleep)       notify_all (broadcast)
//     else: futex_wait(&epoch_, e) while epoch_ == e, then leave() --------------------
//   leave(): CAS sleepers -= 1 and, if signals > 0,                 fence
//            signals -= 1; fence; return whether it took one        if sleepers(state_) == 0: return
//                                                                   epoch_ += 1
//                                                                   futex_wake_all(&epoch_)
//
// Every access to state_ and epoch_ is seq_cst, so they all lie in the single total order S
// (the futex calls check and sleep atomically with respect to each other, as one more such
// access).
//
// The obligation a signal carries. Signals are not addressed: any announced thread may take one
// in leave(). Whoever takes one must scan for every kind of work that notify_one() announces,
// or pass the signal on with notify_one(). The idle loop (idle_loop.hpp) passes it on when it
// leaves because its own condition came true (a helping waiter whose counter reached zero), and
// a thread that cannot run some kind of work (the pool's slot-0 thread and resume jobs) never
// depends on a signal for it: that kind is announced with the broadcast, which nobody can take
// from another thread. The model test found both of those holes in a first version of this
// protocol (tests/scheduler/event_count_model_test.cpp).
//
// Why notify_one() loses no wake-up. Let N publish an event P, fence (F_N), and read state_ (L).
//  (a) A sleeper whose fence F_S precedes F_N in S has its increment seen by L (it is
//      sequenced before F_S). One whose F_S follows F_N re-checks after F_S and sees P (the
//      fence-fence rule), so it cancels. So a sleeper that misses P is counted by L.
//  (b) If L finds signals == sleepers, every counted sleeper is matched by a pending signal
//      that a leave() after L in S will take, and the taker fences after taking it: F_N precedes
//      that fence in S, so the taker's scan sees P (or the taker passes it on, a new notify_one()
//      that happens after P). N may return without a system call. This is the throttle: a burst
//      of notifications while woken threads are on their way up costs one wake-up per sleeper,
//      not one per notification.
//  (c) Else N adds a signal (CAS), bumps the epoch and wakes one futex waiter. The taker of a
//      signal reads state_ at or after N's CAS (all later writes are RMWs: a release sequence),
//      so it synchronises with N and sees P. Someone takes it: a sleeper cannot block while a
//      signal is pending, because commit_wait() takes a pending signal instead of sleeping.
//      One that read signals == 0 there did so before N's CAS, hence read its epoch `e` before
//      N's bump; then either its futex_wait sees the bumped epoch and returns, or it was already
//      blocked when N's futex_wake_one ran, and that wake-up woke it or another blocked sleeper,
//      which leaves and takes a signal.
// Why the broadcast loses none: (a) as above. A counted sleeper that read its epoch before the
// bump returns from futex_wait (the bump precedes futex_wake_all). One that read it after the
// bump read-from the bump (seq_cst RMW, a release), so P happens before its re-check, which sees
// P and cancels. No signal is involved, so no other thread can take its wake-up.
//
// The bug this replaces (2026-12-17): notify_one() skipped the wake-up whenever a flag said "a
// wake-up is in flight", set by the notifier and cleared by any thread leaving a wait. A sleeper
// that read the bumped epoch and went to sleep, or that cancelled before the notifier set the
// flag, cleared nothing; the flag stayed set with no thread on its way up, and every later
// notify_one() returned while the only worker slept with a submitted job waiting. The model test
// explores every interleaving of small models of this protocol and of the old one (where it
// finds that trace); the perturbation build (SETTEE_PERTURB) shakes the real code.
//
// notify_hint() is for a worker that pushed onto its own deque, the hot path of fork-join: it
// carries no fence. Its half of (a) is then supplied by the sleeper, as in the deque's
// asymmetric fences: an event count built with `barrier_on_sleep` makes every prepare_wait()
// issue a process-wide barrier (process_barrier.hpp) after its fence. The barrier executes a
// full fence on the pusher at some point B: if the push was before B, the sleeper's re-check
// (after the barrier returns) sees it; if after, the pusher's later load of state_ sees the
// sleeper's increment (made before the barrier started), and (b) or (c) follows. So a hint
// never misses a sleeper either; the price is one barrier per sleep (microseconds), paid only
// after the spin window, where a sleep and its wake-up cost tens of microseconds anyway. Without
// a process barrier (the event count is built without it) notify_hint() fences like
// notify_one(). Earlier versions let the hint miss a sleeper, which stalls a job that spins
// until another job it pushed has started (an engine's solver tasks do that).
//
// Hazards: the epoch wraps at 2^32; a sleeper that slept through exactly 2^32 bumps would miss
// one (not reachable: each bump is followed by a system call). Both counts fit 32 bits (threads).
#pragma once

#include <atomic>
#include <cstdint>

#include "parking.hpp"
#include "process_barrier.hpp"
#include "settee/scheduler/detail/sync_point.hpp"

namespace settee::scheduler::detail {

class EventCount {
public:
    /// `barrier_on_sleep`: every prepare_wait() issues a process barrier, so that notify_hint()
    /// needs no fence (design note). Only when process_barrier_available().
    explicit EventCount(bool barrier_on_sleep = false) noexcept : barrier_on_sleep_(barrier_on_sleep) {}

    /// Announces the calling thread as a sleeper; returns the epoch to pass to commit_wait().
    /// The caller must re-check its condition after this and then call exactly one of
    /// cancel_wait() or commit_wait(), and re-check again after either before waiting anew.
    std::uint32_t prepare_wait() noexcept {
        SETTEE_SYNC_POINT();
        state_.fetch_add(kSleeper, std::memory_order_seq_cst);
        SETTEE_SYNC_POINT();
        std::atomic_thread_fence(std::memory_order_seq_cst);
        // The fence of every thread that pushed with notify_hint() (design note).
        if (barrier_on_sleep_) process_barrier();
        SETTEE_SYNC_POINT();
        return epoch_.load(std::memory_order_seq_cst);
    }

    /// The re-check found the condition true: leave without sleeping. Returns true when it took
    /// a signal: the caller must then scan for work, or pass the signal on (notify_one()).
    [[nodiscard]] bool cancel_wait() noexcept { return leave(); }

    /// Sleeps until a notification that came after prepare_wait() (or spuriously). Blocks.
    /// Returns true when it took a signal (as cancel_wait()).
    [[nodiscard]] bool commit_wait(std::uint32_t epoch) noexcept {
        SETTEE_SYNC_POINT();
        std::uint64_t s = state_.load(std::memory_order_seq_cst);
        while (signals(s) != 0) {
            // A pending signal is ours to take: sleeping now could leave it untaken (see (c)).
            SETTEE_SYNC_POINT();
            if (state_.compare_exchange_weak(s, s - kSleeper - kSignal, std::memory_order_seq_cst)) {
                SETTEE_SYNC_POINT();
                std::atomic_thread_fence(std::memory_order_seq_cst);
                return true;
            }
        }
        for (;;) {
            SETTEE_SYNC_POINT();
            if (epoch_.load(std::memory_order_seq_cst) != epoch) break;
            futex_wait(epoch_, epoch);
        }
        return leave();
    }

    /// Full-strength wake-one (see the design note): after it, a sleeper that could have missed
    /// the caller's event is awake or holds a signal it will take before it sleeps.
    void notify_one() noexcept {
        SETTEE_SYNC_POINT();
        std::atomic_thread_fence(std::memory_order_seq_cst);
        signal_one();
    }

    /// Wakes every sleeper (waiters on a counter, shutdown, resumed fibers): a broadcast, not
    /// signals, so no thread can take it from another.
    void notify_all() noexcept {
        SETTEE_SYNC_POINT();
        std::atomic_thread_fence(std::memory_order_seq_cst);
        broadcast();
    }

    /// notify_all() for a caller whose publication was itself a seq_cst RMW (WaitCounter::done):
    /// that RMW orders the publication before the load of state_ in S, as the fence would.
    void notify_all_after_fence() noexcept { broadcast(); }

    /// notify_one() for a worker that just pushed onto its own deque: without a fence when the
    /// sleepers issue process barriers (design note), else with one. No system call unless a
    /// sleeper is still unsignalled.
    void notify_hint() noexcept {
        SETTEE_SYNC_POINT();
        if (!barrier_on_sleep_) std::atomic_thread_fence(std::memory_order_seq_cst);
        // relaxed: ordered after our push by the sleeper's process barrier (or the fence above);
        // the CAS in signal_one() is seq_cst, so a signal it adds is a real one.
        const std::uint64_t s = state_.load(std::memory_order_relaxed);
        if (signals(s) == sleepers(s)) return;
        signal_one();
    }

    /// Threads announced as sleepers (a hint for statistics and tests). Any thread.
    [[nodiscard]] std::uint32_t sleepers() const noexcept {
        return sleepers(state_.load(std::memory_order_relaxed));  // relaxed: a snapshot
    }

private:
    static constexpr std::uint64_t kSleeper = 1;
    static constexpr std::uint64_t kSignal = std::uint64_t{1} << 32;

    static std::uint32_t sleepers(std::uint64_t s) noexcept { return static_cast<std::uint32_t>(s); }
    static std::uint32_t signals(std::uint64_t s) noexcept { return static_cast<std::uint32_t>(s >> 32); }

    /// Adds one signal if some sleeper is unsignalled, then bumps the epoch and wakes one futex
    /// waiter. Returns at once when every sleeper holds one.
    void signal_one() noexcept {
        SETTEE_SYNC_POINT();
        std::uint64_t s = state_.load(std::memory_order_seq_cst);
        for (;;) {
            if (signals(s) == sleepers(s)) return;
            SETTEE_SYNC_POINT();
            if (state_.compare_exchange_weak(s, s + kSignal, std::memory_order_seq_cst)) break;
        }
        SETTEE_SYNC_POINT();
        epoch_.fetch_add(1, std::memory_order_seq_cst);
        SETTEE_SYNC_POINT();
        futex_wake_one(epoch_);
    }

    /// Bumps the epoch and wakes every futex waiter, unless nobody is announced (design note).
    void broadcast() noexcept {
        SETTEE_SYNC_POINT();
        if (sleepers(state_.load(std::memory_order_seq_cst)) == 0) return;
        SETTEE_SYNC_POINT();
        epoch_.fetch_add(1, std::memory_order_seq_cst);
        SETTEE_SYNC_POINT();
        futex_wake_all(epoch_);
    }

    /// Leaves the sleeper set, taking a pending signal if there is one, then fences so that the
    /// caller's next scan is ordered after the notification it took ((b) and (c) above).
    /// Returns whether it took one.
    bool leave() noexcept {
        SETTEE_SYNC_POINT();
        std::uint64_t s = state_.load(std::memory_order_seq_cst);
        bool took = false;
        for (;;) {
            took = signals(s) != 0;
            const std::uint64_t next = s - kSleeper - (took ? kSignal : 0);
            SETTEE_SYNC_POINT();
            if (state_.compare_exchange_weak(s, next, std::memory_order_seq_cst)) break;
        }
        SETTEE_SYNC_POINT();
        std::atomic_thread_fence(std::memory_order_seq_cst);
        return took;
    }

    alignas(64) std::atomic<std::uint32_t> epoch_{0};
    std::atomic<std::uint64_t> state_{0};
    const bool barrier_on_sleep_;
};

}  // namespace settee::scheduler::detail
