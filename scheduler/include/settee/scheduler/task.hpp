// settee/scheduler/task.hpp — fork-join on any Executor without allocating per spawn.
//
// Design note
// -----------
// A Task<F> is a frame the spawner keeps (usually on its stack): the Job the executor queues, a
// completion counter, the callable, and a slot for its exception. fork() submits it; join()
// first asks the executor to hand it back untouched (try_take_back: on the work-stealing pool a
// pop of the caller's own deque) and, if that works, calls the callable inline — the common case
// costs a deque push, a deque pop and a direct call, no atomic RMW and no allocation. Only a task
// that another worker stole pays for the counter (one seq_cst RMW by the thief) and the wait.
//
// TaskGroup<F> runs many tasks of one callable type, spawned by one thread and waited on
// together. One Task per task made flat spawn slower on two workers than on one: the thief took
// nearly every task, so each task's frame crossed between the caches twice (the thief ran it,
// the spawner joined it) beside one deque push, one steal and one counter RMW per task. The
// group therefore hands the executor *ranges* of its tasks.
//
// Storage. Chunks of kChunk slots, kept across waits (a reused group allocates nothing in steady
// state). Slot i holds task i's callable and, beside it, the Range job of the range that starts
// at task i. The ranges alive at any moment are disjoint (below), so no two need the same
// Range. A range never crosses a chunk. Callable and Range share a slot (one cache line for a
// 16-byte callable): with the callables packed apart from the ranges, flat spawn measured 22
// against 16 ns per task on one worker and 19 against 15 on two, since a runner then touches
// two separate streams of cold lines. A unit prefetches its range's slots for writing before it
// splits: the splits store into most of them, and with symmetric fences each take-back's fence
// waits for those stores; without the prefetch, one worker measured 27 ns per task. wait()
// also prefetches the next batch it will take back while it runs one (see there).
//
// Submission. run() constructs the callable in its slot. When the not-yet-submitted tail holds
// `batch_` tasks, or reaches the end of its chunk, the tail is submitted as one Range (a batch),
// with one pending_.add(1). batch_ starts at 1 after every wait() and doubles per batch up to
// kMaxBatch, so the first task is visible to other threads at once and a loop of run() calls
// holds back at most kMaxBatch - 1 of its newest tasks; flush() and wait() submit those.
// kMaxBatch is 128: flat spawn of 10^6 tasks on two workers measured 15 ns per task with 64,
// 13-14 with 128 and 12-13 with 256 (one worker: 16 with each), and a larger cap holds back more.
// A batch's Range also links to the batch before it (`link`), read back only by the spawner:
// pieces start strictly inside a range, never at a batch's slot, so nobody else writes it.
//
// Running a range. Whoever the executor hands a Range to (or wait(), after taking a batch
// back) runs it as a *unit*. A unit splits its range lazily down to single tasks: while its
// current range [b, e) holds more than one task it submits the upper half [m, e) as a new Range
// (a piece, whose Range is the one of slot m) and goes on with [b, m); with one task left it
// runs that task, then takes its pieces back newest first (try_take_back) and treats each one it
// got back the same way. So before any task of a range starts, every later task of that range
// sits in a submitted piece, where an idle thread can take it: no submitted task waits behind
// another running task of the group. That is what the group guarantees: a task that has been
// submitted (run() followed by another kMaxBatch - 1 run() calls, flush() or wait()) and has
// not started can be run by any idle thread of the executor. With nobody stealing, a unit costs
// per task one push and one pop of the runner's own deque, as a Task did, and one counter
// update per range instead of one per task; a stolen batch or piece costs one steal for many
// tasks, and its thief signals completion once.
//
// Exactly once. Each task index lies in exactly one live range at any time: a batch covers the
// tail it was cut from; a split replaces [b, e) by the disjoint [b, m) and [m, e). A submitted
// Range is processed once: either the executor calls its fn once (the Job contract) or its
// submitter's try_take_back returned true, in which case the executor will not call fn. Ranges
// are disjoint, so the Range of slot m is reused only after the range starting at m is gone.
//
// No lost completion. A unit U sets U.outstanding to kBias before it submits its first piece.
// Each piece whose take-back fails (its fn was or will be called: stolen, or left in a deque
// under other work) becomes a unit of its own and, when complete, subtracts 1 from U; U counts
// those failures (`lost`) locally and, after its last take-back, subtracts kBias - lost. The
// subtractions sum to kBias, and before U's own one the count is at least kBias - lost > 0, so
// exactly one subtraction (the last in the counter's modification order) reads the value it
// subtracts: that thread completes U, after U's tasks and all its lost pieces' units are done,
// and propagates: to U's parent unit (subtract 1) or, for a batch, pending_.done(). By induction
// over the tree of units, pending_ receives one done() per batch, each after every task of the
// batch has run, and the add(1) before each batch's submit keeps it above zero until then. A
// piece taken back costs no RMW. A unit touches nothing after a subtraction that did not
// complete it: whoever completes the last unit may let wait() return and the group be freed.
//
// wait() flushes the tail, takes back its own batches newest first (they are the newest jobs of
// its deque once each inline run has resolved its pieces) and runs them inline as units, then
// waits on pending_ while helping. It resets the batching so the next round starts at batch 1.
//
// Exceptions: a throwing task's exception is recorded under a mutex with the task's index, only
// if it is the earliest so far; every other task still runs; wait() rethrows the earliest one
// (in run() order) after every task of the group has finished. Task<F> stores its exception in
// its frame and join() rethrows it.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <memory>
#include <mutex>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

