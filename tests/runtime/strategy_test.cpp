// Strategy-specific behaviour: static partition mappings (computed once per worker count,
// stable across runs, recomputed on change), coarse clusters (quotient fallback when clusters
// form a cycle), affinity records, names.
#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <set>
#include <stdexcept>
#include <vector>

#include "settee/runtime/graph.hpp"
#include "settee/runtime/synthetic_graph.hpp"
#include "test_executors.hpp"

using namespace settee::runtime;
using namespace settee::runtime::test;

TEST_CASE("strategy names round-trip", "[strategy]") {
    for (const Strategy s : all_strategies) CHECK(parse_strategy(to_string(s)) == s);
    CHECK(parse_strategy("static_partition") == Strategy::static_partition);
    CHECK_THROWS_AS(parse_strategy("greedy"), std::invalid_argument);
}

TEST_CASE("static partition: a chain stays on one worker, independent tasks are balanced", "[strategy]") {
    Graph chain;
    const DataHandle x = chain.buffer("x");
    for (int i = 0; i < 100; ++i) chain.emit("c", [] {}).read_write(x);
    CompiledGraph c = chain.compile();
    const auto m = c.static_mapping(4);
    CHECK(std::set<std::uint32_t>(m.begin(), m.end()).size() == 1);

    Graph flat;
    for (int i = 0; i < 100; ++i) flat.emit("p", [] {});
    CompiledGraph f = flat.compile();
    const auto fm = f.static_mapping(4);
    std::vector<int> per(4, 0);
    for (const std::uint32_t w : fm) ++per[w];
    CHECK(per == std::vector<int>{25, 25, 25, 25});
}

TEST_CASE("static partition: cross edges implied by an earlier one are not counted", "[strategy]") {
    // Chains a_0..a_{n-1} and b_0..b_{n-1}, rungs b_i -> a_{i+1}, and b_0 -> a_j for j = 5, 10, ..
    // (far enough apart that compile()'s one-hop reduction keeps them). With a and b on two lists
    // each extra edge is implied by the rung into a_j (b_0 runs before b_{j-1}), so only the
    // n - 1 rungs are counted.
    constexpr std::uint32_t n = 30;
    Graph g;
    for (std::uint32_t i = 0; i < 2 * n; ++i) g.emit("x", [] {});
    for (std::uint32_t i = 0; i + 1 < n; ++i) {
        g.precede(TaskId{i}, TaskId{i + 1});
        g.precede(TaskId{n + i}, TaskId{n + i + 1});
        g.precede(TaskId{n + i}, TaskId{i + 1});
    }
    for (std::uint32_t j = 5; j < n; j += 5) g.precede(TaskId{n}, TaskId{j});
    CompiledGraph c = g.compile();
    const auto m = c.static_mapping(2);
    for (std::uint32_t i = 0; i < n; ++i) {
        REQUIRE(m[i] == m[0]);
        REQUIRE(m[n + i] == m[n]);
    }
    REQUIRE(m[0] != m[n]);
    std::size_t crossing = 0;  // from the compiled edges and the mapping
    for (std::uint32_t t = 0; t < 2 * n; ++t)
        for (const std::uint32_t s : c.successors(TaskId{t})) crossing += m[t] != m[s];
    REQUIRE(crossing == (n - 1) + (n - 1) / 5);  // the rungs and the extras survived compile()
    const StaticPartitionStats ps = c.static_partition_stats(2);
    CHECK(ps.lists == 2);
    CHECK(ps.cross_edges == crossing);
    CHECK(ps.counted_edges == n - 1);
    // One list: nothing crosses.
    const StaticPartitionStats one = c.static_partition_stats(1);
    CHECK(one.lists == 1);
    CHECK(one.cross_edges == 0);
    CHECK(one.counted_edges == 0);
}

TEST_CASE("static partition: the critical path goes first", "[strategy]") {
    // One long task and many short ones on 2 workers: list scheduling puts the long one alone.
    Graph g;
    g.emit("long", [] {}).cost(100);
    for (int i = 0; i < 10; ++i) g.emit("short", [] {}).cost(10);
    CompiledGraph c = g.compile();
    const auto m = c.static_mapping(2);
    for (std::uint32_t t = 1; t <= 10; ++t) CHECK(m[t] != m[0]);
}

