// scheduler/src/work_stealing_pool.hpp — the default executor: one Chase-Lev deque per worker.
//
// Design note
// -----------
// Slots. The pool has `threads` slots. Slots 1..threads-1 belong to background worker threads;
// slot 0 belongs to whichever outside thread is inside wait() (claimed with a CAS, one at a
// time, as oneTBB reserves a slot for the thread that waits). A slot holds the Chase-Lev deque
// its owner pushes to, a mailbox for affinity hints (submit_to), statistics and the victim
// order. When an outside thread leaves wait(), jobs left in slot 0's deque stay stealable.
// attach() holds slot 0 for a whole scope (the thread is a worker until detach()); meanwhile
// other outside threads that wait sleep until their counter reaches zero, run by the workers.
//
// Where a job goes.
//   submit() on a thread that owns a slot  -> its own deque (push, no RMW), wake hint
//   submit() from anywhere else            -> the injection queue (mutex), full notify
//   submit_to(job, w) for another worker   -> w's mailbox (mutex), full notify
//
// Where a worker looks, in order: own deque (LIFO), own mailbox, injection queue, then steals
// FIFO from the other slots — random start (ws-random) or nearest first by hwloc distance,
// random start within each distance class (ws-locality) — then other workers' mailboxes.
//
// Waiting is help-first: wait(counter) runs jobs until the counter is zero, spins for spin_us
// when there is nothing to run, then sleeps on the event count idle_ (idle_loop.hpp is the loop;
// event_count.hpp has the protocol and the argument why no wake-up is lost). Background
// workers run the same loop with "stop requested and nothing left" as the exit condition.
// The protocol requires that whoever takes a signal can run what it announces, so outside
// threads waiting for slot 0 sleep on a second event count (slot0_waiters_, notified when slot
// 0 is released and by notify_waiters()), and resume jobs, which the slot-0 thread cannot run
// (it is not on a fiber), wake every sleeper of idle_.
//
// Fibers (fiber_context.hpp): each background worker runs its loop on a fiber. suspend() saves
// the calling job's fiber, continues the worker on an idle fiber, and registers a resume job on
// the counter *after* the save (the switch hook), so the resume cannot race the save. The
// resume job, run by any worker, switches that worker to the suspended fiber and parks the
// worker's current fiber: in the idle list if it was at the top of its loop (holding no job
// frames), else as a resume job of its own (it holds a job that is still running). Code that
// runs after a switch re-reads the current slot: a fiber can wake up on another thread.
//
// Shutdown: the destructor sets stop_, wakes everyone and joins; workers leave only when they
// find nothing to run, so work submitted before destruction completes (the last worker to
// leave has seen everything the others produced). Then the destructing thread runs whatever is
// left (a pool with threads == 1 has no background worker, hence no fibers to resume).
//
// Hazards: a worker pushing onto its own deque notifies without a fence; that is sound only
// because idle_ is built with barrier_on_sleep when the platform has a process barrier (else the
// hint fences), see event_count.hpp. TLS addresses are not cached across fiber switches
// (current_slot() is an opaque call).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "event_count.hpp"
#include "settee/scheduler/chase_lev_deque.hpp"
#include "settee/scheduler/executor.hpp"
#include "settee/scheduler/scheduler.hpp"
#include "topology.hpp"

namespace settee::scheduler::detail {

class FiberContext;

/// A locked intrusive FIFO of jobs with a lock-free emptiness hint.
class JobQueue {
public:
    void push(Job& job) noexcept;
    Job* pop() noexcept;
    /// relaxed: a hint for idle scans; the mutex orders the real accesses.
    [[nodiscard]] bool empty_hint() const noexcept { return size_.load(std::memory_order_relaxed) == 0; }

private:
    std::mutex mutex_;
    Job* head_ = nullptr;
    Job* tail_ = nullptr;
    std::atomic<std::size_t> size_{0};
};

class WorkStealingPool final : public Executor {
public:
    WorkStealingPool(const Options& options, bool locality);
    ~WorkStealingPool() override;

    // noinline: these read the thread-local slot directly, which is only safe in a function
    // that never switches fibers; never let them be inlined into one that does.
    [[gnu::noinline]] void submit(Job& job) noexcept override;
    void submit_to(Job& job, unsigned worker) noexcept override;
    [[gnu::noinline]] bool try_take_back(Job& job) noexcept override;
    void wait(const WaitCounter& counter) noexcept override;
    void suspend(WaitCounter& counter) noexcept override;
    bool attach() noexcept override;
    void detach() noexcept override;
    [[nodiscard]] unsigned concurrency() const noexcept override;
    [[nodiscard]] int current_worker() const noexcept override;
    void notify_waiters() noexcept override;
    [[nodiscard]] std::vector<WorkerStats> worker_stats() const override;
    void reset_stats() noexcept override;
    [[nodiscard]] const char* name() const noexcept override;

    struct Slot;
    struct Fiber;

private:
    template <class Done>
    void run_until(Done done) noexcept;
    [[gnu::noinline]] void submit_shared(Job& job) noexcept;
    void release_caller_slot() noexcept;
    [[gnu::noinline]] static void put_back(Slot& s, Job* job) noexcept;
    Job* find_work(Slot& s) noexcept;
    Job* steal(Slot& s) noexcept;
    bool work_visible(const Slot& s) const noexcept;
    void worker_main(unsigned index);
    void fiber_loop();
    static void fiber_entry(void* pool);
    static void resume_fiber(Job& job) noexcept;
    Fiber* make_fiber();

    const Options options_;
    const bool locality_;
    Topology topology_;
    std::vector<std::unique_ptr<Slot>> slots_;
    std::vector<std::thread> threads_;
    JobQueue injection_;        // jobs submitted from outside the pool
    JobQueue injection_ready_;  // resume jobs of suspended fibers (background workers only)
    EventCount idle_;
    std::atomic<bool> stop_{false};
    /// Background workers through their start-up (pinning, first fiber); the constructor waits
    /// for all of them.
    std::atomic<unsigned> started_{0};
    std::atomic<bool> caller_slot_busy_{false};
    EventCount slot0_waiters_;  // outside threads waiting for slot 0 (or their counter)
    bool fibers_ = false;

    std::mutex fibers_mutex_;                    // guards all_fibers_ (creation, shutdown)
    std::vector<std::unique_ptr<Fiber>> all_fibers_;
};

}  // namespace settee::scheduler::detail
