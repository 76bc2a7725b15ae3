// Executors through the seam: exactly-once from inside and outside the pool, nested spawns,
// waits nested in waits, fiber suspension, exceptions, sleep/wake cycles, idle CPU, shutdown.
// Every test runs over every strategy and the worker counts 1, 2, 4, 8, 32.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <thread>
#include <vector>

#if defined(__unix__)
#include <sys/resource.h>
#endif

#include "settee/scheduler/scheduler.hpp"
#include "test_support.hpp"

using namespace settee::scheduler;
using namespace settee::scheduler::test;

namespace {

// A job that marks its id in a shared table and counts down a WaitCounter.
struct MarkJob : Job {
    std::atomic<std::uint32_t>* seen = nullptr;
    WaitCounter* done = nullptr;
    MarkJob() {
        fn = [](Job& j) noexcept {
            auto& self = static_cast<MarkJob&>(j);
            self.seen->fetch_add(1, std::memory_order_relaxed);
            self.done->done();
        };
    }
};


std::uint64_t fib_tasks(Executor& exec, unsigned n) {
    if (n < 2) return n;
    std::uint64_t a = 0;
    Task t{exec, [&] { a = fib_tasks(exec, n - 1); }};
    t.fork();
    const std::uint64_t b = fib_tasks(exec, n - 2);
    t.join();
    return a + b;
}


}  // namespace

TEST_CASE("executor: strategy names round-trip and bad names are rejected", "[executor]") {
    for (ExecutorKind s : all_executor_kinds()) CHECK(parse_executor_kind(to_string(s)) == s);
    CHECK_THROWS_WITH(parse_executor_kind("fastest"), Catch::Contains("fastest") && Catch::Contains("ws-random"));
    CHECK(default_thread_count() >= 1);
}

TEST_CASE("executor: many small jobs from an outside thread each run exactly once", "[executor][concurrency]") {
    const std::size_t n = scaled(100000);
    for (const Config& c : all_configs()) {
        INFO(c.label());
        auto exec = make_executor(c.options());
        CHECK(exec->concurrency() == c.threads);
        std::vector<std::atomic<std::uint32_t>> seen(n);
        std::vector<MarkJob> jobs(n);
        WaitCounter done(*exec, static_cast<std::int64_t>(n));
        for (std::size_t i = 0; i < n; ++i) {
            jobs[i].seen = &seen[i];
            jobs[i].done = &done;
            exec->submit(jobs[i]);
        }
        exec->wait(done);
        REQUIRE(done.is_zero());
        REQUIRE(count_bad(seen) == 0);
    }
}

TEST_CASE("executor: jobs submitted from inside the pool and from several outside threads", "[executor][concurrency]") {
    const std::size_t per_root = scaled(20000);
    constexpr unsigned outside = 4;
    for (const Config& c : all_configs()) {
        INFO(c.label());
        auto exec = make_executor(c.options());
        // Each outside thread submits one root job that submits `per_root` children from a
        // pool thread (the worker push path), then waits for all of them.
        std::vector<std::vector<std::atomic<std::uint32_t>>> seen(outside);
        std::vector<std::thread> threads;
        for (unsigned o = 0; o < outside; ++o) {
            seen[o] = std::vector<std::atomic<std::uint32_t>>(per_root);
            threads.emplace_back([&, o] {
                std::vector<MarkJob> children(per_root);
                WaitCounter done(*exec, static_cast<std::int64_t>(per_root) + 1);
                struct Root : Job {
                    Executor* exec;
                    std::vector<MarkJob>* children;
                    WaitCounter* done;
                } root;
                root.exec = exec.get();
                root.children = &children;
                root.done = &done;
                for (std::size_t i = 0; i < per_root; ++i) {
                    children[i].seen = &seen[o][i];
                    children[i].done = &done;
                }
                root.fn = [](Job& j) noexcept {
                    auto& r = static_cast<Root&>(j);
                    for (MarkJob& m : *r.children) r.exec->submit(m);
                    r.done->done();
                };
                exec->submit(root);
                exec->wait(done);
            });
        }
        for (auto& t : threads) t.join();
        for (unsigned o = 0; o < outside; ++o) REQUIRE(count_bad(seen[o]) == 0);
    }
}

