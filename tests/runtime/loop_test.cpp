// Data-dependent loops: a conjugate-gradient solve whose iteration count depends on the data
// runs as a loop task replaying its iteration graph (waiting with Executor::suspend), and must
// match a serial loop bitwise, iteration count included.
#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <thread>
#include <vector>

#include "random_program.hpp"
#include "settee/runtime/graph.hpp"
#include "test_executors.hpp"

using namespace settee::runtime;
using namespace settee::runtime::test;

namespace {

constexpr std::size_t kN = 512;
constexpr std::size_t kBlocks = 8;
constexpr std::size_t kB = kN / kBlocks;

/// CG on the 1D Laplacian (2 on the diagonal, -1 beside it) with blockwise partial sums
/// reduced in block order: the serial and the graph version do the same operations.
struct Cg {
    std::vector<double> x, r, p, q, b;
    double pq[kBlocks] = {}, rr_part[kBlocks] = {};
    double rr = 0, alpha = 0, beta = 0;
    int iterations = 0;

    explicit Cg(double scale) : x(kN), r(kN), p(kN), q(kN), b(kN) {
        for (std::size_t i = 0; i < kN; ++i) b[i] = scale * std::sin(0.01 * static_cast<double>(i * i % 97));
    }
    void init() {
        std::fill(x.begin(), x.end(), 0.0);
        r = b;
        p = b;
        rr = 0;
        for (const double v : b) rr += v * v;
        iterations = 0;
    }
    void matvec(std::size_t blk) {
        for (std::size_t i = blk * kB; i < (blk + 1) * kB; ++i)
            q[i] = 2 * p[i] - (i > 0 ? p[i - 1] : 0.0) - (i + 1 < kN ? p[i + 1] : 0.0);
    }
    void dot_pq(std::size_t blk) {
        double s = 0;
        for (std::size_t i = blk * kB; i < (blk + 1) * kB; ++i) s += p[i] * q[i];
        pq[blk] = s;
    }
    void compute_alpha() {
        double s = 0;
        for (const double v : pq) s += v;
        alpha = rr / s;
    }
    void update(std::size_t blk) {
        double s = 0;
        for (std::size_t i = blk * kB; i < (blk + 1) * kB; ++i) {
            x[i] += alpha * p[i];
            r[i] -= alpha * q[i];
            s += r[i] * r[i];
        }
        rr_part[blk] = s;
    }
    void compute_beta() {
        double s = 0;
        for (const double v : rr_part) s += v;
        beta = s / rr;
        rr = s;
        ++iterations;
    }
    void direction(std::size_t blk) {
        for (std::size_t i = blk * kB; i < (blk + 1) * kB; ++i) p[i] = r[i] + beta * p[i];
    }
    [[nodiscard]] bool keep_going() const { return std::sqrt(rr) > 1e-10 && iterations < 5000; }

    void solve_serial() {
        init();
        while (keep_going()) {
            for (std::size_t k = 0; k < kBlocks; ++k) matvec(k);
            for (std::size_t k = 0; k < kBlocks; ++k) dot_pq(k);
            compute_alpha();
            for (std::size_t k = 0; k < kBlocks; ++k) update(k);
            compute_beta();
            for (std::size_t k = 0; k < kBlocks; ++k) direction(k);
        }
    }
};

/// The buffers of the solve, declared on the outer graph: the iteration body shares them.
struct CgBuffers {
    DataHandle x, r, p, q, pq, rrp, alpha, beta, rr;

    explicit CgBuffers(Graph& g) {
        x = g.buffer("x", kN);
        r = g.buffer("r", kN);
        p = g.buffer("p", kN);
        q = g.buffer("q", kN);
        pq = g.buffer("pq", kBlocks);
        rrp = g.buffer("rr_part", kBlocks);
        const DataHandle scal = g.buffer("scalars", 3);
        alpha = scal.sub(0, 1);
        beta = scal.sub(1, 2);
        rr = scal.sub(2, 3);
    }
};

/// One CG iteration as a sub-graph of `outer`: same buffer ids inside and outside, so the loop
/// task's accesses are derived from these annotations.
Graph iteration_graph(Graph& outer, const CgBuffers& h, Cg& cg) {
    Graph g = outer.subgraph("cg iteration");
    for (std::uint64_t k = 0; k < kBlocks; ++k)
        g.emit("matvec", [&cg, k] { cg.matvec(k); }).read(h.p).write(h.q.block(k, kBlocks));
    for (std::uint64_t k = 0; k < kBlocks; ++k)
        g.emit("dot", [&cg, k] { cg.dot_pq(k); })
            .read(h.p.block(k, kBlocks))
            .read(h.q.block(k, kBlocks))
            .write(h.pq.sub(k, k + 1));
    g.emit("alpha", [&cg] { cg.compute_alpha(); }).read(h.pq).read(h.rr).write(h.alpha);
    for (std::uint64_t k = 0; k < kBlocks; ++k)
        g.emit("update", [&cg, k] { cg.update(k); })
            .read(h.alpha)
            .read(h.p.block(k, kBlocks))
            .read(h.q.block(k, kBlocks))
            .read_write(h.x.block(k, kBlocks))
            .read_write(h.r.block(k, kBlocks))
            .write(h.rrp.sub(k, k + 1));
    g.emit("beta", [&cg] { cg.compute_beta(); }).read(h.rrp).read_write(h.rr).write(h.beta).cluster(1);
    for (std::uint64_t k = 0; k < kBlocks; ++k)
        g.emit("direction", [&cg, k] { cg.direction(k); })
            .read(h.beta)
            .read(h.r.block(k, kBlocks))
            .read_write(h.p.block(k, kBlocks))
            .cluster(k % 2);
    return g;
}

}  // namespace

