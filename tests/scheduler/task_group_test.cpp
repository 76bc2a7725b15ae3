// tests/scheduler/task_group_test.cpp — TaskGroup's batches and split ranges: every task runs
// (and is destroyed) exactly once for group sizes around every batch and chunk edge, reused
// across waits, nested, from outside and inside the pool; tasks that wait for each other get a
// thread each; exceptions come back in run() order after every task ran. Every executor kind,
// 1..32 workers.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "settee/scheduler/scheduler.hpp"
#include "test_support.hpp"

using namespace settee::scheduler;
using namespace settee::scheduler::test;

namespace {


std::size_t count_not_once(const std::vector<std::atomic<std::uint32_t>>& seen, std::size_t n) {
    std::size_t bad = 0;
    for (std::size_t i = 0; i < n; ++i) bad += seen[i].load(std::memory_order_relaxed) != 1;
    return bad;
}

// Marks its index and counts the objects of its type alive, so that a task run twice, never,
// or destroyed twice or never shows.
struct Mark {
    std::atomic<std::uint32_t>* seen;
    std::atomic<std::int64_t>* alive;
    Mark(std::atomic<std::uint32_t>* s, std::atomic<std::int64_t>* a) : seen(s), alive(a) {
        alive->fetch_add(1, std::memory_order_relaxed);
    }
    Mark(const Mark& o) : seen(o.seen), alive(o.alive) { alive->fetch_add(1, std::memory_order_relaxed); }
    Mark& operator=(const Mark&) = delete;
    ~Mark() { alive->fetch_sub(1, std::memory_order_relaxed); }
    void operator()() const noexcept { seen->fetch_add(1, std::memory_order_relaxed); }
};

// Sizes at the edges of the batches (1, 2, 4, ..., 64: they end after 1, 3, 7, 15, 31, 63, 127,
// 191, 255 tasks) and of the 256-task chunks, then a large one.
std::vector<std::size_t> group_sizes() {
    std::vector<std::size_t> s{0, 1, 2, 3, 4, 7, 8, 63, 64, 65, 127, 128, 255, 256, 257, 511, 513, 1000};
    s.push_back(scaled(100000));
    return s;
}

}  // namespace

TEST_CASE("task group: every task runs and is destroyed exactly once, sizes at batch edges", "[task][concurrency]") {
    const std::vector<std::size_t> sizes = group_sizes();
    const std::size_t most = scaled(100000);
    for (const Config& c : all_configs()) {
        INFO(c.label());
        auto exec = make_executor(c.options());
        std::vector<std::atomic<std::uint32_t>> seen(most);
        std::atomic<std::int64_t> alive{0};
        TaskGroup<Mark> group(*exec);  // one group reused for every size and both origins
        for (bool inside : {false, true}) {
            for (std::size_t n : sizes) {
                INFO((inside ? "inside" : "outside") << " the pool, " << n << " tasks");
                for (std::size_t i = 0; i < n; ++i) seen[i].store(0, std::memory_order_relaxed);
                std::size_t pending_before_wait = 0;
                auto spawn = [&] {
                    for (std::size_t i = 0; i < n; ++i) group.run(Mark{&seen[i], &alive});
                    pending_before_wait = group.pending();
                    group.wait();
                };
                if (inside)
                    run_on_pool(*exec, spawn);
                else
                    spawn();
                REQUIRE(pending_before_wait == n);
                REQUIRE(group.pending() == 0);
                REQUIRE(count_not_once(seen, n) == 0);
                REQUIRE(alive.load() == 0);
            }
        }
    }
}

TEST_CASE("task group: groups spawned by the tasks of groups run every leaf exactly once", "[task][concurrency]") {
    // Three levels of fan-out 40 (across several batches), leaves marking their own index. Each
    // inner wait runs inside a unit of the outer group, whose pieces then sit under it.
    constexpr std::size_t fan = 40;
    const std::size_t levels = kTsan || kPerturb ? 2 : 3;
    std::size_t leaves = 1;
    for (std::size_t l = 0; l < levels; ++l) leaves *= fan;
    for (const Config& c : all_configs()) {
        INFO(c.label());
        auto exec = make_executor(c.options());
        std::vector<std::atomic<std::uint32_t>> seen(leaves);
        struct Node {
            Executor* exec;
            std::vector<std::atomic<std::uint32_t>>* seen;
            std::size_t depth, index;
            void operator()() const {
                if (depth == 0) {
                    (*seen)[index].fetch_add(1, std::memory_order_relaxed);
                    return;
                }
                TaskGroup<Node> g(*exec);
                for (std::size_t k = 0; k < fan; ++k) g.run(Node{exec, seen, depth - 1, index * fan + k});
                g.wait();
            }
        };
        for (int round = 0; round < 2; ++round) {
            for (auto& s : seen) s.store(0, std::memory_order_relaxed);
            Node{exec.get(), &seen, levels, 0}();
            REQUIRE(count_not_once(seen, leaves) == 0);
        }
    }
}

