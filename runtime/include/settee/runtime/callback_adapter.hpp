// settee/runtime/callback_adapter.hpp — run an engine whose task seam is a pair of callbacks on
// a settee Executor, in both shapes engines use.
//
// Design note
// -----------
// Some engines (Box2D v3 is the model) parallelise by calling two user callbacks. They come in
// two shapes:
//
//   ranges (Box2D v3.0, v3.1): the executor splits the range          -> CallbackAdapter
//     void* enqueue(void fn(int begin, int end, uint32_t worker, void* task_context),
//                   int item_count, int min_range, void* task_context, void* user_context);
//   opaque tasks (Box2D v3.2 on): the engine split the work already   -> TaskCallbackAdapter
//     void* enqueue(void fn(void* task_context), void* task_context, void* user_context);
//   both:
//     void  finish(void* handle, void* user_context);
//
// enqueue starts the work and returns a handle; finish(handle) returns when all of it has run,
// helping meanwhile. The two classes live in one header because they are one seam: the same
// record pool, the same thread contract and the same concurrency guarantee below.
//
// Records. Each enqueue takes a record from a free list: a WaitCounter plus the jobs it submits
// (ranges: up to `max_chunks` chunk jobs; tasks: one job). The record is the handle; finish()
// is Executor::wait on its counter (the executor helps while it waits) and puts it back on the
// free list. Each job calls WaitCounter::done() as its last access to the record, so finish()
// may recycle it the moment it sees zero. When every record is in use, enqueue allocates another
// one (on the engine's thread): it neither runs the work inline (which could deadlock an engine
// whose tasks wait for each other, see below) nor blocks (records come back only through
// finish(), which this same thread has not called yet). The pool never shrinks, so once it has
// grown to the engine's largest number of handles in flight, a step allocates nothing; size it
// up front with `initial_records`. The free list is touched only by the engine's thread.
//
// Concurrency guarantee. The adapter never runs a chunk or a task inside enqueue(): every one is
// handed to Executor::submit, whatever its size (a one-item range, a single chunk, an opaque
// task). Up to exec.concurrency() of them then run at the same time: settee's pools start
// `threads - 1` background workers, and the thread inside finish() runs queued jobs too (it
// helps; on the work-stealing pool through slot 0, which one outside thread holds at a time, so
// a second outside thread stepping another engine on the same pool meanwhile only sleeps in its
// finish()). An engine whose tasks spin until another task has started or advanced (a solver task
// waiting for its siblings) is therefore served as long as
//   * a group of tasks that must run at the same time has at most exec.concurrency() members
//     (concurrency() on the adapters), and
//   * the engine's thread gets to finish() instead of spinning itself (it is the last slot), and
//   * no task waits for work the engine enqueues only after that finish() returns (a helping
//     finish() may pick up any queued task, as every helping job system does).
//
// The inline cases that remain, and why they are safe:
//   * The serial executor runs every job inside submit(), hence inside enqueue(). It has one
//     thread, so running the work there is all it can do; an engine whose tasks wait for each
//     other cannot run on it at all (it needs two threads), and one that does not is correct.
//   * With a one-thread pool (make_executor with threads = 1) nothing runs until the engine
//     calls finish(); then the calling thread runs the queued tasks one after another (never
//     inside enqueue). concurrency() is 1: a group of two tasks that spin on each other can
//     never make progress there, so tell such an engine it has one worker.
//   * enqueue with item_count <= 0 does nothing and returns nullptr (Box2D: no finish call).
// Nothing else runs inline; in particular a full record pool grows instead.
//
// The guarantee rests on the executor waking a sleeping worker for every job it is handed while
// one sleeps. settee's executors do (scheduler/src/event_count.hpp): a thread outside the pool
// submits through the fenced notify; a thread that owns a slot (a pool worker stepping the
// engine from inside a job, or a stepping thread attached with scheduler::ScopedAttach) pushes
// onto its own deque with the fence-free wake hint, and the hint cannot miss a sleeper either, because a worker issues a
// process-wide barrier (or the hint fences) before it sleeps. An embedder's own Executor must
// wake the same way for spinning engines to work on it. tests/runtime/
// callback_adapter_spin_test.cpp runs such engines from an outside thread, from a pool job and
// from an attached thread.
//
// Threads. The engine calls enqueue and finish from one thread at a time (the thread stepping
// it), never from inside one of its own tasks; chunks and tasks run on any executor thread.
// Worker indices passed to range callbacks are in [0, worker_count()): the executor's workers
// (current_worker()), then one slot, concurrency(), for a thread outside the pool helping in
// finish(). Indices are unique among the chunks running at one time as long as at most one
// thread outside the pool waits on the executor at a time (the work-stealing pool lets only one
// outside thread help at a time anyway; the central queue lets several).
//
//   settee::runtime::CallbackAdapter adapter{exec};          // ranges (Box2D v3.0, v3.1)
//   def.workerCount = static_cast<int>(adapter.worker_count());
//   def.enqueueTask = &settee::runtime::CallbackAdapter::enqueue_callback;
//   def.finishTask = &settee::runtime::CallbackAdapter::finish_callback;
//   def.userTaskContext = &adapter;
//
//   settee::runtime::TaskCallbackAdapter tasks{exec};        // opaque tasks (Box2D v3.2)
//   def.workerCount = static_cast<int>(tasks.concurrency());
//   def.enqueueTask = &settee::runtime::TaskCallbackAdapter::enqueue_callback;
//   def.finishTask = &settee::runtime::TaskCallbackAdapter::finish_callback;
//   def.userTaskContext = &tasks;
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "settee/scheduler/executor.hpp"
#include "settee/scheduler/job.hpp"
#include "settee/scheduler/wait_counter.hpp"

