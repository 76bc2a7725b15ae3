// The central-queue executor's bounded helping (central_queue_executor.hpp): deep fork-join
// recursions (fib, skynet, nqueens, a chain deeper than the level queues) complete with correct
// results, every job runs exactly once, and the number of executor-run jobs nested on one thread
// never exceeds the bound the level rule promises. Waits on work that is not the waiter's own
// (a job waiting for a job submitted after it) still complete: the all-stuck rescue.
// Worker counts 1, 2, 4, 8 and an oversubscribed 32.
#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>
#include <utility>
#include <vector>

#include "settee/scheduler/scheduler.hpp"
#include "test_support.hpp"

using namespace settee::scheduler;
using namespace settee::scheduler::test;

namespace {

/// Executor-run Spawn frames currently on this thread's stack (a job run inline after
/// try_take_back is not counted: it is a plain call, not a helped job).
thread_local unsigned t_nested = 0;

/// The deepest t_nested seen by any thread.
struct DepthProbe {
    std::atomic<unsigned> max{0};
    void note(unsigned depth) noexcept {
        unsigned seen = max.load(std::memory_order_relaxed);
        while (depth > seen && !max.compare_exchange_weak(seen, depth, std::memory_order_relaxed)) {
        }
    }
};

/// Fork-join frame shaped like settee's Task (fork = submit, join = take back or wait), whose
/// executor-run path counts its nesting on the running thread.
template <class F>
class Spawn : private Job {
public:
    Spawn(Executor& exec, DepthProbe& probe, F f) : exec_(exec), pending_(exec), probe_(&probe), f_(std::move(f)) {
        fn = &run;
    }
    Spawn(const Spawn&) = delete;
    Spawn& operator=(const Spawn&) = delete;

    void fork() noexcept {
        pending_.reset(1);
        exec_.submit(*this);
    }
    /// take_back = false skips try_take_back: the job then always runs through the executor.
    void join(bool take_back = true) noexcept {
        if (take_back && exec_.try_take_back(*this)) {
            f_();
            return;
        }
        exec_.wait(pending_);
    }

private:
    static void run(Job& j) noexcept {
        auto& self = static_cast<Spawn&>(j);
        self.probe_->note(++t_nested);
        self.f_();
        --t_nested;
        self.pending_.done();  // last access to self: the joiner may return right after
    }