TEST_CASE("a data-dependent loop matches the serial loop bitwise", "[concurrency][loop]") {
    for (const double scale : {1.0, 1e-6}) {
        Cg reference(scale);
        reference.solve_serial();
        REQUIRE(reference.iterations > 5);

        Cg cg(scale);
        std::atomic<int> side_runs{0};
        std::vector<double> x_out(kN);
        Graph outer("solve");
        const CgBuffers h(outer);
        const DataHandle other = outer.buffer("other");
        const DataHandle out = outer.buffer("x out", kN);
        outer.emit("init", [&cg] { cg.init(); }).write(h.x).write(h.r).write(h.p).write(h.rr);
        // The summary is derived from the body; the condition reads rr (and the iteration count,
        // which beta updates along with rr).
        outer.emit_loop("cg", iteration_graph(outer, h, cg), [&cg] { return cg.keep_going(); }).read(h.rr);
        for (int i = 0; i < 50; ++i) outer.emit("side work", [&side_runs] { side_runs.fetch_add(1); }).read_write(other);
        // Ordered after the loop only through the derived summary (the loop writes x).
        outer.emit("copy x", [&] { x_out = cg.x; }).read(h.x).write(out);
        CompiledGraph c = outer.compile();

        // Perturbed, 17 executors x every strategy x every replayed CG iteration took 70-100 s
        // on the two-core machine (30 s unperturbed, both while it was loaded); the smaller set
        // keeps every executor kind, fibers on and off, and the oversubscribed pool.
        // Under TSan beside load it passed 120 s (2026-12-17), so TSan takes the smaller set too,
        // and so does ASan (26 s quiet, 2026-12-18): what the sanitizers look for shows on every
        // executor kind; the release build keeps the whole set.
        for (const ExecutorConfig& cfg : kPerturb || kTsan || kAsan ? few_executor_configs() : all_executor_configs()) {
            auto exec = cfg.make();
            for (const Strategy s : all_strategies) {
                side_runs.store(0);
                std::fill(x_out.begin(), x_out.end(), -1.0);
                c.run(*exec, s);
                INFO("scale " << scale << " " << cfg.describe() << " " << to_string(s));
                REQUIRE(cg.iterations == reference.iterations);
                REQUIRE(std::memcmp(cg.x.data(), reference.x.data(), kN * sizeof(double)) == 0);
                REQUIRE(std::memcmp(x_out.data(), reference.x.data(), kN * sizeof(double)) == 0);
                REQUIRE(side_runs.load() == 50);
            }
        }
    }
}

TEST_CASE("the trip count follows the data", "[loop]") {
    // Halve until below one: 100 needs 7 halvings, 1000 needs 10.
    auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::work_stealing, 2}.make();
    double v = 0;
    int trips = 0;
    Graph body;
    body.emit("halve", [&] {
        v *= 0.5;
        ++trips;
    });
    Graph outer;
    outer.emit_loop("loop", body.compile(), [&] { return v >= 1.0; });  // no accesses: nothing to check
    CompiledGraph c = outer.compile();
    v = 100;
    trips = 0;
    c.run(*exec);
    CHECK(trips == 7);
    v = 1000;
    trips = 0;
    c.run(*exec);
    CHECK(trips == 10);
    v = 0.5;
    trips = 0;
    c.run(*exec);
    CHECK(trips == 0);
}