namespace settee::runtime {

namespace detail {

/// The records behind the handles an adapter gives out: a free list that grows on demand and
/// never shrinks. Used by the engine's thread only (not thread-safe).
template <class Record>
class CallbackRecords {
public:
    /// A free record, allocating one when none is free. Allocation failure terminates (callers
    /// are noexcept): running the work inline instead could deadlock the engine.
    template <class Make>
    Record* acquire(Make&& make) noexcept {
        if (free_ == nullptr) {
            all_.push_back(make());
            return all_.back().get();
        }
        Record* r = free_;
        free_ = r->next_free;
        return r;
    }

    /// Puts a record whose work has all finished back on the free list.
    void release(Record* r) noexcept {
        r->next_free = free_;
        free_ = r;
    }

    /// Allocates n free records up front.
    template <class Make>
    void reserve(std::size_t n, Make&& make) {
        all_.reserve(n);
        for (std::size_t i = 0; i < n; ++i) {
            all_.push_back(make());
            release(all_.back().get());
        }
    }

    /// Records allocated so far (free or in flight).
    [[nodiscard]] std::size_t size() const noexcept { return all_.size(); }

private:
    std::vector<std::unique_ptr<Record>> all_;
    Record* free_ = nullptr;
};

/// Worker index for callbacks: the executor's worker, or concurrency() for any other thread.
[[nodiscard]] inline std::uint32_t callback_worker_index(const scheduler::Executor& exec) noexcept {
    const int w = exec.current_worker();
    return w < 0 ? exec.concurrency() : static_cast<std::uint32_t>(w);
}

}  // namespace detail

/// Adapts a range-shaped enqueue/finish callback pair (Box2D v3.0, v3.1) to an Executor: each
/// enqueue is split into chunks, each chunk a job. Not copyable; outlives the engine's use of it.
///
///   settee::runtime::CallbackAdapter adapter{exec};
///   void* h = adapter.enqueue(&integrate, body_count, 64, &step);   // as the engine would
///   adapter.finish(h);
class CallbackAdapter {
public:
    /// The engine's range callback: items [begin, end) on worker `worker`.
    using TaskFn = void (*)(int begin, int end, std::uint32_t worker, void* task_context);