    Executor& exec_;
    WaitCounter pending_;
    DepthProbe* probe_;
    F f_;
};

struct Ctx {
    Executor& exec;
    DepthProbe& probe;
    std::atomic<std::uint64_t>& calls;  // every call of the recursion, counted once
};


std::uint64_t fib(Ctx& c, unsigned n) {
    c.calls.fetch_add(1, std::memory_order_relaxed);
    if (n < 2) return n;
    std::uint64_t a = 0;
    Spawn s{c.exec, c.probe, [&c, &a, n] { a = fib(c, n - 1); }};
    s.fork();
    const std::uint64_t b = fib(c, n - 2);
    s.join();
    return a + b;
}

/// skynet: a 10-way tree of the given depth; leaf i (in 0..10^depth) returns i and marks seen[i].
std::uint64_t skynet(Ctx& c, std::vector<std::atomic<std::uint32_t>>& seen, std::uint64_t first, unsigned depth) {
    c.calls.fetch_add(1, std::memory_order_relaxed);
    if (depth == 0) {
        seen[first].fetch_add(1, std::memory_order_relaxed);
        return first;
    }
    std::uint64_t width = 1;
    for (unsigned i = 1; i < depth; ++i) width *= 10;
    std::uint64_t sums[10] = {};
    auto body = [&](unsigned k) { sums[k] = skynet(c, seen, first + k * width, depth - 1); };
    struct Child {
        decltype(body)* b;
        unsigned k;
        void operator()() const { (*b)(k); }
    };
    std::vector<std::unique_ptr<Spawn<Child>>> kids;
    kids.reserve(10);
    for (unsigned k = 0; k < 10; ++k) {
        kids.push_back(std::make_unique<Spawn<Child>>(c.exec, c.probe, Child{&body, k}));
        kids.back()->fork();
    }
    for (unsigned k = 10; k-- > 0;) kids[k]->join();  // newest first, as TaskGroup does
    std::uint64_t total = 0;
    for (std::uint64_t s : sums) total += s;
    return total;
}

bool queen_ok(const int* cols, int row, int col) {
    for (int r = 0; r < row; ++r)
        if (cols[r] == col || cols[r] - col == r - row || cols[r] - col == row - r) return false;
    return true;
}

/// Solutions of n-queens below the placement cols[0..row); one spawned job per valid column.
std::uint64_t nqueens(Ctx& c, int n, int row, const int* cols) {
    c.calls.fetch_add(1, std::memory_order_relaxed);
    if (row == n) return 1;
    struct Child {
        Ctx* c;
        int n, row;
        int cols[16];
        std::uint64_t* out;
        void operator()() const { *out = nqueens(*c, n, row + 1, cols); }
    };
    std::uint64_t found[16] = {};
    std::vector<std::unique_ptr<Spawn<Child>>> kids;
    for (int col = 0; col < n; ++col) {
        if (!queen_ok(cols, row, col)) continue;
        Child ch{&c, n, row, {}, &found[col]};
        std::copy(cols, cols + row, ch.cols);
        ch.cols[row] = col;
        kids.push_back(std::make_unique<Spawn<Child>>(c.exec, c.probe, ch));
        kids.back()->fork();
    }
    for (std::size_t k = kids.size(); k-- > 0;) kids[k]->join();
    std::uint64_t total = 0;
    for (int col = 0; col < n; ++col) total += found[col];
    return total;
}

/// Brute force, no executor: solutions and calls of the same recursion.
void nqueens_serial(int n, int row, int* cols, std::uint64_t& solutions, std::uint64_t& calls) {
    ++calls;
    if (row == n) {
        ++solutions;
        return;
    }
    for (int col = 0; col < n; ++col) {
        if (!queen_ok(cols, row, col)) continue;
        cols[row] = col;
        nqueens_serial(n, row + 1, cols, solutions, calls);
    }
}

/// A chain `links` long: each link submits the rest of the chain, computes fib(leaf) with
/// fork-join meanwhile, then waits for the rest without taking it back, so every link runs one
/// level deeper than the one before: levels go past the executor's 64 level queues into its
/// catch-all, whose waits must pick out entries deeper than themselves.
std::uint64_t chain(Ctx& c, std::vector<std::atomic<std::uint32_t>>& seen, unsigned link, unsigned leaf) {
    seen[link].fetch_add(1, std::memory_order_relaxed);
    if (link == 0) return fib(c, leaf);
    std::uint64_t rest = 0;
    Spawn s{c.exec, c.probe, [&] { rest = chain(c, seen, link - 1, leaf); }};
    s.fork();
    const std::uint64_t here = fib(c, leaf);
    s.join(/*take_back=*/false);
    return rest + here;
}


Options central(unsigned threads) {
    Options o;
    o.kind = ExecutorKind::central_queue;
    o.threads = threads;
    return o;
}

}  // namespace

// Nesting bounds used below. A job's level is one more than the level of the job running on
// the thread that submitted it (0 outside any job), and a thread only helps with jobs of a
// greater level than the one it waits in, so the executor-run jobs on one thread's stack have
// strictly increasing levels: at most the greatest level. In fib(n) started from outside, a
// level-k job computes fib(m) with m <= n - k and fork()s only when m >= 2, so levels stop at
// n - 1. skynet(depth) submits its leaves at level `depth`; nqueens(n) at most at n.

TEST_CASE("central queue: fib(32) on every worker count, nesting bounded by the recursion depth",
          "[central][task][concurrency]") {
    // Perturbed, fib(32) took 8-13 s, 53-58 s beside a CPU hog; fib(26) is 18x fewer calls and
    // still nests 25 deep.
    const unsigned n = kTsan ? 20 : kPerturb ? 26 : 32;
    const std::uint64_t expected = fib_serial(n);
    const std::uint64_t expected_calls = 2 * fib_serial(n + 1) - 1;
    for (unsigned threads : thread_counts()) {
        INFO("central x" << threads);
        auto exec = make_executor(central(threads));
        DepthProbe probe;
        std::atomic<std::uint64_t> calls{0};
        Ctx c{*exec, probe, calls};
        CHECK(fib(c, n) == expected);
        CHECK(calls.load() == expected_calls);
        CHECK(probe.max.load() <= n - 1);
        // The same from inside a pool job (its children start one level deeper).
        DepthProbe inner_probe;
        std::atomic<std::uint64_t> inner_calls{0};
        Ctx ic{*exec, inner_probe, inner_calls};
        std::uint64_t inside = 0;
        Spawn root{*exec, inner_probe, [&] { inside = fib(ic, n - 2); }};
        root.fork();
        root.join();
        CHECK(inside == fib_serial(n - 2));
        CHECK(inner_calls.load() == 2 * fib_serial(n - 1) - 1);
        CHECK(inner_probe.max.load() <= n - 2);
    }
}