TEST_CASE("many loop tasks wait at once without blocking their workers", "[concurrency][loop]") {
    // 16 independent loops, each replaying its own body 50 times, on 2 workers: with blocking
    // waits (and no help) this would deadlock. The body is two independent tasks (work / span
    // 2), so it is submitted and waited for, not run inline as a chain would be.
    constexpr int loops = 16;
    std::vector<int> counts(loops, 0), side(loops, 0), trips(loops, 0);
    Graph outer;
    for (int l = 0; l < loops; ++l) {
        Graph b = outer.subgraph("body");
        const DataHandle h = outer.buffer("c");  // one counter per loop: the loops are independent
        const DataHandle h2 = outer.buffer("s");
        b.emit("a", [&counts, l] { counts[static_cast<std::size_t>(l)] += 1; }).read_write(h);
        b.emit("b", [&side, l] { side[static_cast<std::size_t>(l)] += 1; }).read_write(h2);
        outer.emit_loop("loop", std::move(b), [&trips, l] { return trips[static_cast<std::size_t>(l)]++ < 50; });
    }
    CompiledGraph c = outer.compile();
    REQUIRE(c.edge_count() == 0);  // derived summaries on distinct buffers: no edge between loops
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            std::fill(counts.begin(), counts.end(), 0);
            std::fill(side.begin(), side.end(), 0);
            std::fill(trips.begin(), trips.end(), 0);
            c.run(*exec, s);
            INFO(cfg.describe() << " " << to_string(s));
            for (int l = 0; l < loops; ++l) CHECK(counts[static_cast<std::size_t>(l)] == 50);
            for (int l = 0; l < loops; ++l) CHECK(side[static_cast<std::size_t>(l)] == 50);
        }
    }
}

TEST_CASE("a loop body in a fine run is placed by affinity and runs each task once per iteration, in order",
          "[concurrency][loop]") {
    // A body of 32 block tasks and 32 tasks each reading two neighbouring blocks, replayed by a
    // loop task. Each task counts its runs in its own slot (plain ints: the graph's edges order
    // every access). A second-wave task checks that both its predecessors ran exactly once more
    // than it has, i.e. in this iteration and not twice; after the runs every count must equal
    // the trips. The body is referenced, so its per-task worker records can be read: under
    // fine they are kept only because a body replays with affinity placement (a fine run of its
    // own records nothing).
    constexpr std::uint32_t kBodyBlocks = 32;
    constexpr int trips = kTsan || kPerturb ? 40 : 300;
    std::vector<int> first(kBodyBlocks, 0), second(kBodyBlocks, 0);
    std::atomic<int> bad{0};
    Graph outer("outer");
    const DataHandle x = outer.buffer("x", kBodyBlocks);
    Graph b = outer.subgraph("body");
    for (std::uint32_t k = 0; k < kBodyBlocks; ++k)
        b.emit("first", [&first, k] { ++first[k]; }).read_write(x.block(k, kBodyBlocks));
    for (std::uint32_t k = 0; k < kBodyBlocks; ++k) {
        const std::uint32_t n = (k + 1) % kBodyBlocks;
        b.emit("second", [&first, &second, &bad, k, n] {
             if (first[k] != second[k] + 1 || first[n] != second[k] + 1) bad.fetch_add(1, std::memory_order_relaxed);
             ++second[k];
         }).read(x.block(k, kBodyBlocks)).read(x.block(n, kBodyBlocks));
    }
    CompiledGraph body = b.compile();
    int trip = 0;
    outer.emit_loop("loop", body, [&trip] { return trip++ < trips; }).read_write(x);
    CompiledGraph c = outer.compile();
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        INFO(cfg.describe());
        auto exec = cfg.make();
        for (int run = 0; run < 3; ++run) {
            std::fill(first.begin(), first.end(), 0);
            std::fill(second.begin(), second.end(), 0);
            trip = 0;
            c.run(*exec, Strategy::fine);
            CHECK(bad.load() == 0);
            CHECK(first == std::vector<int>(kBodyBlocks, trips));
            CHECK(second == std::vector<int>(kBodyBlocks, trips));
        }
        int recorded = 0;
        for (std::uint32_t t = 0; t < body.task_count(); ++t) {
            const int w = body.last_worker(TaskId{t});
            CHECK(w >= -1);
            CHECK(w < static_cast<int>(exec->concurrency()));
            recorded += w >= 0;
        }
        // The central queue's caller (worker -1) may have run every task of the last trip.
        if (cfg.kind != settee::scheduler::ExecutorKind::central_queue) CHECK(recorded > 0);
    }
}