    /// Allocates `initial_records` records up front (more when that many handles are in flight);
    /// each range is split into at most `max_chunks` jobs (0: the executor's concurrency).
    explicit CallbackAdapter(scheduler::Executor& exec, std::size_t initial_records = 64, unsigned max_chunks = 0)
        : exec_(exec), max_chunks_(max_chunks ? max_chunks : exec.concurrency()) {
        records_.reserve(initial_records, [this] { return make_record(); });
    }
    CallbackAdapter(const CallbackAdapter&) = delete;
    CallbackAdapter& operator=(const CallbackAdapter&) = delete;

    /// Worker indices fn may see: [0, concurrency()] (the workers, then an outside thread).
    [[nodiscard]] unsigned worker_count() const noexcept { return exec_.concurrency() + 1; }

    /// How many chunks can run at the same time (the thread inside finish() counted).
    [[nodiscard]] unsigned concurrency() const noexcept { return exec_.concurrency(); }

    /// Records allocated so far; grows when more handles are in flight than were reserved.
    [[nodiscard]] std::size_t records() const noexcept { return records_.size(); }

    /// Submits fn over [0, item_count) as chunks of at least min_range items (at most max_chunks
    /// of them, at least one) and returns the handle for finish(); nullptr only when item_count
    /// <= 0. Never runs a chunk itself (the serial executor's submit does). Engine thread only;
    /// allocates only when every record is in flight.
    void* enqueue(TaskFn fn, int item_count, int min_range, void* task_context) noexcept {
        if (item_count <= 0) return nullptr;
        if (min_range < 1) min_range = 1;
        const int chunks =
            static_cast<int>(std::max<long long>(1, std::min<long long>(max_chunks_, item_count / min_range)));
        Record* r = records_.acquire([this] { return make_record(); });
        r->counter.reset(chunks);
        const int base = item_count / chunks, extra = item_count % chunks;
        int begin = 0;
        for (int c = 0; c < chunks; ++c) {
            Chunk& ch = r->chunks[static_cast<std::size_t>(c)];
            ch.fn_ = fn;
            ch.context = task_context;
            ch.begin = begin;
            ch.end = begin + base + (c < extra ? 1 : 0);
            begin = ch.end;
            exec_.submit(ch);
        }
        return r;
    }

    /// Returns when the range behind `handle` has run, helping the executor meanwhile (blocks);
    /// then recycles the record. finish(nullptr) does nothing. Engine thread only.
    void finish(void* handle) noexcept {
        if (handle == nullptr) return;
        Record* r = static_cast<Record*>(handle);
        exec_.wait(r->counter);
        records_.release(r);
    }

    /// The callbacks in the engine's C shape; `user_context` is the adapter.
    static void* enqueue_callback(TaskFn fn, int item_count, int min_range, void* task_context,
                                  void* user_context) noexcept {
        return static_cast<CallbackAdapter*>(user_context)->enqueue(fn, item_count, min_range, task_context);
    }
    static void finish_callback(void* handle, void* user_context) noexcept {
        static_cast<CallbackAdapter*>(user_context)->finish(handle);
    }

private:
    struct Record;
    struct Chunk : scheduler::Job {
        Chunk() noexcept { fn = &run; }
        static void run(scheduler::Job& j) noexcept {
            Chunk& c = static_cast<Chunk&>(j);
            c.fn_(c.begin, c.end, detail::callback_worker_index(c.record->exec), c.context);
            c.record->counter.done();  // last access: finish() may recycle the record now
        }
        Record* record = nullptr;
        TaskFn fn_ = nullptr;
        void* context = nullptr;
        int begin = 0, end = 0;
    };
    struct Record {
        Record(scheduler::Executor& e, unsigned chunk_count) : exec(e), counter(e), chunks(chunk_count) {
            for (Chunk& c : chunks) c.record = this;
        }
        scheduler::Executor& exec;
        scheduler::WaitCounter counter;
        std::vector<Chunk> chunks;
        Record* next_free = nullptr;
    };

