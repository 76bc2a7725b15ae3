// scheduler/src/central_queue_executor.hpp — the baseline: shared locked queues for everybody,
// with waits that help only with deeper work.
//
// Design note
// -----------
// Problem. All jobs go through shared mutex-protected FIFOs (no per-worker deques): what a first
// thread pool looks like and what work stealing is measured against — every submit and every
// take is a lock round trip on one shared cache line. Threads and waiting follow the
// work-stealing pool: `threads - 1` background workers, the thread inside wait() helps, idle
// threads spin for spin_us and then sleep on the event count (event_count.hpp; the loop itself
// is idle_loop.hpp). A waiter that may help with ANY queued job nests a new recursion at every
// join whose child another thread took: fib(32) on two threads reached ~170k nested frames and
// overflowed the stack. So helping is bounded by levels.
//
// Rule. Every queued job carries a level, kept in its queue node (level_queues.hpp; Job is left
// unchanged):
//
//     level(job) = L + 1,   L = the level of the job of this executor that the submitting
//                               thread is running (0 on a thread running none: outside threads,
//                               a worker's idle loop)
//
// A wait on a thread at level d takes only jobs of level > d, and runs a job at its own level.
// The idle loop of a worker is at level 0 and takes anything. Queue q holds the jobs of level
// q + 1 for q < kQueues - 1; the last queue catches every level >= kQueues (each entry keeps its
// level; a wait at level >= kQueues scans it for one deeper than itself). A taker pops the oldest
// job of the shallowest queue it may take from (the biggest piece of work, as a thief would).
//
//     level     1       2       3      ...     63     >= 64 (entries keep their level)
//            [FIFO]  [FIFO]  [FIFO]    ...   [FIFO]  [FIFO]
//                            ^-- a wait at level 2 takes from here on
//
// Bound. The jobs this executor runs nested on one thread's stack have strictly increasing
// levels (each was taken by a wait inside the previous one), so there are at most as many as
// the deepest level: for fib(n) started from outside n - 1 (a level-k job computes fib(m) with
// m <= n - k), for skynet its depth, for nqueens the board size. Within one job, code run inline
// (a try_take_back) stays at that job's level. The old rule nested once per stolen join.
//
// Progress. Call a wait tree-shaped when every job that counts its counter down descends from
// the waiting job (submitted by it, at level d + 1, or by such jobs, deeper). Fork-join (Task,
// TaskGroup), a graph run (runtime/src/replay.cpp: its jobs submit successors and park by
// returning, never by waiting) and TaskContext::run inside a task are tree-shaped. Claim: if
// every wait is tree-shaped, the threads inside the executor are never all stuck, where stuck
// means sitting in a wait whose counter is non-zero with no queued job it may take. Proof:
// suppose they are, and let W be the stuck wait of greatest level d. Its counter is non-zero,
// so some job counting it down is unfinished; that job, or an unfinished job that will submit
// it, is a descendant J of W's job that is queued or running (a job not yet submitted has a
// running submitter, and W's own job is blocked in W). If J is queued, its level is > d and W
// may take it. If J is running, it runs on a thread inside the executor (jobs run only in waits
// and idle loops, or inline in their own submitter) at level >= level(J) > d; that thread's
// innermost frame is then running code, or a wait of level > d: neither is a stuck wait of
// level <= d. Both contradict the assumption. Jobs are never stranded either: a job submitted
// at level L + 1 may be taken by every wait of its submitter's level-L job and by the frame that
// runs that job (level < L), so its submitter takes it at the latest when it next waits or
// finishes that job; an outside submission (level 1) is taken by idle workers and level-0
// waits, or by its submitter when it waits.
//
// Rescue. A wait that is not tree-shaped (a job waiting for a job that someone else submits
// after it, at a level it may not take) could leave every worker stuck with work queued. So a
// thread that finds nothing it may take checks, under the lock, whether every thread inside the
// executor is stuck (inside_ counts the threads in a wait or an idle loop, once per thread;
// stuck_ and stuck_list_ the stuck waits with their counter and level), every stuck counter is
// non-zero and no stuck wait has a job it may take; if so it takes the oldest job of the
// shallowest queue anyway and runs it at its own level + 1 (levels still increase along the
// stack). The check reads one instant's state (stuck waits set and clear their mark under the
// lock and run nothing while marked), so by the claim it never passes when every wait is
// tree-shaped: there the bound is exact. Elsewhere the rescue gives back the old rule's
// liveness (somebody helps with whatever is queued) with its unbounded nesting. When the check
// fails only because a stuck wait's mark is stale (it has a job it may take, or its counter
// reached zero), everybody is woken instead.
//
// try_take_back looks for the job among the newest kTakeBackWindow entries of the queue of the
// caller's level + 1 and removes it in place, so a take-back still works after another thread
// pushed to the same level. Removing any queued job under the lock is exactly-once safe.
//
// Cost (bench/README.md has numbers). Every operation is a lock round trip, as before. A wait
// deep in a recursion cannot help with shallower work, so it spins and then sleeps while only
// such work is queued: parallelism the old rule had and this one gives up for the bound. Deep
// graphs put most jobs in the catch-all queue (levels grow by one per submission along a path);
// idle workers and level-0 waits pop it in O(1), only a wait at level >= kQueues scans it
// (O(length) under the lock).
//
// Waking. submit() wakes one sleeper (fenced notify: the lock release is not a store-load
// barrier), but the one woken may be a wait too deep to take the job. So sleepers are counted
// by level (sleeping_), and a thread that finds nothing it may take while a job is queued that
// some sleeper may take (one asleep at a level below the shallowest queued job) wakes one more
// and does not go to sleep itself meanwhile: the wake-up travels until a thread that may take
// the job is up. A frame leaving the executor that leaves the rest all stuck wakes one of them
// to rescue. The sleeper's re-check (idle_loop.hpp work_visible()) is "a job I may take is
// queued, or the rescue may apply, or someone asleep may take a queued job", read from hints;
// the first two are written under the lock and every change making them true is followed by a
// fenced notify, so event_count.hpp's argument applies to them unchanged (the third is a hint,
// see Hazards).
//
// Related work: leapfrogging (Wagner & Calder, PPoPP'93) bounds a waiter's stack by letting it
// steal only from the thread that stole its child; levels are the coarser, queue-friendly
// relative: any deeper job, whoever spawned it.
//
// Hazards. A thread that waits here from inside another executor's job counts as an outside
// thread (level 0): nesting across executors is bounded per executor, not in total. A job that
// switches fibers (another executor's suspend) and continues on another thread restores its
// saved level on that thread; only the bound and the rescue's view can go wrong then, never
// exactly-once. The queues' node pool grows under the lock (an allocation on whichever thread
// submits, only when more jobs are queued at once than ever before) and never shrinks. The
// sleeper counts are relaxed hints raised after the sleeper's re-check: when a submit's wake-up
// is absorbed by one already in flight to a thread too deep for the job, and the thread that
// may take it is between its re-check and its count, it can sleep with the job queued until
// the next notify. Tree-shaped work does not depend on it (the job's submitter takes it); tasks
// that spin on each other, submitted below deeper waits, could stall there.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "event_count.hpp"
#include "level_queues.hpp"
#include "outside_seats.hpp"
#include "settee/scheduler/executor.hpp"
#include "settee/scheduler/scheduler.hpp"

