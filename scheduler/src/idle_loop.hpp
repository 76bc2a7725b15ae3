// scheduler/src/idle_loop.hpp — the help-first wait loop shared by the pool executors: run work
// while there is some, spin for a while when there is none, then sleep on the event count.
//
// Design note
// -----------
// Waking a sleeping thread costs tens of microseconds on the target machines, far more than a
// short scan, so a thread that finds nothing keeps scanning for `spin_ns` before it sleeps; an
// idle executor still ends up using no CPU. The work-stealing pool and the central queue wait
// the same way and differ only in how they find work, so the loop is written once here and each
// executor passes its own steps in (a template over lambdas: the executor's find-and-run step
// stays inlined on the spin path, no indirect calls).
//
//   loop until done():
//     run_one()                 found and ran a job        -> idle clock reset, scan again
//     idle for < spin_ns        relax(), scan again
//     e = prepare_wait()        announce as a sleeper (EventCount, seq_cst)
//     done() || work_visible()  -> cancel_wait(), scan again
//     on_park(); commit_wait(e); on_wake(slept ns); idle clock reset
//   if the last cancel/commit took a signal that no scan honoured: notify_one() (pass it on)
//
// Why no wake-up is lost: the re-check of done() and work_visible() sits between
// prepare_wait() and commit_wait(), exactly where event_count.hpp's protocol puts the sleeper's
// re-check; a publication that the re-check misses is ordered after our announcement and its
// notifier sees us and bumps the epoch (the argument is in event_count.hpp). The loads inside
// work_visible() may therefore be relaxed: they are ordered after the seq_cst fence in
// prepare_wait() and pair with the notifier's fence (or seq_cst RMW) after its publication.
// (A worker's push onto its own deque notifies without a fence; the sleeper's process barrier
// in prepare_wait() stands in for it, event_count.hpp.)
//
// Hazards: on a fiber-running worker, run_one() may switch fibers and continue on another thread;
// the loop's own state (idle clock, epoch) lives on the fiber's stack and moves with it, and the
// steps must re-read anything thread-bound (the pool's current slot) after run_one() returns.
#pragma once

#include <chrono>
#include <cstdint>

#include "event_count.hpp"

namespace settee::scheduler::detail {

/// Monotonic nanoseconds (steady_clock) for idle windows and idle-time statistics. Any thread.
inline std::uint64_t now_ns() noexcept {
    return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                          std::chrono::steady_clock::now().time_since_epoch())
                                          .count());
}

/// Runs the calling thread's wait loop until done() is true: run_one() finds and runs one job
/// (false when there was none), relax() is called on each idle scan within the spin window,
/// work_visible() is the sleeper's re-check after prepare_wait() (true: do not sleep),
/// on_park() runs just before the thread sleeps, on_wake(ns) after it slept ns. Blocks.
///
///   spin_then_park(idle_, spin_ns, done, run_one, [] {}, visible, [] {}, [](std::uint64_t) {});
template <class Done, class RunOne, class Relax, class WorkVisible, class OnPark, class OnWake>
void spin_then_park(EventCount& idle, std::uint64_t spin_ns, Done&& done, RunOne&& run_one, Relax&& relax,
                    WorkVisible&& work_visible, OnPark&& on_park, OnWake&& on_wake) noexcept {
    std::uint64_t idle_since = 0;
    bool took_signal = false;  // taken by the last leave and not yet honoured by a scan
    while (!done()) {
        took_signal = false;  // run_one() below is the scan that honours it
        if (run_one()) {
            idle_since = 0;
            continue;
        }
        const std::uint64_t now = now_ns();
        if (idle_since == 0) idle_since = now;
        if (now - idle_since < spin_ns) {
            relax();
            continue;
        }
        const std::uint32_t epoch = idle.prepare_wait();
        if (done() || work_visible()) {
            took_signal = idle.cancel_wait();
            continue;
        }
        on_park();
        took_signal = idle.commit_wait(epoch);
        on_wake(now_ns() - now);
        idle_since = 0;
    }
    // Leaving on our own condition with a signal meant for someone who scans: pass it on.
    if (took_signal) idle.notify_one();
}

}  // namespace settee::scheduler::detail
