// settee/runtime/callback_adapter.hpp — run an engine whose task seam is a pair of callbacks on
// a settee Executor.
//
// Design note
// -----------
// Some engines (Box2D v3 is the model) parallelise by calling two user callbacks:
//
//   void* enqueue(TaskFn fn, int item_count, int min_range, void* task_context, void* user);
//   void  finish(void* handle, void* user);
//
// enqueue must arrange for fn(begin, end, worker, task_context) to cover [0, item_count) in
// ranges of at least min_range items, possibly in parallel, and return a handle (nullptr when it
// ran everything inline); finish(handle) returns when all of it has run, helping meanwhile.
// The adapter keeps a fixed pool of task records, each with a WaitCounter and up to
// `max_chunks` chunk jobs, all allocated at construction: enqueue splits the range into chunks,
// submits one job per chunk and returns the record; finish() is Executor::wait on the record's
// counter (the executor helps while it waits) and recycles the record. When every record is in
// use, enqueue runs the whole range inline and returns nullptr, which is the documented
// fallback of that seam. Each chunk job calls WaitCounter::done() as its last access to the
// record, so finish() may recycle it at once.
//
// The engine calls enqueue and finish from one thread at a time (the thread stepping it);
// chunks run on any worker. Worker indices passed to fn are in [0, worker_count()): the
// executor's workers, then one slot for a thread outside the pool.
//
//   settee::runtime::CallbackAdapter adapter{exec};
//   engine_def.enqueue_task = &CallbackAdapter::enqueue_callback;
//   engine_def.finish_task = &CallbackAdapter::finish_callback;
//   engine_def.user_task_context = &adapter;
//   engine_def.worker_count = adapter.worker_count();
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

/// Adapts an enqueue/finish callback pair to an Executor. Not copyable; outlives the engine's
/// use of it.
class CallbackAdapter {
public:
    /// The engine's range callback: items [begin, end) on worker `worker`.
    using TaskFn = void (*)(int begin, int end, std::uint32_t worker, void* task_context);

    /// `max_tasks` records may be in flight at once; each range is split into at most
    /// `max_chunks` jobs (0: the executor's concurrency). Allocates everything it will use.
    explicit CallbackAdapter(scheduler::Executor& exec, std::size_t max_tasks = 64, unsigned max_chunks = 0)
        : exec_(exec), max_chunks_(max_chunks ? max_chunks : exec.concurrency()) {
        records_.reserve(max_tasks);
        for (std::size_t i = 0; i < max_tasks; ++i) records_.push_back(std::make_unique<Record>(exec, max_chunks_));
        for (std::size_t i = max_tasks; i-- > 0;) {
            records_[i]->next_free = free_;
            free_ = records_[i].get();
        }
    }
    CallbackAdapter(const CallbackAdapter&) = delete;
    CallbackAdapter& operator=(const CallbackAdapter&) = delete;

    /// Worker indices fn may see: concurrency() workers plus one slot for an outside thread.
    [[nodiscard]] unsigned worker_count() const noexcept { return exec_.concurrency() + 1; }

    /// Starts fn over [0, item_count) in chunks of at least min_range items (at most max_chunks
    /// of them); returns the handle for finish(), or nullptr when it ran the range inline
    /// (nothing to do, a single chunk, or no free record).
    void* enqueue(TaskFn fn, int item_count, int min_range, void* task_context) noexcept {
        if (item_count <= 0) return nullptr;
        if (min_range < 1) min_range = 1;
        Record* r = free_;
        const int chunks = static_cast<int>(std::min<long long>(max_chunks_, item_count / min_range));
        if (r == nullptr || chunks <= 1) {
            fn(0, item_count, worker_index(), task_context);
            return nullptr;
        }
        free_ = r->next_free;
        r->counter.reset(chunks);
        const int base = item_count / chunks, extra = item_count % chunks;
        int begin = 0;
        for (int c = 0; c < chunks; ++c) {
            Chunk& ch = r->chunks[static_cast<std::size_t>(c)];
            ch.adapter = this;
            ch.record = r;
            ch.fn_ = fn;
            ch.context = task_context;
            ch.begin = begin;
            ch.end = begin + base + (c < extra ? 1 : 0);
            begin = ch.end;
            exec_.submit(ch);
        }
        return r;
    }

    /// Returns when the range behind `handle` has run, helping the executor meanwhile; then
    /// recycles the record. finish(nullptr) does nothing.
    void finish(void* handle) noexcept {
        if (handle == nullptr) return;
        Record* r = static_cast<Record*>(handle);
        exec_.wait(r->counter);
        r->next_free = free_;
        free_ = r;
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
            c.fn_(c.begin, c.end, c.adapter->worker_index(), c.context);
            c.record->counter.done();  // last access: finish() may recycle the record now
        }
        CallbackAdapter* adapter = nullptr;
        Record* record = nullptr;
        TaskFn fn_ = nullptr;
        void* context = nullptr;
        int begin = 0, end = 0;
    };
    struct Record {
        Record(scheduler::Executor& exec, unsigned chunk_count) : counter(exec), chunks(chunk_count) {}
        scheduler::WaitCounter counter;
        std::vector<Chunk> chunks;
        Record* next_free = nullptr;
    };

    [[nodiscard]] std::uint32_t worker_index() const noexcept {
        const int w = exec_.current_worker();
        return w < 0 ? exec_.concurrency() : static_cast<std::uint32_t>(w);
    }

    scheduler::Executor& exec_;
    unsigned max_chunks_;
    std::vector<std::unique_ptr<Record>> records_;
    Record* free_ = nullptr;
};

}  // namespace settee::runtime
