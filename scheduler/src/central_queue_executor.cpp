// scheduler/src/central_queue_executor.cpp — see central_queue_executor.hpp.
#include "central_queue_executor.hpp"

#include <cassert>
#include <cstdio>
#include <cstdlib>

#include "idle_loop.hpp"
#include "settee/scheduler/wait_counter.hpp"

namespace settee::scheduler::detail {

namespace {
thread_local int tls_central_worker = -1;
thread_local const void* tls_central_owner = nullptr;
/// wait() calls nested on this thread (a waiter helps by running any queued job, which may wait
/// in turn).
thread_local unsigned tls_wait_depth = 0;

/// Nested waits allowed before giving up with a message. Helping has no depth bound here: a
/// fork-join recursion nests a new recursion at every join whose child another thread took
/// (fib(32) on two threads reached ~170k frames), and an 8 MiB stack overflows after a few
/// thousand nested waits. Aborting with the cause beats a segmentation fault; graphs and
/// shallow fork-join stay far below this.
constexpr unsigned kMaxNestedWaits = 1000;
}  // namespace

CentralQueueExecutor::CentralQueueExecutor(const Options& options)
    : options_(options),
      threads_count_(options.threads != 0 ? options.threads : default_thread_count()),
      ring_(256),
      stats_(threads_count_) {
    for (unsigned i = 1; i < threads_count_; ++i)
        threads_.emplace_back([this, i] {
            tls_central_owner = this;
            tls_central_worker = static_cast<int>(i);
            run_until([this] { return stop_.load(std::memory_order_acquire) &&
                                      size_hint_.load(std::memory_order_relaxed) == 0; },
                      i);
        });
}

CentralQueueExecutor::~CentralQueueExecutor() {
    stop_.store(true, std::memory_order_seq_cst);
    idle_.notify_all();
    for (std::thread& t : threads_) t.join();
    while (Job* job = pop_front()) job->fn(*job);  // no background workers: run what is left
}

void CentralQueueExecutor::submit(Job& job) noexcept {
    {
        std::lock_guard lock(mutex_);
        if (count_ == ring_.size()) {
            std::vector<Job*> bigger(ring_.size() * 2);
            for (std::size_t i = 0; i < count_; ++i) bigger[i] = ring_[(head_ + i) & (ring_.size() - 1)];
            ring_.swap(bigger);
            head_ = 0;
        }
        ring_[(head_ + count_) & (ring_.size() - 1)] = &job;
        ++count_;
        // relaxed: hint for idle scans; the mutex orders the ring itself.
        size_hint_.store(count_, std::memory_order_relaxed);
    }
    idle_.notify_one();
}

bool CentralQueueExecutor::try_take_back(Job& job) noexcept {
    std::lock_guard lock(mutex_);
    if (count_ == 0 || ring_[(head_ + count_ - 1) & (ring_.size() - 1)] != &job) return false;
    --count_;
    size_hint_.store(count_, std::memory_order_relaxed);
    return true;
}

Job* CentralQueueExecutor::pop_front() noexcept {
    if (size_hint_.load(std::memory_order_relaxed) == 0) return nullptr;
    std::lock_guard lock(mutex_);
    if (count_ == 0) return nullptr;
    Job* job = ring_[head_];
    head_ = (head_ + 1) & (ring_.size() - 1);
    --count_;
    size_hint_.store(count_, std::memory_order_relaxed);
    return job;
}

void CentralQueueExecutor::wait(const WaitCounter& counter) noexcept {
    const bool ours = tls_central_owner == this;
    if (++tls_wait_depth > kMaxNestedWaits) {
        std::fprintf(stderr,
                     "settee: central-queue executor: %u nested waits on one thread (helping inside a deep "
                     "fork-join recursion); this executor has no bound on helping depth, use a work-stealing "
                     "strategy for deep fork-join\n",
                     kMaxNestedWaits);
        std::abort();
    }
    run_until([&] { return counter.is_zero(); }, ours ? static_cast<unsigned>(tls_central_worker) : 0);
    --tls_wait_depth;
}

int CentralQueueExecutor::current_worker() const noexcept {
    return tls_central_owner == this ? tls_central_worker : -1;
}

template <class Done>
void CentralQueueExecutor::run_until(Done done, unsigned worker) noexcept {
    Counters& st = stats_[worker];
    // The statistics counters have one writer (this worker), so a relaxed load + store suffices.
    auto run_one = [&]() noexcept {
        Job* job = pop_front();
        if (job == nullptr) return false;
        st.jobs.store(st.jobs.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
        job->fn(*job);
        return true;
    };
    // relaxed: ordered after prepare_wait()'s fence; a submit's notify_one() fences after its
    // size_hint_ store (idle_loop.hpp, event_count.hpp).
    auto visible = [this]() noexcept { return size_hint_.load(std::memory_order_relaxed) != 0; };
    auto on_park = [&]() noexcept {
        st.parks.store(st.parks.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    };
    auto on_wake = [&](std::uint64_t slept_ns) noexcept {
        st.idle_ns.store(st.idle_ns.load(std::memory_order_relaxed) + slept_ns, std::memory_order_relaxed);
    };
    // No relax step: the central queue rescans at once (as it always has).
    spin_then_park(idle_, std::uint64_t{options_.spin_us} * 1000, done, run_one, []() noexcept {}, visible,
                   on_park, on_wake);
}

std::vector<WorkerStats> CentralQueueExecutor::worker_stats() const {
    std::vector<WorkerStats> out;
    for (const Counters& c : stats_)
        out.push_back({c.jobs.load(std::memory_order_relaxed), 0, 0, c.parks.load(std::memory_order_relaxed),
                       c.idle_ns.load(std::memory_order_relaxed)});
    return out;
}

void CentralQueueExecutor::reset_stats() noexcept {
    for (Counters& c : stats_)
        for (std::atomic<std::uint64_t>* p : {&c.jobs, &c.parks, &c.idle_ns}) p->store(0, std::memory_order_relaxed);
}

void SerialExecutor::wait(const WaitCounter& counter) noexcept {
    // Everything submitted to a serial executor has already run; a non-zero counter here is
    // counted work that was never submitted, which would hang any executor.
    assert(counter.is_zero() && "SerialExecutor::wait on work that was never submitted");
    (void)counter;
}

}  // namespace settee::scheduler::detail
