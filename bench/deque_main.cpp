// bench/deque_main.cpp — `settee-bench deque`: ChaseLevDeque throughput.
//
//   deque_push_pop  one thread; shape "alternate": push one, pop it (the fork-join pattern: the
//                   deque holds 0 or 1 element, every pop is the one-element case); shape
//                   "fill_drain": push N, then pop N (LIFO). ns per push+pop pair. Run once,
//                   with threads = 1, whatever --threads says.
//   deque_steal     the owner pushes N items while T-1 thieves steal them; ns per item stolen
//                   (wall time until all N are consumed / N). With T = 1 the owner pushes N and
//                   then steals them itself: the uncontended cost of a steal.
//   deque_mixed     T >= 2: the owner pushes bursts of 16 and pops 8 after each burst, then
//                   drains, while T-1 thieves steal; ns per item consumed.
// Each runs with the paper's symmetric fences (strategy "chase-lev") and, where the platform has
// a process-wide barrier, with the pool's asymmetric fences ("chase-lev-asym"; its steal rows use
// --asym-steal-items items, since every steal is a system call).
// `result` is N when every item was consumed exactly once (checked after each repetition,
// outside the timed region, from each consumer's private log); anything else aborts the run.
// Extras: `stolen` / `owner_popped` / `lost_races` per repetition (the last one).
//
// Thieves are std::threads started once per configuration. Between repetitions they spin on a
// generation counter (yielding), so a repetition's clock starts with them already running.
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "bench_common.hpp"
#include "settee/scheduler/chase_lev_deque.hpp"

// The pool's asymmetric fence policy is private to the scheduler (scheduler/src, on this file's
// include path only): the owner's pop stops only the compiler, each steal forces a barrier on
// every running thread (membarrier). Its rows are "chase-lev-asym".
#if __has_include("process_barrier.hpp")
#include "process_barrier.hpp"
#define SETTEE_BENCH_HAS_PROCESS_BARRIER 1
#else
#define SETTEE_BENCH_HAS_PROCESS_BARRIER 0
#endif

namespace settee::bench {
namespace {

using Item = std::uintptr_t;
template <class Fences>
using DequeOf = scheduler::ChaseLevDeque<Item, Fences>;
using StealStatus = scheduler::Steal<Item>::Status;

struct DequeOptions {
    std::size_t items = std::size_t{1} << 20;
    std::size_t asym_steal_items = std::size_t{1} << 14;
};

/// Checks that the logs together hold each of 0..n-1 exactly once; returns n if so, else the
/// number of items consumed exactly once (which the Reporter flags as a mismatch).
std::uint64_t exactly_once(const std::vector<std::vector<Item>>& logs, std::size_t n) {
    std::vector<std::uint8_t> seen(n, 0);
    bool ok = true;
    for (const auto& log : logs)
        for (Item v : log) {
            if (v >= n || seen[v] != 0) {
                ok = false;
                if (v < n) seen[v] = 2;
                continue;
            }
            seen[v] = 1;
        }
    std::uint64_t once = 0;
    for (std::uint8_t s : seen) once += s == 1;
    return ok && once == n ? n : once;
}

/// T-1 thief threads stealing from one deque, one round per repetition.
template <class Fences>
class Thieves {
    using Deque = DequeOf<Fences>;

public:
    Thieves(Deque& dq, unsigned count, std::size_t items) : logs_(count + 1), lost_(count) {
        for (auto& log : logs_) log.reserve(items);
        for (unsigned i = 0; i < count; ++i) threads_.emplace_back([this, i, st = dq.stealer()]() mutable { loop(i, st); });
    }
    ~Thieves() {
        quit_.store(true, std::memory_order_relaxed);
        generation_.fetch_add(1, std::memory_order_release);
        for (auto& t : threads_) t.join();
    }
    Thieves(const Thieves&) = delete;
    Thieves& operator=(const Thieves&) = delete;