TEST_CASE("central queue: fib through the library's Task", "[central][task][concurrency]") {
    const unsigned n = kTsan ? 18 : 27;
    auto fib_tasks = [](auto&& self, Executor& exec, unsigned k) -> std::uint64_t {
        if (k < 2) return k;
        std::uint64_t a = 0;
        Task t{exec, [&] { a = self(self, exec, k - 1); }};
        t.fork();
        const std::uint64_t b = self(self, exec, k - 2);
        t.join();
        return a + b;
    };
    for (unsigned threads : thread_counts()) {
        INFO("central x" << threads);
        auto exec = make_executor(central(threads));
        CHECK(fib_tasks(fib_tasks, *exec, n) == fib_serial(n));
    }
}

TEST_CASE("central queue: skynet leaves each run once, nesting bounded by the tree depth",
          "[central][task][concurrency]") {
    const unsigned depth = kTsan ? 4 : 6;
    std::uint64_t leaves = 1;
    for (unsigned i = 0; i < depth; ++i) leaves *= 10;
    for (unsigned threads : thread_counts()) {
        INFO("central x" << threads);
        auto exec = make_executor(central(threads));
        DepthProbe probe;
        std::atomic<std::uint64_t> calls{0};
        Ctx c{*exec, probe, calls};
        std::vector<std::atomic<std::uint32_t>> seen(leaves);
        CHECK(skynet(c, seen, 0, depth) == leaves * (leaves - 1) / 2);
        REQUIRE(count_bad(seen) == 0);
        CHECK(calls.load() == (leaves * 10 - 1) / 9);  // 1 + 10 + ... + 10^depth
        CHECK(probe.max.load() <= depth);
    }
}

TEST_CASE("central queue: nqueens counts every solution once, nesting bounded by the board size",
          "[central][task][concurrency]") {
    const int n = kTsan ? 8 : 11;
    std::uint64_t solutions = 0, calls_expected = 0;
    int cols[16] = {};
    nqueens_serial(n, 0, cols, solutions, calls_expected);
    REQUIRE(solutions == (kTsan ? 92u : 2680u));  // the known counts for 8 and 11 queens
    for (unsigned threads : thread_counts()) {
        INFO("central x" << threads);
        auto exec = make_executor(central(threads));
        DepthProbe probe;
        std::atomic<std::uint64_t> calls{0};
        Ctx c{*exec, probe, calls};
        const int none[16] = {};
        CHECK(nqueens(c, n, 0, none) == solutions);
        CHECK(calls.load() == calls_expected);
        CHECK(probe.max.load() <= static_cast<unsigned>(n));
    }
}

TEST_CASE("central queue: a recursion deeper than the level queues", "[central][task][concurrency]") {
    // Link k of the chain runs at level links - k + 1 (from outside) or deeper; its fib(leaf)
    // adds at most leaf - 1 more. On one thread all links nest: about `links` frames.
    const unsigned links = kTsan ? 100 : 200, leaf = kTsan ? 8 : 12;
    for (unsigned threads : thread_counts()) {
        INFO("central x" << threads);
        auto exec = make_executor(central(threads));
        DepthProbe probe;
        std::atomic<std::uint64_t> calls{0};
        Ctx c{*exec, probe, calls};
        std::vector<std::atomic<std::uint32_t>> seen(links + 1);
        CHECK(chain(c, seen, links, leaf) == (links + 1) * fib_serial(leaf));
        REQUIRE(count_bad(seen) == 0);
        CHECK(calls.load() == (links + 1) * (2 * fib_serial(leaf + 1) - 1));
        CHECK(probe.max.load() <= links + leaf);
        CHECK(probe.max.load() >= (threads == 1 ? links : 1));  // the chain did go deep
    }
}

