// settee/scheduler/executor.hpp — the seam between whatever emits work and whatever runs it.
//
// The runtime, the fork-join helpers and embedders talk to executors only through this class:
// submit a job, wait on a counter while helping, know how many workers there are. settee ships
// four implementations (make_executor in scheduler.hpp); an embedder can provide their own.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "settee/scheduler/job.hpp"

namespace settee::scheduler {

class WaitCounter;

/// Per-worker counters, for tracing and benchmarks. Read them while the executor is quiet.
struct WorkerStats {
    std::uint64_t jobs = 0;            ///< jobs run by this worker
    std::uint64_t steals = 0;          ///< successful steals from another worker's deque
    std::uint64_t steal_attempts = 0;  ///< steal attempts, successful or not
    std::uint64_t parks = 0;           ///< times this worker went to sleep
    std::uint64_t idle_ns = 0;         ///< time spent sleeping
};

/// Abstract executor. All members are thread-safe unless stated otherwise.
class Executor {
public:
    virtual ~Executor() = default;

    /// Enqueues `job`; returns without running it (except the serial executor, which runs it
    /// inline). Callable from any thread, including from inside a running job. Never blocks and
    /// never allocates on a worker thread. Everything the submitting thread wrote before
    /// submit() happens-before `job` starts, whichever thread runs it (the queues publish the job
    /// with release and take it with acquire, or through a lock): fields of a job set before it
    /// is submitted need no synchronisation of their own. The same holds for submit_to().
    virtual void submit(Job& job) noexcept = 0;

    /// Like submit(), but hints that `worker` (in [0, concurrency())) should run it: the worker
    /// that ran it last time, for cache affinity. Other workers may still take it when idle.
    virtual void submit_to(Job& job, unsigned worker) noexcept {
        (void)worker;
        submit(job);
    }

    /// If `job` is the calling thread's most recently submitted job and nobody has started it,
    /// removes it from the queue and returns true: the caller then runs it inline (work-first
    /// fork-join, no synchronisation). Otherwise returns false and changes nothing.
    virtual bool try_take_back(Job& job) noexcept {
        (void)job;
        return false;
    }

    /// Returns when `counter` reaches zero, running other jobs meanwhile (help-first). Callable
    /// from any thread; sleeps (no CPU) when there is nothing to help with.
    virtual void wait(const WaitCounter& counter) noexcept = 0;

    /// Waits for `counter` without blocking the worker thread: on a fiber-enabled pool worker the
    /// calling job's fiber is suspended and the worker runs other jobs; the fiber is resumed
    /// (possibly on another worker) once the counter is zero. Elsewhere it is wait().
    virtual void suspend(WaitCounter& counter) noexcept;

    /// Makes the calling thread, which must not be one of this executor's workers, work as one
    /// of them until detach(): its submit() goes to a queue of its own that the workers steal
    /// from (no shared lock, no wake-up system call while workers are awake), and its wait()
    /// helps, spinning briefly before it sleeps. For a thread that steps an engine and hands
    /// work over many times per frame (oneTBB's task_arena::execute, Taskflow's corun).
    /// Returns false, changing nothing, when the executor cannot (the default; the pool when
    /// another thread is attached or waiting from outside, or the caller already runs on a
    /// pool). Pair a true return with detach() on the same thread; prefer ScopedAttach.
    virtual bool attach() noexcept { return false; }

    /// Ends attach() on the attached thread. Jobs it submitted and nobody ran yet stay queued
    /// and runnable by the workers. Detach before destroying the executor.
    virtual void detach() noexcept {}

    /// Number of threads that run jobs (workers; the serial executor reports 1).
    [[nodiscard]] virtual unsigned concurrency() const noexcept = 0;

    /// Index of the calling thread among this executor's workers, or -1 for other threads.
    [[nodiscard]] virtual int current_worker() const noexcept = 0;

    /// Number of slot indices current_worker_slot() can return; constant for the executor's life.
    /// Size per-thread scratch with it.
    [[nodiscard]] virtual unsigned worker_slots() const noexcept { return concurrency(); }

    /// The calling thread's slot, in [0, worker_slots()), while it runs a job of this executor:
    /// no other thread running a job of this executor at the same moment has the same one.
    /// Threads outside the pool that run jobs (in wait(), attached, the serial executor's
    /// submitters) hold one too. -1 on a thread that is not running one of its jobs. A job that
    /// suspends may continue on another thread, with another slot: read it again afterwards.
    /// The default, current_worker(), is right for an executor on which only threads with
    /// distinct worker indices run jobs. The work-stealing pool is one: an outside thread runs
    /// jobs only while it holds slot 0 (in wait() or attached), which no background worker has.
    [[nodiscard]] virtual int current_worker_slot() const noexcept { return current_worker(); }

    /// Wakes threads sleeping in wait(); called by WaitCounter::done() on reaching zero. Cheap
    /// (one load) when nobody sleeps.
    virtual void notify_waiters() noexcept = 0;

    /// Per-worker statistics since construction or the last reset_stats(); empty if unsupported.
    [[nodiscard]] virtual std::vector<WorkerStats> worker_stats() const { return {}; }
    virtual void reset_stats() noexcept {}

    /// Human-readable name of the strategy ("ws-random", "central", ...).
    [[nodiscard]] virtual const char* name() const noexcept = 0;
};

}  // namespace settee::scheduler