    /// Clears the logs (untimed). logs()[0] is the owner's.
    void prepare() {
        for (auto& log : logs_) log.clear();
        for (auto& l : lost_) l = 0;
        pushing_done_.store(false, std::memory_order_relaxed);
        finished_.store(0, std::memory_order_relaxed);
    }
    /// Lets the thieves start stealing.
    void start() {
        // release: pairs with the thieves' acquire load of generation_; publishes prepare().
        generation_.fetch_add(1, std::memory_order_release);
    }
    /// The owner pushed its last item.
    void owner_done() {
        // release: pairs with the thieves' acquire load; every push happens-before it.
        pushing_done_.store(true, std::memory_order_release);
    }
    /// Waits until every thief saw the deque empty after owner_done().
    void wait_finished() {
        // acquire: pairs with each thief's release increment; their logs are then readable.
        while (finished_.load(std::memory_order_acquire) != threads_.size()) std::this_thread::yield();
    }
    std::vector<Item>& owner_log() { return logs_[0]; }
    [[nodiscard]] const std::vector<std::vector<Item>>& logs() const { return logs_; }
    [[nodiscard]] std::uint64_t stolen() const {
        std::uint64_t s = 0;
        for (std::size_t i = 1; i < logs_.size(); ++i) s += logs_[i].size();
        return s;
    }
    [[nodiscard]] std::uint64_t lost_races() const {
        std::uint64_t s = 0;
        for (auto l : lost_) s += l;
        return s;
    }

private:
    void loop(unsigned i, typename Deque::Stealer st) {
        std::uint64_t seen = 0;
        std::vector<Item>& log = logs_[i + 1];
        for (;;) {
            // acquire: pairs with start() (and the destructor's increment).
            std::uint64_t g;
            while ((g = generation_.load(std::memory_order_acquire)) == seen) std::this_thread::yield();
            seen = g;
            if (quit_.load(std::memory_order_relaxed)) return;
            std::uint64_t lost = 0;
            for (;;) {
                // acquire: pairs with owner_done(); a steal after it sees every push.
                const bool done = pushing_done_.load(std::memory_order_acquire);
                const auto s = st.steal();
                if (s.status == StealStatus::success) {
                    log.push_back(s.value);
                } else if (s.status == StealStatus::lost_race) {
                    ++lost;
                } else if (done) {
                    break;
                }
            }
            lost_[i] = lost;
            // release: pairs with wait_finished(); publishes the log and lost count.
            finished_.fetch_add(1, std::memory_order_release);
        }
    }

    std::vector<std::vector<Item>> logs_;
    std::vector<std::uint64_t> lost_;
    std::vector<std::thread> threads_;
    alignas(64) std::atomic<std::uint64_t> generation_{0};
    std::atomic<bool> quit_{false};
    alignas(64) std::atomic<bool> pushing_done_{false};
    alignas(64) std::atomic<std::size_t> finished_{0};
};

/// The deque benchmarks for one fence policy. `steal_n` items per steal/mixed repetition.
template <class Fences>
class DequeBench {
    using Deque = DequeOf<Fences>;

public:
    DequeBench(BenchContext& ctx, std::string strategy, Fences fences, std::size_t n, std::size_t steal_n)
        : ctx_(ctx), strategy_(std::move(strategy)), fences_(fences), n_(n), steal_n_(steal_n) {}

    void run() {
        if (!ctx_.wants("settee")) return;
        push_pop();
        for (unsigned t : ctx_.options().threads) steal(t);
        for (unsigned t : ctx_.options().threads)
            if (t >= 2) mixed(t);
    }

private:
    Record record(const std::string& bench, const std::string& shape, unsigned threads, std::size_t tasks,
                  Timing t) const {
        Record r;
        r.bench = bench;
        r.runtime = "settee";
        r.strategy = strategy_;
        r.threads = threads;
        r.tasks = tasks;
        r.timing = std::move(t);
        if (!shape.empty()) r.extra["shape"] = shape;
        return r;
    }

    void push_pop() {
        Deque dq{256, fences_};
        auto owner = dq.owner();
        const std::uint64_t expected = static_cast<std::uint64_t>(n_) * (n_ - 1) / 2;
        ctx_.progress("deque push/pop alternate");
        Timing alt = measure(ctx_.reps(), [&] {
            std::uint64_t sum = 0;
            for (std::size_t i = 0; i < n_; ++i) {
                owner.push(i);
                if (const auto v = owner.pop()) sum += *v;  // a failed pop shows as a wrong sum
            }
            return sum;
        });
        ctx_.reporter().report(record("deque_push_pop", "alternate", 1, n_, std::move(alt)), expected);
        ctx_.progress("deque push/pop fill_drain");
        Timing fill = measure(ctx_.reps(), [&] {
            for (std::size_t i = 0; i < n_; ++i) owner.push(i);
            std::uint64_t sum = 0;
            while (auto v = owner.pop()) sum += *v;
            return sum;
        });
        Record r = record("deque_push_pop", "fill_drain", 1, n_, std::move(fill));
        r.extra["capacity"] = owner.capacity();
        ctx_.reporter().report(std::move(r), expected);
    }