TEST_CASE("static partition: block k of every phase of a CG-shaped body stays on one worker", "[strategy]") {
    // Three data-parallel phases over the blocks of four vectors, joined by two reductions, as
    // one CG iteration: per block a matrix-vector product (reads p around the block, writes q),
    // an update (reads p and q, writes x and r), a direction (reads r, writes p). Block k's data
    // is touched by one task per phase, so keeping those tasks on one worker keeps the block in
    // that core's cache. Edges from phase to phase go through the reductions only (the direct
    // ones are implied), so nothing in the edges says block k's tasks belong together; the
    // partition must still keep them on one worker and give each worker a contiguous share.
    constexpr std::uint32_t kBlocks = 16, kLen = 1024, n = kBlocks * kLen;
    for (const unsigned workers : {2u, 4u}) {
        Graph g;
        const DataHandle x = g.buffer("x", n), r = g.buffer("r", n), p = g.buffer("p", n), q = g.buffer("q", n);
        const DataHandle pq = g.buffer("pq partials", kBlocks), rr = g.buffer("rr partials", kBlocks);
        const DataHandle pq_sum = g.buffer("pq", 1), rr_sum = g.buffer("rr", 1);
        std::vector<TaskId> matvec, update, direction;
        for (std::uint32_t k = 0; k < kBlocks; ++k)
            matvec.push_back(g.emit("matvec", [] {})
                                 .read(p.sub(k == 0 ? 0 : k * kLen - 1, std::min(n, (k + 1) * kLen + 1)))
                                 .write(q.block(k, kBlocks))
                                 .write(pq.block(k, kBlocks)));
        g.emit("pq sum", [] {}).read(pq).write(pq_sum);
        for (std::uint32_t k = 0; k < kBlocks; ++k)
            update.push_back(g.emit("update", [] {})
                                 .read(pq_sum)
                                 .read(p.block(k, kBlocks))
                                 .read(q.block(k, kBlocks))
                                 .read_write(x.block(k, kBlocks))
                                 .read_write(r.block(k, kBlocks))
                                 .write(rr.block(k, kBlocks)));
        g.emit("rr sum", [] {}).read(rr).write(rr_sum);
        for (std::uint32_t k = 0; k < kBlocks; ++k)
            direction.push_back(g.emit("direction", [] {})
                                    .read(rr_sum)
                                    .read(r.block(k, kBlocks))
                                    .read_write(p.block(k, kBlocks)));
        CompiledGraph c = g.compile();
        const auto m = c.static_mapping(workers);
        INFO(workers << " workers");
        std::vector<int> per(workers, 0);
        for (std::uint32_t k = 0; k < kBlocks; ++k) {
            CHECK(m[update[k].value] == m[matvec[k].value]);
            CHECK(m[direction[k].value] == m[matvec[k].value]);
            if (k > 0) CHECK(m[matvec[k].value] >= m[matvec[k - 1].value]);  // contiguous shares, in order
            ++per[m[matvec[k].value]];
        }
        CHECK(per == std::vector<int>(workers, static_cast<int>(kBlocks / workers)));
    }
}

