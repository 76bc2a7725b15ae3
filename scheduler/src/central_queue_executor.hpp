// scheduler/src/central_queue_executor.hpp — the baseline: one locked queue for everybody.
//
// Design note
// -----------
// All jobs go through one mutex-protected ring buffer (FIFO for workers, with take-back of the
// newest job for fork-join). It is what a first thread pool looks like and what work stealing
// is measured against: every submit and every take is a lock round trip on one shared cache
// line. Threads and waiting follow the work-stealing pool: `threads - 1` background workers,
// the thread inside wait() helps, idle threads spin for spin_us and then sleep on the event
// count (event_count.hpp; the loop itself is idle_loop.hpp). Submissions always use the fenced
// notify: the lock release is not a store-load barrier.
#pragma once

#include <atomic>
#include <mutex>
#include <thread>
#include <vector>

#include "event_count.hpp"
#include "settee/scheduler/executor.hpp"
#include "settee/scheduler/scheduler.hpp"

namespace settee::scheduler::detail {

class CentralQueueExecutor final : public Executor {
public:
    explicit CentralQueueExecutor(const Options& options);
    ~CentralQueueExecutor() override;

    void submit(Job& job) noexcept override;
    bool try_take_back(Job& job) noexcept override;
    void wait(const WaitCounter& counter) noexcept override;
    [[nodiscard]] unsigned concurrency() const noexcept override { return threads_count_; }
    [[nodiscard]] int current_worker() const noexcept override;
    void notify_waiters() noexcept override { idle_.notify_all_after_fence(); }
    [[nodiscard]] std::vector<WorkerStats> worker_stats() const override;
    void reset_stats() noexcept override;
    [[nodiscard]] const char* name() const noexcept override { return "central"; }

private:
    Job* pop_front() noexcept;
    template <class Done>
    void run_until(Done done, unsigned worker) noexcept;

    const Options options_;
    const unsigned threads_count_;
    std::mutex mutex_;
    std::vector<Job*> ring_;  // capacity is a power of two; grows under the lock, never shrinks
    std::size_t head_ = 0, count_ = 0;
    std::atomic<std::size_t> size_hint_{0};
    EventCount idle_;
    std::atomic<bool> stop_{false};
    std::vector<std::thread> threads_;
    struct alignas(64) Counters {
        std::atomic<std::uint64_t> jobs{0}, parks{0}, idle_ns{0};
    };
    std::vector<Counters> stats_;
};

/// Runs every job inline, in submit(). concurrency() == 1; wait() returns at once (the work is
/// done) and asserts if it is not.
class SerialExecutor final : public Executor {
public:
    void submit(Job& job) noexcept override { job.fn(job); }
    void wait(const WaitCounter& counter) noexcept override;
    [[nodiscard]] unsigned concurrency() const noexcept override { return 1; }
    [[nodiscard]] int current_worker() const noexcept override { return 0; }
    void notify_waiters() noexcept override {}
    [[nodiscard]] const char* name() const noexcept override { return "serial"; }
};

}  // namespace settee::scheduler::detail
