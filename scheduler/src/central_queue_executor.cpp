// scheduler/src/central_queue_executor.cpp — see central_queue_executor.hpp.
#include "central_queue_executor.hpp"

#include <algorithm>
#include <bit>
#include <cassert>
#include <thread>
#include <utility>

#include "idle_loop.hpp"
#include "settee/scheduler/wait_counter.hpp"

namespace settee::scheduler::detail {

namespace {
thread_local int tls_central_worker = -1;
thread_local const void* tls_central_owner = nullptr;

/// The job of a central executor this thread is running: whose, at which level, and whether the
/// thread is already counted in that executor's inside_ (it is while a wait or an idle loop of
/// it runs the job; not in the destructor's drain). Saved and restored around every job.
struct RunningJob {
    const void* owner = nullptr;
    std::uint32_t level = 0;
    bool counted = false;
};
thread_local RunningJob tls_running;

/// The outside seat this thread holds (outside_seats.hpp), of the innermost executor that gave one.
thread_local SeatRecord tls_seat;

/// Holds a seat of `owner` for a scope and makes it the thread's current one.
class SeatScope {
public:
    SeatScope(const void* owner, OutsideSeats& seats, unsigned seat) noexcept
        : seats_(seats), saved_(tls_seat) {
        tls_seat = {owner, seat};
    }
    ~SeatScope() {
        const unsigned seat = tls_seat.seat;
        tls_seat = saved_;
        seats_.release(seat);
    }
    SeatScope(const SeatScope&) = delete;
    SeatScope& operator=(const SeatScope&) = delete;

private:
    OutsideSeats& seats_;
    const SeatRecord saved_;
};

}  // namespace

// ---- construction ----

CentralQueueExecutor::CentralQueueExecutor(const Options& options)
    : options_(options),
      threads_count_(options.threads != 0 ? options.threads : default_thread_count()),
      stats_(threads_count_) {
    for (unsigned i = 1; i < threads_count_; ++i)
        threads_.emplace_back([this, i] {
            tls_central_owner = this;
            tls_central_worker = static_cast<int>(i);
            Frame idle;  // level 0, no counter: takes anything, never stuck
            {
                std::lock_guard lock(mutex_);
                idle.registered = true;
                ++inside_;
                publish();
            }
            run_until(
                idle, true,
                [this] {
                    // relaxed hint: the acquire on stop_ orders it after the destructor's store,
                    // and every submit happens before the destructor runs.
                    return stop_.load(std::memory_order_acquire) &&
                           nonempty_hint_.load(std::memory_order_relaxed) == 0;
                },
                i);
            leave(idle);
        });
}

CentralQueueExecutor::~CentralQueueExecutor() {
    stop_.store(true, std::memory_order_seq_cst);
    idle_.notify_all();
    for (std::thread& t : threads_) t.join();
    // No background workers left: run what is left here, on an outside seat unless this thread
    // has one. Not counted in inside_: a job that waits registers its wait as an outside thread's.
    const bool seated = tls_central_owner == this || tls_seat.owner == this;
    const unsigned seat = seated ? 0 : seats_.claim();
    for (;;) {
        Entry e;
        {
            std::lock_guard lock(mutex_);
            e = queues_.pop_shallowest();
            publish();
        }
        if (e.job == nullptr) break;
        const SeatRecord saved = tls_seat;
        if (!seated) tls_seat = {this, seat};
        run_job(e, false);
        tls_seat = saved;
    }
    if (!seated) seats_.release(seat);
}

// ---- bookkeeping (under mutex_) ----

bool CentralQueueExecutor::rescue_blocked() const noexcept {
    for (const Frame* s = stuck_list_; s != nullptr; s = s->next)
        if (s->counter->is_zero() || queues_.may_take(s->level)) return true;
    return false;
}

void CentralQueueExecutor::set_stuck(Frame& f, bool stuck) noexcept {
    if (f.stuck == stuck) return;
    f.stuck = stuck;
    if (stuck) {
        f.prev = nullptr;
        f.next = stuck_list_;
        if (stuck_list_ != nullptr) stuck_list_->prev = &f;
        stuck_list_ = &f;
        ++stuck_;
    } else {
        (f.prev != nullptr ? f.prev->next : stuck_list_) = f.next;
        if (f.next != nullptr) f.next->prev = f.prev;
        --stuck_;
    }
}

void CentralQueueExecutor::publish() noexcept {
    // relaxed: hints for scans without the lock. A scan that acts on one re-checks under the
    // lock; a sleeper's re-check is ordered after prepare_wait()'s fence and pairs with the fence
    // of the notify that follows every change making it true (submit, leave, take).
    nonempty_hint_.store(queues_.nonempty(), std::memory_order_relaxed);
    deep_max_hint_.store(queues_.deep_max(), std::memory_order_relaxed);
    rescue_hint_.store(inside_ != 0 && stuck_ == inside_ && queues_.nonempty() != 0, std::memory_order_relaxed);
}

bool CentralQueueExecutor::visible_for(std::uint32_t level) const noexcept {
    // relaxed: hints (see publish()).
    const std::uint64_t nonempty = nonempty_hint_.load(std::memory_order_relaxed);
    if (level < kQueues) return (nonempty & (~std::uint64_t{0} << level)) != 0;
    return (nonempty >> (kQueues - 1)) != 0 && deep_max_hint_.load(std::memory_order_relaxed) > level;
}

// ---- submit / take back ----

std::uint32_t CentralQueueExecutor::level_here() const noexcept {
    return tls_running.owner == this ? tls_running.level : 0;
}

void CentralQueueExecutor::submit(Job& job) noexcept {
    const std::uint32_t level = level_here() + 1;
    {
        std::lock_guard lock(mutex_);
        queues_.push(job, level);
        publish();
    }
    idle_.notify_one();
}

bool CentralQueueExecutor::try_take_back(Job& job) noexcept {
    // The caller's job was submitted at the caller's current level + 1 (fork and join happen in
    // the same job, at the same level).
    std::lock_guard lock(mutex_);
    if (!queues_.take_back(job, level_here() + 1, kTakeBackWindow)) return false;
    publish();
    return true;
}

// ---- waiting ----

CentralQueueExecutor::Entry CentralQueueExecutor::take(Frame& f, bool thread_counted) noexcept {
    // Without the lock when nothing can change for us: already counted and marked stuck (or an
    // idle loop), nothing we may take, no rescue.
    if ((thread_counted || f.registered) && (f.stuck || f.counter == nullptr) && !visible_for(f.level) &&
        !rescue_hint_.load(std::memory_order_relaxed)) {  // relaxed: hint (see publish())
        if (capable_sleeper()) idle_.notify_one();  // work we may not take, and one asleep who may
        return {};
    }
    Entry e;
    bool wake_all = false;
    {
        std::lock_guard lock(mutex_);
        if (!thread_counted && !f.registered) {
            f.registered = true;
            ++inside_;
        }
        e = queues_.pop_for(f.level);
        if (e.job != nullptr) {
            set_stuck(f, false);
        } else if (f.counter != nullptr) {
            set_stuck(f, true);
            if (stuck_ == inside_ && queues_.nonempty() != 0) {
                if (rescue_blocked()) {
                    wake_all = true;  // a stale mark: that wait will take its job or leave
                } else {
                    e = queues_.pop_shallowest();
                    e.level = f.level + 1;  // run it deeper than this wait, as always
                    set_stuck(f, false);
                }
            }
        }
        publish();
    }
    if (wake_all) {
        idle_.notify_all();
    } else if (e.job == nullptr && capable_sleeper()) {
        idle_.notify_one();
    }
    return e;
}

bool CentralQueueExecutor::capable_sleeper() const noexcept {
    // relaxed: hints (see publish() and on_park in run_until); a stale value costs one wake-up,
    // or leaves the job to the next notify (the hazard in the design note).
    const std::uint64_t nonempty = nonempty_hint_.load(std::memory_order_relaxed);
    if (nonempty == 0) return false;
    // The shallowest queued job has level q + 1 (the catch-all: >= kQueues); a frame asleep at a
    // level below it may take it. Buckets below kQueues - 1 hold exact levels.
    const auto q = static_cast<std::uint32_t>(std::countr_zero(nonempty));
    for (std::uint32_t b = 0; b <= std::min(q, kQueues - 2); ++b)
        if (sleeping_[b].load(std::memory_order_relaxed) != 0) return true;
    return false;
}

void CentralQueueExecutor::leave(Frame& f) noexcept {
    if (!f.registered && !f.stuck) return;
    bool rescue = false;
    {
        std::lock_guard lock(mutex_);
        set_stuck(f, false);
        if (f.registered) --inside_;
        f.registered = false;
        publish();
        rescue = inside_ != 0 && stuck_ == inside_ && queues_.nonempty() != 0;
    }
    if (rescue) idle_.notify_one();  // the others are all stuck: one of them must look again
}

void CentralQueueExecutor::run_job(Entry e, bool counted) noexcept {
    const RunningJob saved = tls_running;
    tls_running = {this, e.level, counted};
    e.job->fn(*e.job);
    tls_running = saved;
}

void CentralQueueExecutor::wait(const WaitCounter& counter) noexcept {
    if (counter.is_zero()) return;
    if (tls_central_owner == this || tls_seat.owner == this) {
        wait_seated(counter);
        return;
    }
    // An outside thread's outermost wait: take a seat (its slot) first. All taken: wait for one
    // or for the counter, helping with nothing (outside_seats.hpp).
    unsigned seat = 0;
    while (!seats_.try_claim(seat)) {
        if (counter.is_zero()) return;
        std::this_thread::yield();
    }
    const SeatScope scope(this, seats_, seat);
    wait_seated(counter);
}

void CentralQueueExecutor::wait_seated(const WaitCounter& counter) noexcept {
    Frame f;
    f.level = level_here();
    f.counter = &counter;
    // Counted already when this wait runs inside a job that a wait or idle loop of ours runs.
    const bool counted = tls_running.owner == this && tls_running.counted;
    const unsigned worker = tls_central_owner == this ? static_cast<unsigned>(tls_central_worker) : 0;
    run_until(f, counted, [&] { return counter.is_zero(); }, worker);
    leave(f);
}

int CentralQueueExecutor::current_worker() const noexcept {
    return tls_central_owner == this ? tls_central_worker : -1;
}

int CentralQueueExecutor::current_worker_slot() const noexcept {
    if (tls_central_owner == this) return tls_central_worker;
    if (tls_seat.owner != this) return -1;
    return tls_seat.seat == 0 ? 0 : static_cast<int>(threads_count_ + tls_seat.seat - 1);
}

template <class Done>
void CentralQueueExecutor::run_until(Frame& f, bool thread_counted, Done done, unsigned worker) noexcept {
    Counters& st = stats_[worker];
    // The statistics counters have one writer (this worker), so a relaxed load + store suffices.
    auto run_one = [&]() noexcept {
        const Entry e = take(f, thread_counted);
        if (e.job == nullptr) return false;
        st.jobs.store(st.jobs.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
        run_job(e, true);
        return true;
    };
    // relaxed: ordered after prepare_wait()'s fence; every change that makes this true is
    // followed by a fenced notify (idle_loop.hpp, event_count.hpp, publish()). A thread that
    // sees work only a sleeper may take stays up and wakes it (take()).
    auto visible = [&]() noexcept {
        return visible_for(f.level) || rescue_hint_.load(std::memory_order_relaxed) || capable_sleeper();
    };
    std::atomic<unsigned>& asleep = sleeping_[std::min(f.level, kQueues - 1)];
    auto on_park = [&]() noexcept {
        st.parks.store(st.parks.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
        asleep.fetch_add(1, std::memory_order_relaxed);  // relaxed: a hint (capable_sleeper())
    };
    auto on_wake = [&](std::uint64_t slept_ns) noexcept {
        st.idle_ns.store(st.idle_ns.load(std::memory_order_relaxed) + slept_ns, std::memory_order_relaxed);
        asleep.fetch_sub(1, std::memory_order_relaxed);  // relaxed: as on_park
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

void SerialExecutor::submit(Job& job) noexcept {
    if (tls_seat.owner == this) {  // inside a job of ours: already seated
        job.fn(job);
        return;
    }
    const SeatScope scope(this, seats_, seats_.claim());
    job.fn(job);
}

int SerialExecutor::current_worker_slot() const noexcept {
    return tls_seat.owner == this ? static_cast<int>(tls_seat.seat) : -1;
}

void SerialExecutor::wait(const WaitCounter& counter) noexcept {
    // Everything submitted to a serial executor has already run; a non-zero counter here is
    // counted work that was never submitted, which would hang any executor.
    assert(counter.is_zero() && "SerialExecutor::wait on work that was never submitted");
    (void)counter;
}

}  // namespace settee::scheduler::detail