TEST_CASE("task group: tasks that wait for each other each get a thread", "[task][concurrency]") {
    // k tasks, k = the executor's thread count; each spins (yielding) until all k have started.
    // If the group kept a submitted task behind a running one (say, in one range run in order),
    // they could never all start: past one deadline shared by all (10 s), each gives up at once,
    // so the check fails instead of hanging, even for tasks that start after it. The pool's k
    // threads include the one waiting (slot 0) or spawning inside it.
    for (const Config& c : all_configs()) {
        if (c.threads < 2) continue;
        for (bool inside : {false, true}) {
            INFO(c.label() << (inside ? ", spawned inside the pool" : ", spawned outside"));
            auto exec = make_executor(c.options());
            const unsigned k = exec->concurrency();
            std::atomic<unsigned> started{0}, gave_up{0};
            const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
            struct Rendezvous {
                std::atomic<unsigned>* started;
                std::atomic<unsigned>* gave_up;
                unsigned k;
                std::chrono::steady_clock::time_point deadline;
                void operator()() const {
                    started->fetch_add(1);
                    while (started->load() < k) {
                        if (std::chrono::steady_clock::now() > deadline) {
                            gave_up->fetch_add(1);
                            return;
                        }
                        std::this_thread::yield();
                    }
                }
            };
            auto spawn = [&] {
                TaskGroup<Rendezvous> group(*exec);
                for (unsigned i = 0; i < k; ++i) group.run(Rendezvous{&started, &gave_up, k, deadline});
                group.wait();
            };
            if (inside)
                run_on_pool(*exec, spawn);
            else
                spawn();
            CHECK(started.load() == k);
            CHECK(gave_up.load() == 0);
        }
    }
}

TEST_CASE("task group: flush() lets other threads take every task before wait()", "[task][concurrency]") {
    // The spawner runs n tasks, flushes, then spins outside the group until the other threads
    // ran all of them; without flush() up to kMaxBatch - 1 of them would wait for wait().
    const std::size_t n = 1000;
    for (const Config& c : all_configs()) {
        if (c.threads < 2) continue;
        INFO(c.label());
        auto exec = make_executor(c.options());
        std::atomic<std::size_t> ran{0};
        struct Count {
            std::atomic<std::size_t>* ran;
            void operator()() const noexcept { ran->fetch_add(1, std::memory_order_relaxed); }
        };
        bool all_elsewhere = false;
        run_on_pool(*exec, [&] {
            TaskGroup<Count> group(*exec);
            for (std::size_t i = 0; i < n; ++i) group.run(Count{&ran});
            group.flush();
            const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
            while (ran.load(std::memory_order_relaxed) != n && std::chrono::steady_clock::now() < deadline)
                std::this_thread::yield();
            all_elsewhere = ran.load(std::memory_order_relaxed) == n;
            group.wait();
        });
        CHECK(all_elsewhere);
        CHECK(ran.load() == n);
    }
}

TEST_CASE("task group: the first exception in run() order comes back after every task ran", "[task][concurrency]") {
    // Throwing tasks in different batches and chunks (and two neighbours, likely one range).
    const std::size_t n = 3000;
    const std::vector<std::size_t> throwing{2999, 5, 6, 300, 1024, 70};
    const std::size_t first = 5;
    for (const Config& c : all_configs()) {
        INFO(c.label());
        auto exec = make_executor(c.options());
        std::vector<std::atomic<std::uint32_t>> seen(n);
        struct Body {
            std::atomic<std::uint32_t>* seen;
            std::size_t index;
            bool fail;
            void operator()() const {
                seen->fetch_add(1, std::memory_order_relaxed);
                if (fail) throw std::runtime_error("task " + std::to_string(index));
            }
        };
        TaskGroup<Body> group(*exec);
        for (int round = 0; round < 2; ++round) {
            for (auto& s : seen) s.store(0, std::memory_order_relaxed);
            const bool with_errors = round == 0;  // the second round must not rethrow the first's
            auto spawn = [&] {
                for (std::size_t i = 0; i < n; ++i) {
                    bool fail = false;
                    for (std::size_t t : throwing) fail = fail || (with_errors && t == i);
                    group.run(Body{&seen[i], i, fail});
                }
                group.wait();
            };
            if (with_errors)
                CHECK_THROWS_WITH(spawn(), "task " + std::to_string(first));
            else
                CHECK_NOTHROW(spawn());
            REQUIRE(count_not_once(seen, n) == 0);
        }
    }
}
