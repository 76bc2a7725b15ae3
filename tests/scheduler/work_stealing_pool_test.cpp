// tests/scheduler/work_stealing_pool_test.cpp — the work-stealing pool's batch hand-over: tasks
// spawned by one thread and taken by the others in batches from the owner (or singly, when the
// owner does not answer) each run exactly once, with both strategies and both fence policies,
// over 1..32 workers.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>
#include <vector>

#include "settee/scheduler/scheduler.hpp"
#include "test_support.hpp"

using namespace settee::scheduler;
using namespace settee::scheduler::test;

namespace {

struct PoolConfig {
    ExecutorKind kind;
    bool asymmetric;
    unsigned threads;
    [[nodiscard]] Options options() const {
        Options o;
        o.kind = kind;
        o.threads = threads;
        o.asymmetric_fences = asymmetric;
        return o;
    }
};

std::vector<PoolConfig> pool_configs(unsigned min_threads = 1) {
    std::vector<PoolConfig> out;
    for (ExecutorKind s : {ExecutorKind::work_stealing, ExecutorKind::work_stealing_locality})
        for (bool asym : {true, false})
            for (unsigned t : thread_counts())
                if (t >= min_threads) out.push_back({s, asym, t});
    return out;
}

std::string label(const PoolConfig& c) {
    return std::string(to_string(c.kind)) + (c.asymmetric ? "" : "/sym") + " x" + std::to_string(c.threads);
}

// Runs `body` as a job on the pool (a root task forked and joined from this outside thread), so
// what it spawns goes onto a worker's own deque.
template <class F>
void run_on_pool(Executor& exec, F&& body) {
    Task root{exec, [&] { body(); }};
    root.fork();
    root.join();
}

std::size_t count_not_once(const std::vector<std::atomic<std::uint32_t>>& seen) {
    std::size_t bad = 0;
    for (const auto& s : seen) bad += s.load(std::memory_order_relaxed) != 1;
    return bad;
}

std::uint64_t sum_steals(const Executor& exec) {
    std::uint64_t n = 0;
    for (const WorkerStats& w : exec.worker_stats()) n += w.steals;
    return n;
}

std::uint64_t sum_attempts(const Executor& exec) {
    std::uint64_t n = 0;
    for (const WorkerStats& w : exec.worker_stats()) n += w.steal_attempts;
    return n;
}

struct Mark {
    std::atomic<std::uint32_t>* seen;
    void operator()() const noexcept { seen->fetch_add(1, std::memory_order_relaxed); }
};

}  // namespace

TEST_CASE("pool: flat spawn from one worker runs every task exactly once", "[pool][concurrency]") {
    const std::size_t n = scaled(100000) * stress_scale();
    for (const PoolConfig& c : pool_configs()) {
        INFO(label(c));
        auto exec = make_executor(c.options());
        std::vector<std::atomic<std::uint32_t>> seen(n);
        TaskGroup<Mark> group(*exec);  // reused across rounds, as the spawn benchmark does
        // One round when perturbed or under TSan: 20 configurations of 12500 tasks beside a CPU
        // hog took 37 s perturbed (240 s beside two hogs) with three.
        const int rounds = kTsan || kPerturb ? 1 : 3;
        for (int round = 0; round < rounds; ++round) {
            for (auto& s : seen) s.store(0, std::memory_order_relaxed);
            run_on_pool(*exec, [&] {
                for (std::size_t i = 0; i < n; ++i) group.run(Mark{&seen[i]});
                group.wait();
            });
            REQUIRE(count_not_once(seen) == 0);
        }
    }
}

TEST_CASE("pool: flat spawns nested inside stolen tasks run exactly once", "[pool][concurrency]") {
    // Each of `outer` tasks spawns `inner` tasks from whichever worker runs it: several owners
    // answer requests at once, and batches land on workers that are themselves owners.
    const std::size_t outer = 16, inner = scaled(4000);
    for (const PoolConfig& c : pool_configs()) {
        INFO(label(c));
        auto exec = make_executor(c.options());
        std::vector<std::atomic<std::uint32_t>> seen(outer * inner);
        run_on_pool(*exec, [&] {
            struct Spawner {
                Executor* exec;
                std::atomic<std::uint32_t>* seen;
                std::size_t inner;
                void operator()() const {
                    TaskGroup<Mark> g(*exec);
                    for (std::size_t i = 0; i < inner; ++i) g.run(Mark{&seen[i]});
                    g.wait();
                }
            };
            TaskGroup<Spawner> top(*exec);
            for (std::size_t o = 0; o < outer; ++o) top.run(Spawner{exec.get(), &seen[o * inner], inner});
            top.wait();
        });
        REQUIRE(count_not_once(seen) == 0);
    }
}