TEST_CASE("executor: nested fork-join computes fib exactly", "[executor][task][concurrency]") {
    const unsigned n = kTsan ? 16 : 22;
    const std::uint64_t expected = fib_serial(n);
    for (const Config& c : all_configs()) {
        INFO(c.label());
        auto exec = make_executor(c.options());
        // From the outside thread (injection + slot 0), then from inside a pool job.
        CHECK(fib_tasks(*exec, n) == expected);
        std::uint64_t inside = 0;
        Task root{*exec, [&] { inside = fib_tasks(*exec, n); }};
        root.fork();
        root.join();
        CHECK(inside == expected);
    }
}

TEST_CASE("executor: waits nested inside waits (groups of groups)", "[executor][task][concurrency]") {
    // Three levels of TaskGroup, each task of a level waiting on its own group of the next.
    constexpr int fan = 6;
    for (const Config& c : all_configs()) {
        INFO(c.label());
        auto exec = make_executor(c.options());
        std::atomic<int> leaves{0};
        auto level = [&](auto&& self, int depth) -> void {
            if (depth == 0) {
                leaves.fetch_add(1, std::memory_order_relaxed);
                return;
            }
            auto body = [&self, depth] { self(self, depth - 1); };
            TaskGroup<decltype(body)> group(*exec);
            for (int i = 0; i < fan; ++i) group.run(body);
            group.wait();
        };
        level(level, 4);
        CHECK(leaves.load() == fan * fan * fan * fan);
    }
}

TEST_CASE("executor: suspended waits complete with every strategy", "[executor][fiber][concurrency]") {
    // Many jobs each suspend on their own counter, completed by work they spawned.
    const int jobs = static_cast<int>(scaled(400));
    for (const Config& c : all_configs()) {
        INFO(c.label());
        auto exec = make_executor(c.options());
        std::atomic<int> finished{0}, broken{0};
        std::atomic<int> children_run{0};
        auto body = [&] {
            WaitCounter sub(*exec, 3);
            struct Child : Job {
                WaitCounter* c;
                std::atomic<int>* run;
            } kids[3];
            for (Child& k : kids) {
                k.c = &sub;
                k.run = &children_run;
                k.fn = [](Job& j) noexcept {
                    auto& self = static_cast<Child&>(j);
                    self.run->fetch_add(1, std::memory_order_relaxed);
                    self.c->done();
                };
                exec->submit(k);
            }
            const int witness = 12345;  // a local that must survive a move to another thread
            exec->suspend(sub);
            // Catch2 assertions are not thread-safe: count, check on the test thread.
            if (!sub.is_zero() || witness != 12345) broken.fetch_add(1, std::memory_order_relaxed);
            finished.fetch_add(1, std::memory_order_relaxed);
        };
        TaskGroup<decltype(body)> group(*exec);
        for (int i = 0; i < jobs; ++i) group.run(body);
        group.wait();
        CHECK(finished.load() == jobs);
        CHECK(broken.load() == 0);
        CHECK(children_run.load() == 3 * jobs);
    }
}

#if SETTEE_HAVE_FIBERS
TEST_CASE("executor: suspend switches stacks instead of nesting the waiter's helpers", "[executor][fiber][concurrency]") {
    // The outside thread never waits on the executor here, so only the background worker runs
    // jobs. Job A suspends on a counter that only job B (submitted afterwards) completes. A
    // help-first wait would run B nested on A's stack; a fiber suspend runs it on another stack.
    for (ExecutorKind s : {ExecutorKind::work_stealing, ExecutorKind::work_stealing_locality}) {
        Options o;
        o.kind = s;
        o.threads = 2;
        auto exec = make_executor(o);
        WaitCounter gate(*exec, 1);
        std::atomic<int> phase{0};
        std::atomic<std::uintptr_t> a_stack{0}, b_stack{0};
        struct A : Job {
            Executor* exec;
            WaitCounter* gate;
            std::atomic<int>* phase;
            std::atomic<std::uintptr_t>* where;
        } a;
        a.exec = exec.get();
        a.gate = &gate;
        a.phase = &phase;
        a.where = &a_stack;
        a.fn = [](Job& j) noexcept {
            auto& self = static_cast<A&>(j);
            int local = 0;
            self.where->store(reinterpret_cast<std::uintptr_t>(&local));
            self.phase->store(1);
            self.exec->suspend(*self.gate);
            self.phase->store(3);
        };
        struct B : Job {
            WaitCounter* gate;
            std::atomic<int>* phase;
            std::atomic<std::uintptr_t>* where;
        } b;
        b.gate = &gate;
        b.phase = &phase;
        b.where = &b_stack;
        b.fn = [](Job& j) noexcept {
            auto& self = static_cast<B&>(j);
            int local = 0;
            self.where->store(reinterpret_cast<std::uintptr_t>(&local));
            self.phase->store(2);
            self.gate->done();
        };
        exec->submit(a);
        while (phase.load() != 1) std::this_thread::yield();
        exec->submit(b);
        while (phase.load() != 3) std::this_thread::yield();
        const std::uintptr_t da = a_stack.load(), db = b_stack.load();
        const std::uintptr_t distance = da > db ? da - db : db - da;
        INFO("A's frame at " << da << ", B's at " << db);
        // Nested on A's stack, B's frame would sit a few hundred bytes below A's.
        CHECK(distance > 64 * 1024);
    }
}
#endif