TEST_CASE("static partition: the mapping is kept per worker count and recomputed on change",
          "[concurrency][strategy]") {
    const SyntheticGraph sg = make_synthetic_graph(Shape::layered, 400, 11);
    Graph g;
    for (std::uint32_t t = 0; t < sg.size(); ++t) g.emit("t", [] {});
    for (std::uint32_t t = 0; t < sg.size(); ++t)
        for (const std::uint32_t s : sg.successors(t)) g.precede(TaskId{t}, TaskId{s});
    CompiledGraph c = g.compile();
    const std::vector<std::uint32_t> m2(c.static_mapping(2).begin(), c.static_mapping(2).end());
    auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::work_stealing, 2}.make();
    for (int i = 0; i < 5; ++i) c.run(*exec, Strategy::static_partition);
    CHECK(std::vector<std::uint32_t>(c.static_mapping(2).begin(), c.static_mapping(2).end()) == m2);
    const auto m8 = c.static_mapping(8);
    for (const std::uint32_t w : m8) CHECK(w < 8);
    CHECK(std::set<std::uint32_t>(m8.begin(), m8.end()).size() > 2);
    // New costs: the plans are recomputed.
    for (std::uint32_t t = 0; t < sg.size(); t += 3) c.set_cost(TaskId{t}, 50);
    const std::vector<std::uint32_t> m2b(c.static_mapping(2).begin(), c.static_mapping(2).end());
    CHECK(m2b != m2);
}

TEST_CASE("coarse: clusters run as one job each, a cyclic quotient is split", "[concurrency][strategy]") {
    SECTION("acyclic quotient") {
        Graph g;
        const DataHandle x = g.buffer("x"), y = g.buffer("y");
        for (int i = 0; i < 10; ++i) g.emit("a", [] {}).read_write(x).cluster(1);
        for (int i = 0; i < 10; ++i) g.emit("b", [] {}).read_write(y).cluster(2);
        g.emit("join", [] {}).read(x).read(y).cluster(1);  // cluster 1 after... itself and 2: acyclic
        CompiledGraph c = g.compile();
        auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::work_stealing, 2}.make();
        c.run(*exec, Strategy::coarse);
        CHECK(c.stats().clusters == 2);
    }
    SECTION("cyclic quotient: a1 -> b -> a2 with a1, a2 in one cluster") {
        std::vector<int> order;
        Graph g;
        const DataHandle x = g.buffer("x");
        g.emit("a1", [&] { order.push_back(1); }).read_write(x).cluster(7);
        g.emit("b", [&] { order.push_back(2); }).read_write(x).cluster(8);
        g.emit("a2", [&] { order.push_back(3); }).read_write(x).cluster(7);
        CompiledGraph c = g.compile();
        for (const ExecutorConfig& cfg : few_executor_configs()) {
            auto exec = cfg.make();
            order.clear();
            c.run(*exec, Strategy::coarse);
            CHECK(order == std::vector<int>{1, 2, 3});
        }
        CHECK(c.stats().clusters == 3);
    }
}

TEST_CASE("affinity records the worker of every task", "[concurrency][strategy]") {
    // Each task writes down the worker it runs on (ctx.worker(), read on the task's own
    // thread); the record the affinity strategy keeps must name that same worker, -1 only for
    // a task the waiting caller ran.
    constexpr std::uint32_t n = 300;
    std::vector<int> seen(n, -2);
    Graph g;
    for (std::uint32_t i = 0; i < n; ++i) g.emit("p", [&seen, i](TaskContext& ctx) {
        seen[i] = ctx.worker();
        volatile int x = 0;  // a few microseconds: long enough for sleeping workers to wake and help
        for (int k = 0; k < 5000; ++k) x = x + k;
    });
    CompiledGraph c = g.compile();
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        int in_pool = 0;
        // Three replays, then more until a worker of the pool has run a task: beside other
        // processes the caller can finish a whole run (about 1.5 ms) before a parked worker gets
        // a CPU (central/4 on a loaded 2-core machine ran all 900 tasks itself in 4 of 6 runs),
        // so "some task ran in the pool" is waited for, not assumed. A pool that never runs
        // anything in 10 s still fails.
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
        for (int rep = 0; rep < 3 || (in_pool == 0 && std::chrono::steady_clock::now() < deadline); ++rep) {
            std::fill(seen.begin(), seen.end(), -2);
            c.run(*exec, Strategy::affinity);
            INFO(cfg.describe() << " replay " << rep);
            for (std::uint32_t t = 0; t < n; ++t) {
                REQUIRE(seen[t] >= -1);  // the task ran
                REQUIRE(c.last_worker(TaskId{t}) == seen[t]);
                if (seen[t] >= 0) ++in_pool;
            }
        }
        // The pool's workers ran some of the tasks (the serial executor's thread is its worker
        // 0); a record stuck at -1 cannot pass.
        INFO(cfg.describe());
        CHECK(in_pool > 0);
    }
}