#include "settee/scheduler/executor.hpp"
#include "settee/scheduler/wait_counter.hpp"

namespace settee::scheduler {

/// A forkable unit: construct, fork(), do other work, join(). Not copyable or movable while
/// forked. fork/join from the same thread; a joined Task may be forked again.
///
///   int a = 0;
///   Task t{exec, [&] { a = fib(n - 1); }};
///   t.fork();
///   int b = fib(n - 2);
///   t.join();                 // rethrows what the callable threw
///   return a + b;
template <class F>
class Task : private Job {
public:
    Task(Executor& exec, F f) : exec_(exec), pending_(exec), f_(std::move(f)) { fn = &run_stolen; }
    Task(const Task&) = delete;
    Task& operator=(const Task&) = delete;

    /// Makes the task available to other workers. Never blocks.
    void fork() noexcept {
        pending_.reset(1);  // nobody else can see the counter yet: no RMW on the fast path
        exec_.submit(*this);
    }

    /// Returns when the task has run: inline if nobody took it yet, else helping/suspending
    /// until the thief finishes. Rethrows the task's exception.
    void join() {
        if (exec_.try_take_back(*this)) {
            f_();
            return;
        }
        exec_.wait(pending_);
        if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
    }

private:
    // Runs on the worker that stole the task.
    static void run_stolen(Job& j) noexcept {
        auto& self = static_cast<Task&>(j);
        try {
            self.f_();
        } catch (...) {
            self.error_ = std::current_exception();
        }
        self.pending_.done();  // last access to *this: the joiner may return right after.
    }

    Executor& exec_;
    WaitCounter pending_;
    F f_;
    std::exception_ptr error_;
};

template <class F>
Task(Executor&, F) -> Task<F>;

/// Runs `a` and `b` potentially in parallel and returns when both are done (rayon::join).
template <class A, class B>
void fork_join(Executor& exec, A&& a, B&& b) {
    Task ta{exec, [&a] { a(); }};
    ta.fork();
    try {
        b();
    } catch (...) {
        ta.join();  // never leave a forked frame behind on the stack
        throw;
    }
    ta.join();
}

/// Many tasks of one callable type, spawned by one thread and waited on together. Storage is
/// kept across wait(), so a reused group does not allocate in steady state. Tasks are handed
/// to the executor in batches (see the design note): the first task of a round at once, then
/// batches of 2, 4, ... up to kMaxBatch tasks; flush() submits the rest early. A submitted task
/// that has not started can always be taken by an idle thread: tasks that wait for each other
/// (each spinning until all have started) complete when the executor has a thread for each.
///
///   TaskGroup<std::function<void()>> g{exec};   // or a lambda type via make_task_group
///   for (int i = 0; i < n; ++i) g.run([i] { work(i); });
///   g.wait();
template <class F>
class TaskGroup {
public:
    /// Largest batch run() submits: a thief takes up to this many tasks with one steal.
    static constexpr std::uint32_t kMaxBatch = 128;

    explicit TaskGroup(Executor& exec) : exec_(exec), pending_(exec) {}
    TaskGroup(const TaskGroup&) = delete;
    TaskGroup& operator=(const TaskGroup&) = delete;
    ~TaskGroup() {
        // Never free slots that might still run.
        try {
            wait();
        } catch (...) {
        }
        for (Chunk* c : chunks_) delete c;
    }