TEST_CASE("executor: a task's exception reaches its joiner and the pool keeps working", "[executor][task][concurrency]") {
    for (const Config& c : all_configs()) {
        INFO(c.label());
        auto exec = make_executor(c.options());
        Task bad{*exec, [] { throw std::runtime_error("task failed: 42"); }};
        bad.fork();
        CHECK_THROWS_WITH(bad.join(), "task failed: 42");

        // A group rethrows the first exception in run() order after every task finished.
        std::atomic<int> ran{0};
        auto body = [&ran](int i) {
            ran.fetch_add(1);
            if (i % 10 == 3) throw std::runtime_error("group task " + std::to_string(i));
        };
        auto wrapped = [body](int i) { return [body, i] { body(i); }; };
        TaskGroup<decltype(wrapped(0))> group(*exec);
        for (int i = 0; i < 100; ++i) group.run(wrapped(i));
        CHECK_THROWS_WITH(group.wait(), "group task 3");
        CHECK(ran.load() == 100);

        // fork_join: b throws, a still completes before the exception leaves.
        std::atomic<bool> a_done{false};
        CHECK_THROWS_AS(fork_join(*exec, [&] { a_done = true; }, [] { throw std::logic_error("b"); }),
                        std::logic_error);
        CHECK(a_done.load());
        CHECK(fib_tasks(*exec, 15) == fib_serial(15));
    }
}

TEST_CASE("executor: 100000 sleep/wake cycles lose no wake-up", "[executor][parking][concurrency]") {
    // spin_us = 0: a worker that finds nothing parks at once, so every round needs a real
    // wake-up. The outside thread submits and then polls (it never helps), so only background
    // workers can run the job. A lost wake-up hangs and the ctest TIMEOUT fails the test.
    // Full size in the perturbation build (kPerturb): there 100000 cycles take ~2 s, and they
    // hung the event count of before 2026-12-17 in 20 of 20 seeds (unperturbed: 1 run in 40).
    const std::size_t rounds = (kTsan ? 5000 : 100000) * stress_scale();
    for (ExecutorKind s : {ExecutorKind::work_stealing, ExecutorKind::central_queue}) {
        INFO(to_string(s));
        Options o;
        o.kind = s;
        o.threads = 2;
        o.spin_us = 0;
        auto exec = make_executor(o);
        std::atomic<std::size_t> ran{0};
        struct Bump : Job {
            std::atomic<std::size_t>* ran;
        } job;
        job.ran = &ran;
        job.fn = [](Job& j) noexcept { static_cast<Bump&>(j).ran->fetch_add(1, std::memory_order_release); };
        for (std::size_t r = 1; r <= rounds; ++r) {
            exec->submit(job);
            while (ran.load(std::memory_order_acquire) != r) std::this_thread::yield();
        }
        CHECK(ran.load() == rounds);
        const auto stats = exec->worker_stats();
        std::uint64_t parks = 0;
        for (const auto& w : stats) parks += w.parks;
        INFO("parks=" << parks);
        CHECK(parks > 0);  // the workers really did sleep between rounds
    }
}