TEST_CASE("TaskContext reports the run's executor, strategy and worker", "[strategy]") {
    auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::work_stealing, 4}.make();
    std::atomic<int> bad{0};
    Strategy expected = Strategy::fine;
    Graph g;
    for (int i = 0; i < 64; ++i)
        g.emit("ctx", [&, i](TaskContext& ctx) {
            if (&ctx.executor() != exec.get()) bad.fetch_add(1);
            if (ctx.strategy() != expected) bad.fetch_add(1);
            if (ctx.task().value != static_cast<std::uint32_t>(i)) bad.fetch_add(1);
            if (ctx.worker() >= static_cast<int>(exec->concurrency())) bad.fetch_add(1);
        });
    CompiledGraph c = g.compile();
    for (const Strategy s : all_strategies) {
        expected = s;
        c.run(*exec, s);
    }
    CHECK(bad.load() == 0);
}

TEST_CASE("a graph runs on several executors in turn", "[concurrency][strategy]") {
    std::atomic<int> n{0};
    Graph g;
    const DataHandle x = g.buffer("x", 64);
    for (std::uint64_t b = 0; b < 64; ++b) g.emit("t", [&] { n.fetch_add(1); }).read_write(x.sub(b, b + 1));
    g.emit("all", [&] { n.fetch_add(1); }).read(x);
    CompiledGraph c = g.compile();
    for (const ExecutorConfig& cfg : all_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            n.store(0);
            c.run(*exec, s);
            CHECK(n.load() == 65);
        }
    }
}

TEST_CASE("static partition: a loop body is split over the workers only when no other loop can run beside it",
          "[strategy]") {
    // Two loops over equal bodies of 8 independent block tasks each. Independent loops land on
    // two lists and can run side by side: their bodies run as under fine. Chained (the second
    // reads what the first writes) they never overlap: each body keeps its own static plan.
    // Every variant must still compute the same values.
    // The loops are known as such however they are categorised (emit_loop marks them): two
    // variants give them a category of their own.
    for (int variant = 0; variant < 4; ++variant) {
        const bool chained = (variant & 1) != 0, renamed = (variant & 2) != 0;
        INFO((chained ? "chained" : "independent") << " loops" << (renamed ? ", categorised \"cg\"" : ""));
        Graph g("two loops");
        const DataHandle a = g.buffer("a", 8), b = g.buffer("b", 8);
        std::vector<double> va(8, 1.0), vb(8, 1.0);
        for (int l = 0; l < 2; ++l) {
            Graph body = g.subgraph("body");
            const DataHandle mine = l == 0 ? a : b;
            std::vector<double>& v = l == 0 ? va : vb;
            for (std::uint64_t k = 0; k < 8; ++k)
                body.emit("block", [&v, k, &va, chained, l] { v[k] = v[k] * 2 + (chained && l == 1 ? va[k] : 0); })
                    .read_write(mine.block(k, 8))
                    .read(chained && l == 1 ? a.block(k, 8) : mine.block(k, 8));
            auto trips = std::make_shared<int>(0);
            TaskBuilder loop = g.emit_loop("loop", std::move(body), [trips] {
                if (*trips == 3) {
                    *trips = 0;
                    return false;
                }
                ++*trips;
                return true;
            });
            if (renamed) loop.category("cg");
        }
        CompiledGraph c = g.compile();
        const StaticPartitionStats st = c.static_partition_stats(2);
        CHECK(st.containers == 2);
        CHECK(st.split_containers == (chained ? 2u : 0u));
        auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::work_stealing, 2}.make();
        c.run(*exec, Strategy::static_partition);
        for (std::uint64_t k = 0; k < 8; ++k) {
            CHECK(va[k] == 8.0);
            CHECK(vb[k] == (chained ? ((((2.0 + 8) * 2 + 8) * 2) + 8) : 8.0));
        }
    }
}