namespace settee::scheduler::detail {

class CentralQueueExecutor final : public Executor {
public:
    /// Level queues, the last catching every deeper level.
    static constexpr std::uint32_t kQueues = LevelQueues::kQueues;
    /// How many of the newest entries of a level try_take_back looks through.
    static constexpr std::size_t kTakeBackWindow = 16;

    explicit CentralQueueExecutor(const Options& options);
    ~CentralQueueExecutor() override;

    void submit(Job& job) noexcept override;
    bool try_take_back(Job& job) noexcept override;
    void wait(const WaitCounter& counter) noexcept override;
    [[nodiscard]] unsigned concurrency() const noexcept override { return threads_count_; }
    [[nodiscard]] int current_worker() const noexcept override;
    /// Workers 1..threads-1 are slots 1..threads-1; outside threads inside wait() (or the
    /// destructor's drain) take one of the OutsideSeats: seat 0 is slot 0, seat j slot threads + j - 1.
    [[nodiscard]] unsigned worker_slots() const noexcept override { return threads_count_ + OutsideSeats::kSeats - 1; }
    [[nodiscard]] int current_worker_slot() const noexcept override;
    void notify_waiters() noexcept override { idle_.notify_all_after_fence(); }
    [[nodiscard]] std::vector<WorkerStats> worker_stats() const override;
    void reset_stats() noexcept override;
    [[nodiscard]] const char* name() const noexcept override { return "central"; }

private:
    using Entry = LevelQueues::Entry;