TEST_CASE("a narrow loop body runs on the loop's thread, each task once per iteration, in order", "[concurrency][loop]") {
    // A chain of three tasks (work / span 1) replayed by 32 loops side by side: each body runs
    // inline on the thread that evaluates its loop's condition. Each task checks that its
    // predecessor ran exactly once more than it has, and records its thread; a throwing body
    // task cancels the rest of its run and the loop task rethrows.
    constexpr int loops = 32, trips = 40;
    struct Loop {
        int a = 0, b = 0, c = 0, trip = 0;
        std::thread::id cond_thread;
        bool other_thread = false;
    };
    std::vector<Loop> ls(loops);
    std::atomic<int> bad{0};
    Graph outer;
    for (int l = 0; l < loops; ++l) {
        Loop& L = ls[static_cast<std::size_t>(l)];
        Graph b = outer.subgraph("chain");
        const DataHandle h = outer.buffer("h");
        auto here = [&L] { if (std::this_thread::get_id() != L.cond_thread) L.other_thread = true; };
        b.emit("a", [&L, here] { here(); ++L.a; }).read_write(h);
        b.emit("b", [&L, &bad, here] { here(); if (L.a != L.b + 1) bad.fetch_add(1); ++L.b; }).read_write(h);
        b.emit("c", [&L, &bad, here] { here(); if (L.b != L.c + 1) bad.fetch_add(1); ++L.c; }).read_write(h);
        outer.emit_loop("loop", std::move(b), [&L] {
            L.cond_thread = std::this_thread::get_id();
            return L.trip++ < trips;
        });
    }
    CompiledGraph c = outer.compile();
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            for (Loop& L : ls) L = Loop{};
            c.run(*exec, s);
            INFO(cfg.describe() << " " << to_string(s));
            CHECK(bad.load() == 0);
            for (const Loop& L : ls) {
                CHECK(L.a == trips);
                CHECK(L.b == trips);
                CHECK(L.c == trips);
                CHECK_FALSE(L.other_thread);
            }
        }
    }
    SECTION("a throw in the body ends the loop with the exception") {
        Graph g;
        const DataHandle h = g.buffer("h");
        Graph b = g.subgraph("chain");
        int after = 0, trip = 0;
        b.emit("throws", [&trip] { if (trip == 3) throw std::runtime_error("body"); }).read_write(h);
        b.emit("after", [&after] { ++after; }).read_write(h);
        g.emit_loop("loop", std::move(b), [&trip] { return trip++ < 10; });
        CompiledGraph cc = g.compile();
        auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::work_stealing, 2}.make();
        CHECK_THROWS_AS(cc.run(*exec), std::runtime_error);
        CHECK(after == 2);  // trips 1 and 2 ran it; trip 3 threw before it and ended the loop
    }
}

TEST_CASE("loop bodies placed by affinity under stress: every task once per iteration, in order", "[.stress][concurrency]") {
    // Each round a seeded random program (order-dependent integer and floating-point updates,
    // relaxed accumulates, checksums) is the body of a loop of `trips` iterations, run under
    // fine on every executor of the small set; the state after the run must equal, bitwise,
    // the program applied `trips` times in emission order. A task run twice, skipped, or run
    // before a predecessor of its own or of the previous iteration changes the result. Sized by
    // SETTEE_STRESS_ROUNDS (default 24).
    const char* env = std::getenv("SETTEE_STRESS_ROUNDS");
    const int rounds = env ? std::atoi(env) : 24;
    constexpr int trips = 12;
    for (int round = 0; round < rounds; ++round) {
        const std::vector<Op> ops = random_program(1000 + static_cast<std::uint64_t>(round), 150 + 10 * static_cast<std::size_t>(round % 8));
        ProgramState ref(ops.size());
        for (int k = 0; k < trips; ++k)
            for (std::size_t t = 0; t < ops.size(); ++t) apply(ops[t], ref, t);
        {
            // The same program as a graph of its own: wide enough to be placed by affinity.
            ProgramState scratch(ops.size());
            Graph alone;
            emit_program(alone, ops, scratch, false);
            REQUIRE(alone.compile().stats().parallelism >= 2.0);
        }
        ProgramState state(ops.size());
        Graph outer("outer");
        Graph body = outer.subgraph("program");
        emit_program(body, ops, state, false);
        int trip = 0;
        outer.emit_loop("loop", std::move(body), [&trip] { return trip++ < trips; });
        CompiledGraph c = outer.compile();
        for (const ExecutorConfig& cfg : few_executor_configs()) {
            auto exec = cfg.make();
            for (int rep = 0; rep < 3; ++rep) {
                state = ProgramState(ops.size());
                trip = 0;
                c.run(*exec, Strategy::fine);
                INFO("round " << round << " " << cfg.describe() << " rep " << rep);
                REQUIRE(state.out == ref.out);
                for (int b = 0; b < 3; ++b) REQUIRE(state.u[b] == ref.u[b]);
                REQUIRE(std::memcmp(state.d.data(), ref.d.data(), state.d.size() * sizeof(double)) == 0);
            }
        }
    }
}