TEST_CASE("pool: an owner that keeps pushing hands a batch to a thief", "[pool][concurrency]") {
    // The independent truth is the statistics' definition: a single steal counts one attempt
    // and at most one steal, a batch of k counts one attempt and k steals. Steals exceeding
    // attempts can only come from batches. Beside other load the owner is often descheduled
    // while a thief asks (the thief then times out and steals singly for a while), so rounds of
    // spawns repeat until a round shows a batch or 30 s have passed.
    const std::size_t round_tasks = scaled(200000);
    for (const PoolConfig& c : pool_configs(2)) {
        if (c.threads > 4) continue;  // one owner, few thieves: the case the hand-over is for
        INFO(label(c));
        auto exec = make_executor(c.options());
        std::vector<std::atomic<std::uint32_t>> seen(round_tasks);
        bool batched = false;
        int rounds = 0;
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
        while (!batched && std::chrono::steady_clock::now() < deadline) {
            for (auto& s : seen) s.store(0, std::memory_order_relaxed);
            exec->reset_stats();
            run_on_pool(*exec, [&] {
                TaskGroup<Mark> group(*exec);
                for (std::size_t i = 0; i < round_tasks; ++i) group.run(Mark{&seen[i]});
                group.wait();
            });
            batched = sum_steals(*exec) > sum_attempts(*exec);
            ++rounds;
            REQUIRE(count_not_once(seen) == 0);
        }
        INFO("rounds " << rounds);
        // Perturbed, the owner is descheduled at sync points so often that a request may time
        // out for 30 s beside a hog; that build checks the exactly-once REQUIREs above only.
        if (kPerturb && !batched)
            WARN("no batch within 30 s (perturbed)");
        else
            CHECK(batched);
    }
}

TEST_CASE("pool: thieves make progress while the owner runs one long job and never answers", "[pool][concurrency]") {
    // The spawning job pushes its tasks (flush(): the group holds none back) and then spins
    // outside any push or pop until the other workers have run all of them: they must fall back
    // to single steals.
    const std::size_t n = scaled(2000);
    for (const PoolConfig& c : pool_configs(2)) {
        INFO(label(c));
        auto exec = make_executor(c.options());
        std::vector<std::atomic<std::uint32_t>> seen(n);
        std::atomic<std::size_t> ran{0};
        struct Count {
            std::atomic<std::uint32_t>* seen;
            std::atomic<std::size_t>* ran;
            void operator()() const noexcept {
                seen->fetch_add(1, std::memory_order_relaxed);
                ran->fetch_add(1, std::memory_order_release);
            }
        };
        bool all_elsewhere = false;
        run_on_pool(*exec, [&] {
            TaskGroup<Count> group(*exec);
            for (std::size_t i = 0; i < n; ++i) group.run(Count{&seen[i], &ran});
            group.flush();
            const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
            while (ran.load(std::memory_order_acquire) != n && std::chrono::steady_clock::now() < deadline)
                std::this_thread::yield();
            all_elsewhere = ran.load(std::memory_order_acquire) == n;
            group.wait();
        });
        CHECK(all_elsewhere);
        REQUIRE(count_not_once(seen) == 0);
    }
}

TEST_CASE("pool: flat spawn rounds under stress, every task exactly once", "[.stress][pool]") {
    // Long form of the first case: many rounds from one spawner on 2, 4 and 32 workers, the
    // hand-over racing pops, growth and single steals. SETTEE_STRESS_SCALE multiplies the rounds.
    const std::size_t n = scaled(50000), rounds = 20 * stress_scale();
    for (const PoolConfig& c : pool_configs(2)) {
        if (c.threads != 2 && c.threads != 4 && c.threads != 32) continue;
        INFO(label(c));
        auto exec = make_executor(c.options());
        std::vector<std::atomic<std::uint32_t>> seen(n);
        TaskGroup<Mark> group(*exec);
        for (std::size_t round = 0; round < rounds; ++round) {
            for (auto& s : seen) s.store(0, std::memory_order_relaxed);
            run_on_pool(*exec, [&] {
                for (std::size_t i = 0; i < n; ++i) group.run(Mark{&seen[i]});
                group.wait();
            });
            INFO("round " << round);
            REQUIRE(count_not_once(seen) == 0);
        }
    }
}