    /// One thread's wait loop (a wait() or a worker's idle loop), on that thread's stack.
    struct Frame {
        std::uint32_t level = 0;              ///< takes jobs of level > this
        const WaitCounter* counter = nullptr;  ///< null: an idle loop, never stuck
        bool registered = false;               ///< counted its thread in inside_ (under mutex_)
        bool stuck = false;                    ///< in stuck_list_ (under mutex_)
        Frame* prev = nullptr;                 ///< stuck_list_ links (under mutex_)
        Frame* next = nullptr;
    };

    [[nodiscard]] std::uint32_t level_here() const noexcept;
    // Under mutex_:
    [[nodiscard]] bool rescue_blocked() const noexcept;
    void set_stuck(Frame& f, bool stuck) noexcept;
    void publish() noexcept;
    // Hints, any thread, relaxed:
    [[nodiscard]] bool visible_for(std::uint32_t level) const noexcept;
    /// Some frame asleep may take the shallowest queued job.
    [[nodiscard]] bool capable_sleeper() const noexcept;

    /// Finds a job for `f` (or rescues); returns it with the level to run it at, or no job.
    Entry take(Frame& f, bool thread_counted) noexcept;
    void leave(Frame& f) noexcept;
    template <class Done>
    void run_until(Frame& f, bool thread_counted, Done done, unsigned worker) noexcept;
    void run_job(Entry e, bool counted) noexcept;
    void wait_seated(const WaitCounter& counter) noexcept;

    const Options options_;
    const unsigned threads_count_;

    std::mutex mutex_;
    // ---- under mutex_ ----
    LevelQueues queues_;
    unsigned inside_ = 0;  // threads inside a wait or an idle loop, each counted once
    unsigned stuck_ = 0;   // waits in stuck_list_
    Frame* stuck_list_ = nullptr;
    // ---- hints: written under mutex_ (relaxed), read without it ----
    std::atomic<std::uint64_t> nonempty_hint_{0};
    std::atomic<std::uint32_t> deep_max_hint_{0};
    std::atomic<bool> rescue_hint_{false};  // every thread inside is stuck and something is queued
    // ---- hint written by each sleeper for itself (relaxed) ----
    std::array<std::atomic<unsigned>, kQueues> sleeping_{};  // frames asleep, by min(level, kQueues - 1)

    EventCount idle_;
    std::atomic<bool> stop_{false};
    std::vector<std::thread> threads_;
    struct alignas(64) Counters {
        std::atomic<std::uint64_t> jobs{0}, parks{0}, idle_ns{0};
    };
    std::vector<Counters> stats_;
    OutsideSeats seats_;
};

/// Runs every job inline, in submit(). concurrency() == 1; wait() returns at once (the work is
/// done) and asserts if it is not.
/// Several threads may submit at once, each running its jobs itself: each holds one of the
/// OutsideSeats (its slot) while it does.
class SerialExecutor final : public Executor {
public:
    void submit(Job& job) noexcept override;
    void wait(const WaitCounter& counter) noexcept override;
    [[nodiscard]] unsigned concurrency() const noexcept override { return 1; }
    [[nodiscard]] int current_worker() const noexcept override { return 0; }
    [[nodiscard]] unsigned worker_slots() const noexcept override { return OutsideSeats::kSeats; }
    [[nodiscard]] int current_worker_slot() const noexcept override;
    void notify_waiters() noexcept override {}
    [[nodiscard]] const char* name() const noexcept override { return "serial"; }

private:
    OutsideSeats seats_;
};

}  // namespace settee::scheduler::detail