    /// Stores `f` and submits it, alone or with the tasks run() just before it. Only the thread
    /// that owns the group calls run(), flush() and wait().
    template <class G>
    void run(G&& f) {
        const std::size_t chunk = size_ / kChunk;
        if (chunk == chunks_.size()) {
            chunks_.reserve(chunk + 1);  // may throw: before the chunk exists, so nothing leaks
            chunks_.push_back(new Chunk(this, chunk * kChunk));
        }
        const auto offset = static_cast<std::uint32_t>(size_ % kChunk);
        ::new (static_cast<void*>(chunks_[chunk]->slots[offset].task)) F(std::forward<G>(f));
        ++size_;
        if (size_ - submitted_ >= batch_ || offset == kChunk - 1) flush();
    }

    /// Submits every task run() since the last submission, so other threads may take them now.
    void flush() noexcept {
        if (submitted_ == size_) return;
        Range& r = chunks_[submitted_ / kChunk]->slots[submitted_ % kChunk].range;
        r.link = last_batch_;  // for a batch: read back only by this thread, in wait()
        r.count = static_cast<std::uint16_t>(size_ - submitted_);  // <= kChunk: never crosses a chunk
        r.batch = true;
        r.job.fn = &run_range;  // (re)written here so that submit's read of it is forwarded
        last_batch_ = &r;
        pending_.add(1);  // relaxed inside add(): published to the runner by the submit below
        exec_.submit(r.job);
        submitted_ = size_;
        batch_ = std::min(batch_ * 2, kMaxBatch);
    }

    /// Returns when every task run() since the last wait() has finished, running the ones
    /// nobody took inline; then rethrows the first exception in run() order, if any.
    void wait() {
        flush();
        // Newest first: each batch is then the newest job this thread submitted, since the inline
        // run of the one before resolved all its pieces (taken back or lost to a thief). The first
        // failure means a thief has it (or the executor does not hand jobs back): stop there.
        for (Range* r = std::exchange(last_batch_, nullptr); r != nullptr;) {
            Range* const older = r->link;
            if (!exec_.try_take_back(r->job)) break;
            // The next batch's slots are as cold as this one's: asking for them now overlaps
            // their misses with this batch's run (count: written by this thread in flush()).
            if (older != nullptr) prefetch_for_write(&slot_of(*older), older->count);
            run_unit(*r);
            r = older;
        }
        exec_.wait(pending_);
        size_ = 0;
        submitted_ = 0;
        batch_ = 1;
        std::exception_ptr first;
        {
            // Every task's writes, the record included, happen before pending_ reached zero
            // (the unit completion chain below); the lock is for form, it is never contended.
            std::lock_guard<std::mutex> lock(error_mutex_);
            first = std::exchange(error_, nullptr);
        }
        if (first) std::rethrow_exception(first);
    }

    /// Tasks run() since the last wait().
    [[nodiscard]] std::size_t pending() const noexcept { return size_; }

private:
    static constexpr std::uint32_t kChunk = 256;
    // Larger than the number of pieces one unit can submit (< kChunk).
    static constexpr std::int32_t kBias = std::int32_t{1} << 30;

    /// The job of the range that starts at one slot: a batch or a piece split off a running
    /// unit. Standard layout with the Job first, so the Job the executor hands back converts to
    /// its Range, and a Range to its Slot. group and index are fixed when the chunk is made.
    struct Range {
        Job job;
        TaskGroup* group = nullptr;
        Range* link = nullptr;  // piece: the unit that submitted it; batch: the batch before it
        std::size_t index = 0;  // run() index of the slot's task, for the error record
        std::atomic<std::int32_t> outstanding{0};  // while this range runs as a unit
        std::uint16_t count = 0;                    // tasks in the range, from this slot on
        bool batch = false;                         // submitted by flush(), completes pending_
    };

    /// One task: its range job and its callable side by side, so that running a range touches
    /// one run of memory (a slot is one cache line for a 16-byte callable).
    struct Slot {
        Range range;
        alignas(F) unsigned char task[sizeof(F)];
    };

    struct alignas(64) Chunk {
        Chunk(TaskGroup* g, std::size_t first_index) {
            for (std::uint32_t i = 0; i < kChunk; ++i) {
                slots[i].range.group = g;
                slots[i].range.index = first_index + i;
            }
        }
        Slot slots[kChunk];
    };