TEST_CASE("central queue: a job waiting for a job submitted after it completes", "[central][concurrency]") {
    // Job A waits on a gate that only job B opens; B is submitted from outside once A has
    // started, and the outside thread never waits on the executor. Both are level 1, so A's wait
    // may not help with B by the level rule: B runs on another worker, or (2 threads: A's is the
    // only one) by the all-stuck rescue.
    for (unsigned threads : {2u, 4u, 8u, 32u}) {
        INFO("central x" << threads);
        auto exec = make_executor(central(threads));
        for (int round = 0; round < static_cast<int>(scaled(200)); ++round) {
            WaitCounter gate(*exec, 1);
            std::atomic<int> a_started{0}, a_runs{0}, b_runs{0}, finished{0};
            struct A : Job {
                Executor* exec;
                WaitCounter* gate;
                std::atomic<int>*started, *runs, *finished;
            } a;
            a.exec = exec.get();
            a.gate = &gate;
            a.started = &a_started;
            a.runs = &a_runs;
            a.finished = &finished;
            a.fn = [](Job& j) noexcept {
                auto& self = static_cast<A&>(j);
                self.runs->fetch_add(1);
                self.started->store(1);
                self.exec->wait(*self.gate);
                self.finished->store(1);
            };
            struct B : Job {
                WaitCounter* gate;
                std::atomic<int>* runs;
            } b;
            b.gate = &gate;
            b.runs = &b_runs;
            b.fn = [](Job& j) noexcept {
                auto& self = static_cast<B&>(j);
                self.runs->fetch_add(1);
                self.gate->done();
            };
            exec->submit(a);
            while (a_started.load() == 0) std::this_thread::yield();
            exec->submit(b);
            while (finished.load() == 0) std::this_thread::yield();
            REQUIRE(a_runs.load() == 1);
            REQUIRE(b_runs.load() == 1);
        }
    }
}

TEST_CASE("central queue: a chain of sibling jobs each waiting for the next completes",
          "[central][concurrency]") {
    // Job i waits until job i + 1 has run; all are submitted from outside (level 1) and the
    // outside thread never helps, so once every worker sits in such a wait only the rescue lets
    // one of them take the next job.
    const int n = static_cast<int>(scaled(300));
    for (unsigned threads : {2u, 4u, 8u, 32u}) {
        INFO("central x" << threads);
        auto exec = make_executor(central(threads));
        std::vector<std::unique_ptr<WaitCounter>> next_done;
        for (int i = 0; i < n; ++i) next_done.push_back(std::make_unique<WaitCounter>(*exec, i + 1 < n ? 1 : 0));
        std::vector<std::atomic<std::uint32_t>> seen(static_cast<std::size_t>(n));
        std::atomic<int> finished{0};
        struct Link : Job {
            Executor* exec;
            WaitCounter* mine;      // counted down by the next link
            WaitCounter* previous;  // the previous link's counter, or null
            std::atomic<std::uint32_t>* seen;
            std::atomic<int>* finished;
        };
        std::vector<Link> links(static_cast<std::size_t>(n));
        for (int i = 0; i < n; ++i) {
            Link& l = links[static_cast<std::size_t>(i)];
            l.exec = exec.get();
            l.mine = next_done[static_cast<std::size_t>(i)].get();
            l.previous = i > 0 ? next_done[static_cast<std::size_t>(i - 1)].get() : nullptr;
            l.seen = &seen[static_cast<std::size_t>(i)];
            l.finished = &finished;
            l.fn = [](Job& j) noexcept {
                auto& self = static_cast<Link&>(j);
                self.seen->fetch_add(1);
                self.exec->wait(*self.mine);
                std::atomic<int>* fin = self.finished;
                if (self.previous != nullptr) self.previous->done();
                fin->fetch_add(1);
            };
        }
        for (Link& l : links) exec->submit(l);
        while (finished.load() != n) std::this_thread::yield();
        REQUIRE(count_bad(seen) == 0);
    }
}
