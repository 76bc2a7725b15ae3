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
// Where a worker looks, in order: own deque (LIFO), own mailbox, injection queue, then takes
// from the other slots' deques — random start (ws-random) or nearest first by hwloc distance,
// random start within each distance class (ws-locality) — then other workers' mailboxes.
//
// Taking from another deque: a batch asked of its owner when the deque holds kBatchFrom jobs or
// more, else a single steal (FIFO). One steal costs a process barrier with the asymmetric fences
// (~7 us across the two vCPUs here, and an interrupt on the victim's CPU), and with either
// policy a transfer of the owner's bottom_ line, which its next push must then take back; N
// tiny tasks spawned by one thread cannot pay that one by one (a second worker made flat
// spawn 2-4x slower per task). A thief must not take k > 1 with one CAS on top
// (chase_lev_deque.hpp, "Batches leave through the owner"), so it asks the owner, which is
// normally in its push/pop loop and can reserve the oldest jobs with one CAS of its own:
//
//   thief T (in steal(), nothing else to run)        owner V (pushing and popping)
//   -----------------------------------------        -----------------------------
//   V holds >= kBatchFrom, V.request == 0
//   CAS V.request 0 -> T+1 (release)                 next push: the poke sends it down the
//   poke V's deque (release)                           deque's cold path, whose hook calls
//   spin on T.answer.count (acquire),                  answer_request(); and every scan of
//     at most kAnswerWaitNs                            the pool loop (find_work) loads
//                                                      V.request (relaxed). answer_request():
//                                                    from = exchange(V.request, 0) (acquire)
//                                                      0: withdrawn, nothing to do
//                                                    T.answer.batch = reserve_oldest(kBatchMax)
//                                                      (min(kBatchMax, n/2) oldest, one CAS on
//                                                      top, nothing copied; may be empty)
//                                                    T.answer.count += 1 (release)
//   count changed: take() copies the batch out of V's buffer; run the newest, push the others
//     onto T's own deque (others take them from there; T's pops cost no RMW), notify_hint()
//   no answer in time: CAS V.request T+1 -> 0 (withdraw). Success: nobody answers this
//     request; single steals (and no requests to V for kSilentBackoffNs). Failure: V took it,
//     its answer is two straight-line steps away: wait for it (yielding).
//
// The owner's hot paths pay nothing for this: the poke turns the push fast path's existing
// bound check into a miss (chase_lev_deque.hpp, "Poking the owner"), so submit() tests no flag
// (an explicit test of the word on every push and pop cost fib, skynet and nqueens 6%), and
// try_take_back() does not look at all: an owner that only joins answers at its next push or
// scan, else the thief times out.
// Orderings. The request word only arbitrates: exchange and withdrawal are RMWs on one word, so
// exactly one of them reads T+1 and clears it (modification order). The post is a release and
// the exchange an acquire so that T's reads of its previous answer happen before the next owner
// writes T.answer.batch (the answer slot is reused; without it, a write-after-read race). The
// count's release increment / acquire load carries the batch and the jobs it names (V pushed
// them: V's writes happen before its increment). The withdrawal is relaxed: it publishes
// nothing. The hint loads are relaxed: a stale one only delays an answer or skips a batch. The poke
// is a release store after the post, read by the owner's acquire exchange in push_full(), so a
// hook that runs because of it sees the posted word (a poke seen without it would only delay).
// Exactly once: a job leaves V's deque once (the deque's argument: V's pop, a single steal, or
// one reservation), and a reservation is written into the answer of the one thief whose T+1
// the exchange read; that thief is waiting at that moment (it leaves request_batch() only after
// an answer or a successful withdrawal, and its withdrawal cannot succeed once the exchange read
// T+1) and takes it right away. No lost job: a reserved batch is always held by an awake thief
// that is about to push it; no lost wake-up: a thread never sleeps with a request out (it spins,
// bounded), an owner never needs waking to answer (if it sleeps, the thief times out), and the
// pushes of a taken batch notify like any push onto a worker's own deque (a worker that went to
// sleep while the batch was in transit is signalled by them). Progress when V never answers
// (one long job, or slot 0 left by its thread): T withdraws after kAnswerWaitNs and steals
// singly as before. The one unbounded wait is after a failed withdrawal, while V runs the two
// steps between its exchange and its increment. Two threads asking each other do not deadlock:
// neither answers while it waits, and a thief's own deque is empty (it looks elsewhere only
// then), so nobody asks it. A request crosses no slot-0 hand-over: the thread on slot 0 leaves
// steal() only when its request is settled. Fork-join deques rarely reach kBatchFrom, so
// fib/skynet keep single steals of their oldest (largest) job. Statistics: a batch of k counts
// k steals; a request counts one steal attempt.
// Known limit: with one job per task, flat spawn on two workers stayed slower per task than on
// one (40 against 14 ns with symmetric fences, from 67 before batches): the thief kept up with
// the spawner and took nearly every job, so each task's frame crossed between the two caches
// twice (the thief ran it, the spawner joined it). TaskGroup now submits ranges of up to 128
// tasks that split themselves (task.hpp), so most steals here take a range, not a task: two
// workers 13.6 against one worker's 15.3 ns (ws-locality 11.4 against 15.8; asymmetric fences
// 9.2 against 11.2). What is left: the one-worker time is 8-12% above its old one, since every
// task still costs its runner a push and a pop of a piece (bench/README.md, `spawn`, has the
// command and the load).
// The hand-over adds no sleep/wake handshake (nobody sleeps inside it), so the event-count
// model (tests/scheduler/event_count_model_test.cpp) is unchanged; the request/answer
// arbitration itself is explored exhaustively in tests/scheduler/batch_handover_model_test.cpp.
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
    [[gnu::noinline, gnu::cold]] void answer_request(Slot& s) noexcept;
    Job* request_batch(Slot& s, Slot& victim) noexcept;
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
    /// for all of them. A futex word waited on with parking.hpp, not std::atomic::wait: the
    /// mingw-w64 libstdc++ (GCC 12) implements that wait with a condition variable that can miss
    /// a notify_all, which hung the Windows build's pool constructor beside a CPU hog.
    std::atomic<std::uint32_t> started_{0};
    std::atomic<bool> caller_slot_busy_{false};
    EventCount slot0_waiters_;  // outside threads waiting for slot 0 (or their counter)
    bool fibers_ = false;

    std::mutex fibers_mutex_;                    // guards all_fibers_ (creation, shutdown)
    std::vector<std::unique_ptr<Fiber>> all_fibers_;
};

}  // namespace settee::scheduler::detail