    std::unique_ptr<Record> make_record() { return std::make_unique<Record>(exec_, max_chunks_); }

    scheduler::Executor& exec_;
    unsigned max_chunks_;
    detail::CallbackRecords<Record> records_;
};

/// Adapts an opaque-task enqueue/finish callback pair (Box2D v3.2 on: the engine has split the
/// work, each task is fn(task_context)) to an Executor: each enqueue is one job. Not copyable;
/// outlives the engine's use of it.
///
///   settee::runtime::TaskCallbackAdapter tasks{exec};
///   void* h = tasks.enqueue(&solve_island, &island);   // as the engine would
///   tasks.finish(h);
class TaskCallbackAdapter {
public:
    /// The engine's task callback.
    using TaskFn = void (*)(void* task_context);

    /// Allocates `initial_records` records up front (more when that many handles are in flight).
    explicit TaskCallbackAdapter(scheduler::Executor& exec, std::size_t initial_records = 64) : exec_(exec) {
        records_.reserve(initial_records, [this] { return make_record(); });
    }
    TaskCallbackAdapter(const TaskCallbackAdapter&) = delete;
    TaskCallbackAdapter& operator=(const TaskCallbackAdapter&) = delete;

    /// How many tasks can run at the same time (the thread inside finish() counted): the worker
    /// count to give an engine that splits its work into that many tasks.
    [[nodiscard]] unsigned concurrency() const noexcept { return exec_.concurrency(); }

    /// Records allocated so far; grows when more handles are in flight than were reserved.
    [[nodiscard]] std::size_t records() const noexcept { return records_.size(); }

    /// Submits fn(task_context) as one job and returns the (non-null) handle for finish(). Never
    /// runs fn itself (the serial executor's submit does). Engine thread only; allocates only
    /// when every record is in flight.
    void* enqueue(TaskFn fn, void* task_context) noexcept {
        Record* r = records_.acquire([this] { return make_record(); });
        r->counter.reset(1);
        r->fn_ = fn;
        r->context = task_context;
        exec_.submit(*r);
        return r;
    }

    /// Returns when the task behind `handle` has run, helping the executor meanwhile (blocks);
    /// then recycles the record. finish(nullptr) does nothing. Engine thread only.
    void finish(void* handle) noexcept {
        if (handle == nullptr) return;
        Record* r = static_cast<Record*>(handle);
        exec_.wait(r->counter);
        records_.release(r);
    }

    /// The callbacks in the engine's C shape; `user_context` is the adapter.
    static void* enqueue_callback(TaskFn fn, void* task_context, void* user_context) noexcept {
        return static_cast<TaskCallbackAdapter*>(user_context)->enqueue(fn, task_context);
    }
    static void finish_callback(void* handle, void* user_context) noexcept {
        static_cast<TaskCallbackAdapter*>(user_context)->finish(handle);
    }

private:
    struct Record : scheduler::Job {
        explicit Record(scheduler::Executor& e) : counter(e) { fn = &run; }
        static void run(scheduler::Job& j) noexcept {
            Record& r = static_cast<Record&>(j);
            r.fn_(r.context);
            r.counter.done();  // last access: finish() may recycle the record now
        }
        scheduler::WaitCounter counter;
        TaskFn fn_ = nullptr;
        void* context = nullptr;
        Record* next_free = nullptr;
    };

    std::unique_ptr<Record> make_record() { return std::make_unique<Record>(exec_); }

    scheduler::Executor& exec_;
    detail::CallbackRecords<Record> records_;
};

}  // namespace settee::runtime