    static_assert(std::is_standard_layout_v<Range> && std::is_standard_layout_v<Slot>,
                  "Job -> Range -> Slot conversions need the first member at offset 0");

    static Slot& slot_of(Range& r) noexcept { return *reinterpret_cast<Slot*>(&r); }
    static F& task_of(Slot& s) noexcept { return *std::launder(reinterpret_cast<F*>(s.task)); }

    static void run_range(Job& j) noexcept {
        auto& r = *reinterpret_cast<Range*>(&j);
        r.group->run_unit(r);
    }

    void run_unit(Range& unit) noexcept {
        // relaxed: pieces reach this counter only through the submits below, which happen after
        // this store; their subtractions therefore follow it in the counter's modification order.
        unit.outstanding.store(kBias, std::memory_order_relaxed);
        std::int32_t lost = 0;
        Slot* const first = &slot_of(unit);
        prefetch_for_write(first, unit.count);
        process(unit, first, unit.count, lost);
        complete(&unit, kBias - lost);
    }

    // The splits below write the Range of most slots of the range and, on the work-stealing
    // pool with symmetric fences, each take-back's fence waits for those stores: with the slots
    // cold (a long loop of run() before wait() evicts them) every split paid a cache miss in
    // turn. Asking for all lines of the range at once lets the misses overlap.
    static void prefetch_for_write(Slot* first, std::uint32_t n) noexcept {
#if defined(__GNUC__) || defined(__clang__)
        const char* p = reinterpret_cast<const char*>(first);
        const char* const end = reinterpret_cast<const char*>(first + n);
        for (; p < end; p += 64) __builtin_prefetch(p, 1, 3);
#else
        (void)first;
        (void)n;
#endif
    }

    // Runs the n tasks from `first` on (slots of unit's chunk), splitting as the design note says.
    void process(Range& unit, Slot* first, std::uint32_t n, std::int32_t& lost) noexcept {
        if (n == 1) {
            invoke(*first);
            return;
        }
        const std::uint32_t lower = n - n / 2;
        Range& piece = first[lower].range;
        piece.link = &unit;
        piece.count = static_cast<std::uint16_t>(n - lower);
        piece.batch = false;
        piece.job.fn = &run_range;
        exec_.submit(piece.job);  // publishes the fields above and the piece's callables
        process(unit, first, lower, lost);
        if (exec_.try_take_back(piece.job))
            process(unit, first + lower, n - lower, lost);
        else
            ++lost;  // its fn runs it as a unit of its own, which will subtract 1 from ours
    }

    void invoke(Slot& s) noexcept {
        F& f = task_of(s);
        try {
            f();
        } catch (...) {
            record_error(s.range.index, std::current_exception());
        }
        f.~F();  // the runner ends the task's life, so wait() never touches its slot again
    }

    void record_error(std::size_t index, std::exception_ptr e) noexcept {
        std::lock_guard<std::mutex> lock(error_mutex_);
        if (!error_ || index < error_index_) {
            error_ = std::move(e);
            error_index_ = index;
        }
    }

    // Subtracts `amount` from u's count; if that completes u, completes its parent (or the batch).
    static void complete(Range* u, std::int32_t amount) noexcept {
        for (;;) {
            // Read before the subtraction: once it is done, another thread may complete u's
            // parent and the group may be freed.
            const bool batch = u->batch;
            Range* const parent = u->link;
            TaskGroup* const group = u->group;
            // acq_rel: the release publishes this unit's (or piece's) tasks to whichever
            // thread completes u; the acquire lets that thread, which reads the value every
            // earlier subtraction left, carry all of them on to the parent and finally to
            // pending_.done(), a seq_cst RMW that wait()'s acquire reads.
            if (u->outstanding.fetch_sub(amount, std::memory_order_acq_rel) != amount) return;
            if (batch) {
                group->pending_.done();  // last access to the group by this thread
                return;
            }
            u = parent;
            amount = 1;
        }
    }

    Executor& exec_;
    WaitCounter pending_;  // one per batch submitted and not yet complete
    std::vector<Chunk*> chunks_;
    std::size_t size_ = 0;       // tasks run() since the last wait()
    std::size_t submitted_ = 0;  // tasks [0, submitted_) are in submitted batches
    std::uint32_t batch_ = 1;    // size of the next batch
    Range* last_batch_ = nullptr;
    std::mutex error_mutex_;
    std::exception_ptr error_;  // earliest exception so far, of the task at error_index_
    std::size_t error_index_ = 0;
};

}  // namespace settee::scheduler