    void steal(unsigned threads) {
        Deque dq{256, fences_};
        auto owner = dq.owner();
        Thieves<Fences> thieves{dq, threads - 1, steal_n_};
        auto self = dq.stealer();
        ctx_.progress("deque steal T=" + std::to_string(threads));
        Timing t = measure(ctx_.reps(), [&] { thieves.prepare(); }, [&] {
            thieves.start();
            for (std::size_t i = 0; i < steal_n_; ++i) owner.push(i);
            thieves.owner_done();
            if (threads == 1) {
                // No thieves: the owner steals its own items through a Stealer.
                auto& log = thieves.owner_log();
                for (;;) {
                    const auto s = self.steal();
                    if (s.status == StealStatus::success)
                        log.push_back(s.value);
                    else if (s.status == StealStatus::empty)
                        break;
                }
            }
            thieves.wait_finished();
        }, [&] {
            // Whatever the thieves left (nothing, unless a steal reported empty wrongly) is
            // popped by the owner and shows up in owner_popped.
            while (auto v = owner.pop()) thieves.owner_log().push_back(*v);
            return exactly_once(thieves.logs(), steal_n_);
        });
        Record r = record("deque_steal", "", threads, steal_n_, std::move(t));
        r.extra["stolen"] = threads == 1 ? thieves.owner_log().size() : thieves.stolen();
        r.extra["owner_popped"] = threads == 1 ? 0 : thieves.owner_log().size();
        r.extra["lost_races"] = thieves.lost_races();
        ctx_.reporter().report(std::move(r), steal_n_);
    }

    void mixed(unsigned threads) {
        constexpr std::size_t kBurst = 16;
        Deque dq{256, fences_};
        auto owner = dq.owner();
        Thieves<Fences> thieves{dq, threads - 1, steal_n_};
        ctx_.progress("deque mixed T=" + std::to_string(threads));
        Timing t = measure(ctx_.reps(), [&] { thieves.prepare(); }, [&] {
            auto& log = thieves.owner_log();
            thieves.start();
            for (std::size_t i = 0; i < steal_n_;) {
                const std::size_t end = std::min(steal_n_, i + kBurst);
                for (; i < end; ++i) owner.push(i);
                for (std::size_t k = 0; k < kBurst / 2; ++k) {
                    auto v = owner.pop();
                    if (!v) break;
                    log.push_back(*v);
                }
            }
            thieves.owner_done();
            while (auto v = owner.pop()) log.push_back(*v);
            thieves.wait_finished();
        }, [&] {
            while (auto v = owner.pop()) thieves.owner_log().push_back(*v);
            return exactly_once(thieves.logs(), steal_n_);
        });
        Record r = record("deque_mixed", "", threads, steal_n_, std::move(t));
        r.extra["stolen"] = thieves.stolen();
        r.extra["owner_popped"] = thieves.owner_log().size();
        r.extra["lost_races"] = thieves.lost_races();
        ctx_.reporter().report(std::move(r), steal_n_);
    }

    BenchContext& ctx_;
    const std::string strategy_;
    const Fences fences_;
    const std::size_t n_, steal_n_;
};

void run_deque(BenchContext& ctx, const DequeOptions& o) {
    DequeBench<scheduler::SymmetricFences>{ctx, "chase-lev", {}, o.items, o.items}.run();
#if SETTEE_BENCH_HAS_PROCESS_BARRIER
    if (scheduler::detail::process_barrier_available())
        DequeBench<scheduler::detail::PoolFences>{ctx, "chase-lev-asym", scheduler::detail::PoolFences{true}, o.items,
                                                  std::min(o.items, o.asym_steal_items)}
            .run();
    else
        ctx.reporter().note("no process-wide barrier here (membarrier): chase-lev-asym rows left out");
#endif
}

}  // namespace

void register_deque(CLI::App& app, BenchContext& ctx) {
    auto opts = std::make_shared<DequeOptions>();
    CLI::App* sub = app.add_subcommand("deque", "Chase-Lev deque: owner push/pop, steal and mixed throughput");
    sub->add_option("-n,--items", opts->items, "Items pushed per repetition")
        ->check(CLI::Range(std::size_t{1}, std::size_t{1} << 30))
        ->capture_default_str();
    sub->add_option("--asym-steal-items", opts->asym_steal_items,
                    "Items per steal/mixed repetition with asymmetric fences (each steal is a system call)")
        ->check(CLI::Range(std::size_t{1}, std::size_t{1} << 30))
        ->capture_default_str();
    ctx.add_command(sub, [&ctx, opts] { run_deque(ctx, *opts); });
}

}  // namespace settee::bench