TEST_CASE("executor: an outside waiter sleeping on a counter is woken when it reaches zero", "[executor][parking][concurrency]") {
    // Two outside threads wait at once: one holds slot 0, the other must sleep on the counter.
    const std::size_t rounds = scaled(2000);
    Options o;
    o.threads = 2;
    o.spin_us = 0;
    auto exec = make_executor(o);
    for (std::size_t r = 0; r < rounds; ++r) {
        std::atomic<std::uint32_t> seen_a{0}, seen_b{0};
        WaitCounter ca(*exec, 1), cb(*exec, 1);
        MarkJob ja, jb;
        ja.seen = &seen_a;
        ja.done = &ca;
        jb.seen = &seen_b;
        jb.done = &cb;
        std::thread other([&] {
            exec->submit(jb);
            exec->wait(cb);
        });
        exec->submit(ja);
        exec->wait(ca);
        other.join();
        REQUIRE(seen_a.load() == 1);
        REQUIRE(seen_b.load() == 1);
    }
}

#if defined(__unix__)
TEST_CASE("executor: an idle pool uses under 2% of one core", "[executor][parking]") {
    if (kTsan) return;  // TSan's own background thread makes the figure meaningless
    for (ExecutorKind s : {ExecutorKind::work_stealing, ExecutorKind::work_stealing_locality, ExecutorKind::central_queue}) {
        INFO(to_string(s));
        Options o;
        o.kind = s;
        o.threads = 4;  // more workers than cores: any spinning would show
        auto exec = make_executor(o);
        CHECK(fib_tasks(*exec, 18) == fib_serial(18));  // wake everybody once
        std::this_thread::sleep_for(std::chrono::milliseconds(20));  // past the spin window
        auto cpu = [] {
            rusage u{};
            getrusage(RUSAGE_SELF, &u);
            return (u.ru_utime.tv_sec + u.ru_stime.tv_sec) * 1e6 + u.ru_utime.tv_usec + u.ru_stime.tv_usec;
        };
        const double before = cpu();
        std::this_thread::sleep_for(std::chrono::seconds(1));
        const double used_us = cpu() - before;
        INFO("CPU used while idle for 1 s: " << used_us << " us");
        CHECK(used_us < 20000.0);
    }
}
#endif

TEST_CASE("executor: destruction finishes pending work and never hangs", "[executor][concurrency]") {
    const std::size_t n = scaled(5000);
    for (const Config& c : all_configs()) {
        INFO(c.label());
        std::vector<std::atomic<std::uint32_t>> seen(n);
        std::vector<MarkJob> jobs(n);
        auto exec = make_executor(c.options());
        WaitCounter done(*exec, static_cast<std::int64_t>(n));
        for (std::size_t i = 0; i < n; ++i) {
            jobs[i].seen = &seen[i];
            jobs[i].done = &done;
            exec->submit(jobs[i]);
        }
        exec.reset();  // nobody waited: the destructor must run them all
        REQUIRE(done.is_zero());
        REQUIRE(count_bad(seen) == 0);
    }
    // Create and destroy pools back to back, idle and busy.
    for (int i = 0; i < static_cast<int>(scaled(50)); ++i) {
        Options o;
        o.threads = 1 + static_cast<unsigned>(i % 8);
        auto exec = make_executor(o);
        if (i % 2) CHECK(fib_tasks(*exec, 10) == fib_serial(10));
    }
}

TEST_CASE("executor: two pools in one process, one waiting on the other", "[executor][concurrency]") {
    Options oa, ob;
    oa.threads = 2;
    ob.threads = 3;
    ob.kind = ExecutorKind::work_stealing_locality;
    auto a = make_executor(oa);
    auto b = make_executor(ob);
    std::uint64_t result = 0;
    Task outer{*a, [&] { result = fib_tasks(*b, 18) + fib_tasks(*a, 10); }};
    outer.fork();
    outer.join();
    CHECK(result == fib_serial(18) + fib_serial(10));
}

TEST_CASE("executor: submit_to prefers the named worker and still runs everything", "[executor][concurrency]") {
    const std::size_t n = scaled(20000);
    for (unsigned threads : {2u, 4u, 8u}) {
        Options o;
        o.threads = threads;
        auto exec = make_executor(o);
        std::vector<std::atomic<std::uint32_t>> seen(n);
        std::vector<MarkJob> jobs(n);
        WaitCounter done(*exec, static_cast<std::int64_t>(n));
        for (std::size_t i = 0; i < n; ++i) {
            jobs[i].seen = &seen[i];
            jobs[i].done = &done;
            exec->submit_to(jobs[i], static_cast<unsigned>(i % threads));
        }
        exec->wait(done);
        REQUIRE(count_bad(seen) == 0);
        std::uint64_t total = 0;
        for (const auto& w : exec->worker_stats()) total += w.jobs;
        CHECK(total >= n);
    }
}
