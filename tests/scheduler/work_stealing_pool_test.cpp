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


std::size_t count_not_once(const std::vector<std::atomic<std::uint32_t>>& seen) {
    std::size_t bad = 0;
    for (const auto& s : seen) bad += s.load(std::memory_order_relaxed) != 1;
    return bad;
}

struct SeenMark {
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
        TaskGroup<SeenMark> group(*exec);  // reused across rounds, as the spawn benchmark does
        // One round when perturbed or under TSan: 20 configurations of 12500 tasks beside a CPU
        // hog took 37 s perturbed (240 s beside two hogs) with three.
        const int rounds = kTsan || kPerturb ? 1 : 3;
        for (int round = 0; round < rounds; ++round) {
            for (auto& s : seen) s.store(0, std::memory_order_relaxed);
            run_on_pool(*exec, [&] {
                for (std::size_t i = 0; i < n; ++i) group.run(SeenMark{&seen[i]});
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
                    TaskGroup<SeenMark> g(*exec);
                    for (std::size_t i = 0; i < inner; ++i) g.run(SeenMark{&seen[i]});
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
    // The independent truth is the order in which a thief runs the tasks. A thief gets a job
    // by a single steal, which takes the oldest job of a deque, or from a batch: the newest of
    // the batch at once, the others pushed on its own deque and popped newest first. The tasks
    // here spawn nothing, so two tasks that one thief runs back to back with indices i, then
    // i - 1 (the later one older) can only come from a batch. (Counting steals against
    // attempts, as this test did before, misses batches whenever failed attempts and timed-out
    // requests outnumber the batches' extra steals.)
    //
    // A thief asks only a deque of kBatchFrom jobs or more, and only an owner that answers
    // within kAnswerWaitNs (at a push or between jobs; not while wait() takes its own jobs back)
    // hands a batch. Left to chance (one owner spawning as fast as it can) the deque seldom
    // grows that long before the thieves drain it, and a thief descheduled for a tick misses
    // the whole spawn: a CI run under Wine, 4 workers on 2 cores, went 30 s without a batch. So
    // each round sets the scene: the thieves are first held in one blocker job each while the
    // owner pushes `ahead` single jobs (each task flushed on its own: a TaskGroup left to itself
    // submits up to kMaxBatch tasks per job); then the owner releases them and goes on pushing
    // for 200 ms or until `most` tasks are out, so every thief finds a long deque and an owner in
    // its push loop. Beside other load the owner can still be descheduled while a thief asks
    // (the thief then times out and steals singly for a while), so rounds repeat until one
    // shows a batch or 30 s have passed.
    struct Blocker {
        std::atomic<unsigned>* started;
        const std::atomic<bool>* release;
        void operator()() const noexcept {
            started->fetch_add(1, std::memory_order_relaxed);
            while (!release->load(std::memory_order_relaxed)) std::this_thread::yield();
        }
    };
    // Each worker appends to its own log (one job at a time per worker: no two writers).
    struct Logged {
        Executor* exec;
        std::vector<std::vector<std::uint32_t>>* logs;
        std::atomic<std::uint32_t>* seen;
        std::uint32_t index;
        void operator()() const noexcept {
            seen->fetch_add(1, std::memory_order_relaxed);
            (*logs)[static_cast<std::size_t>(exec->current_worker())].push_back(index);
        }
    };
    const std::size_t ahead = 1024, most = ahead + scaled(1000000);
    for (const PoolConfig& c : pool_configs(2)) {
        if (c.threads > 4) continue;  // one owner, few thieves: the case the hand-over is for
        INFO(label(c));
        auto exec = make_executor(c.options());
        std::vector<std::atomic<std::uint32_t>> seen(most);
        std::vector<std::vector<std::uint32_t>> logs(c.threads);
        for (auto& l : logs) l.reserve(most);  // push_back never allocates inside a job
        bool batched = false, all_held = true;
        int rounds = 0;
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
        while (!batched && std::chrono::steady_clock::now() < deadline) {
            for (auto& s : seen) s.store(0, std::memory_order_relaxed);
            for (auto& l : logs) l.clear();
            int owner = -1;
            std::size_t pushed = 0;
            run_on_pool(*exec, [&] {
                owner = exec->current_worker();
                std::atomic<unsigned> started{0};
                std::atomic<bool> release{false};
                const unsigned thieves = c.threads - 1;
                TaskGroup<Blocker> blockers(*exec);
                for (unsigned t = 0; t < thieves; ++t) {
                    blockers.run(Blocker{&started, &release});
                    blockers.flush();
                }
                // Wait for every thief to hold a blocker; past 10 s go on regardless (the owner
                // then runs the rest itself in wait(), after the release).
                const auto held_by = std::chrono::steady_clock::now() + std::chrono::seconds(10);
                while (started.load(std::memory_order_relaxed) < thieves && std::chrono::steady_clock::now() < held_by)
                    std::this_thread::yield();
                all_held = all_held && started.load(std::memory_order_relaxed) == thieves;
                TaskGroup<Logged> group(*exec);
                std::chrono::steady_clock::time_point stop_by;
                for (; pushed < most; ++pushed) {
                    if (pushed == ahead) {
                        release.store(true, std::memory_order_relaxed);
                        stop_by = std::chrono::steady_clock::now() + std::chrono::milliseconds(200);
                    }
                    if (pushed > ahead && pushed % 1024 == 0 && std::chrono::steady_clock::now() > stop_by) break;
                    group.run(Logged{exec.get(), &logs, &seen[pushed], static_cast<std::uint32_t>(pushed)});
                    group.flush();
                }
                group.wait();
                blockers.wait();
            });
            ++rounds;
            // Every task pushed ran once; none other ran.
            std::size_t wrong = 0;
            for (std::size_t i = 0; i < most; ++i) wrong += seen[i].load(std::memory_order_relaxed) != (i < pushed ? 1u : 0u);
            REQUIRE(wrong == 0);
            REQUIRE(owner >= 0);
            for (std::size_t w = 0; w < logs.size() && !batched; ++w) {
                if (static_cast<int>(w) == owner) continue;
                const std::vector<std::uint32_t>& l = logs[w];
                for (std::size_t k = 1; k < l.size() && !batched; ++k) batched = l[k] + 1 == l[k - 1];
            }
        }
        INFO("rounds " << rounds << (all_held ? "" : ", in some the thieves did not all take a blocker within 10 s"));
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
        TaskGroup<SeenMark> group(*exec);
        for (std::size_t round = 0; round < rounds; ++round) {
            for (auto& s : seen) s.store(0, std::memory_order_relaxed);
            run_on_pool(*exec, [&] {
                for (std::size_t i = 0; i < n; ++i) group.run(SeenMark{&seen[i]});
                group.wait();
            });
            INFO("round " << round);
            REQUIRE(count_not_once(seen) == 0);
        }
    }
}
