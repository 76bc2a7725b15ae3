// Replay: every task runs exactly once per run and only after all its predecessors finished,
// on every synthetic shape, strategy, executor and worker count; runs repeat on one compiled
// graph; composition and nested runs.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "settee/runtime/graph.hpp"
#include "settee/runtime/synthetic_graph.hpp"
#include "test_executors.hpp"

using namespace settee::runtime;
using namespace settee::runtime::test;

namespace {

/// Per-task execution counts and start/end tickets from one global clock.
struct Recorder {
    explicit Recorder(std::size_t n) : runs(n), start(n), end(n) {}
    void reset() {
        for (auto& r : runs) r.store(0, std::memory_order_relaxed);  // relaxed: published by run()'s submits
        clock.store(0);
    }
    std::vector<std::atomic<std::uint32_t>> runs;
    std::vector<std::uint64_t> start, end;
    std::atomic<std::uint64_t> clock{0};
};

CompiledGraph build(const SyntheticGraph& sg, Recorder& rec, std::uint32_t cluster_size) {
    Graph g(to_string(sg.shape));
    const std::vector<std::uint32_t> clusters = contiguous_clusters(sg, cluster_size);
    for (std::uint32_t t = 0; t < sg.size(); ++t)
        g.emit("t", [&rec, t] {
             rec.start[t] = rec.clock.fetch_add(1);
             rec.runs[t].fetch_add(1, std::memory_order_relaxed);  // relaxed: read after run() returns
             rec.end[t] = rec.clock.fetch_add(1);
         }).cluster(clusters[t]);
    for (std::uint32_t t = 0; t < sg.size(); ++t)
        for (const std::uint32_t s : sg.successors(t)) g.precede(TaskId{t}, TaskId{s});
    return g.compile();
}

void check_run(const SyntheticGraph& sg, const Recorder& rec) {
    for (std::uint32_t t = 0; t < sg.size(); ++t) {
        INFO("task " << t);
        REQUIRE(rec.runs[t].load() == 1);
        for (const std::uint32_t s : sg.successors(t)) REQUIRE(rec.end[t] < rec.start[s]);
    }
}

}  // namespace

TEST_CASE("every task runs exactly once, after its predecessors, on every shape and strategy",
          "[concurrency][replay]") {
    for (const Shape shape : all_shapes) {
        const SyntheticGraph sg = make_synthetic_graph(shape, 700, 7);
        Recorder rec(sg.size());
        CompiledGraph c = build(sg, rec, 16);
        for (const ExecutorConfig& cfg : all_executor_configs()) {
            auto exec = cfg.make();
            for (const Strategy s : all_strategies)
                for (int rep = 0; rep < 2; ++rep) {
                    rec.reset();
                    c.run(*exec, s);
                    INFO(sg.describe() << " on " << cfg.describe() << " with " << to_string(s) << " rep " << rep);
                    check_run(sg, rec);
                }
        }
    }
}

TEST_CASE("static partition: a runner that polls, parks and resumes runs each task once, in order",
          "[concurrency][replay]") {
    // Two chains a and b with rungs b_i -> a_{i+1}: on 2 workers they land on two lists, so a's
    // runner waits for b at every step. b's tasks sleep far longer than the runner polls, so it
    // parks and is resubmitted each time; with short b tasks it mostly finds them done.
    constexpr std::uint32_t n = 24;
    for (const int sleep_us : {0, 300}) {
        Graph g("rungs");
        Recorder rec(2 * n);
        for (std::uint32_t i = 0; i < 2 * n; ++i)
            g.emit("x", [&rec, i, sleep_us] {
                rec.start[i] = rec.clock.fetch_add(1);
                if (i >= n && sleep_us > 0) std::this_thread::sleep_for(std::chrono::microseconds(sleep_us));
                rec.runs[i].fetch_add(1, std::memory_order_relaxed);  // relaxed: read after run() returns
                rec.end[i] = rec.clock.fetch_add(1);
            });
        std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
        for (std::uint32_t i = 0; i + 1 < n; ++i) {
            edges.emplace_back(i, i + 1);          // a chain
            edges.emplace_back(n + i, n + i + 1);  // b chain
            edges.emplace_back(n + i, i + 1);      // rung
        }
        for (const auto& [a, b] : edges) g.precede(TaskId{a}, TaskId{b});
        CompiledGraph c = g.compile();
        const auto m = c.static_mapping(2);
        for (std::uint32_t i = 0; i < n; ++i) {
            REQUIRE(m[i] == m[0]);
            REQUIRE(m[n + i] == m[n]);
        }
        REQUIRE(m[0] != m[n]);
        for (const ExecutorConfig& cfg : few_executor_configs()) {
            auto exec = cfg.make();
            for (int rep = 0; rep < 5; ++rep) {
                for (auto& r : rec.runs) r.store(0, std::memory_order_relaxed);  // relaxed: published by run()
                c.run(*exec, Strategy::static_partition);
                INFO(cfg.describe() << " sleep " << sleep_us << " rep " << rep);
                for (std::uint32_t t = 0; t < 2 * n; ++t) REQUIRE(rec.runs[t].load() == 1);
                for (const auto& [a, b] : edges) REQUIRE(rec.end[a] < rec.start[b]);
            }
        }
    }
}

TEST_CASE("static partition: leaving implied cross edges out keeps every order, under uneven task times",
          "[concurrency][replay]") {
    // Random and layered DAGs have many cross-list edges that point far back; most are not
    // counted at run time. Uneven task durations vary which list runs ahead, so an edge left out
    // wrongly would show as a successor starting before its predecessor ended.
    for (const Shape shape : {Shape::random, Shape::layered, Shape::series_parallel}) {
        const SyntheticGraph sg = make_synthetic_graph(shape, 600, 3);
        Recorder rec(sg.size());
        Graph g(to_string(shape));
        for (std::uint32_t t = 0; t < sg.size(); ++t)
            g.emit("t", [&rec, t] {
                rec.start[t] = rec.clock.fetch_add(1);
                // A few tasks spin for a while, at different places in each list.
                if (t % 37 == 0) {
                    std::atomic<int> spin{0};
                    // relaxed: only keeps the busy loop from being optimised away.
                    for (int k = 0; k < 20000; ++k) spin.store(k, std::memory_order_relaxed);
                }
                rec.runs[t].fetch_add(1, std::memory_order_relaxed);  // relaxed: read after run() returns
                rec.end[t] = rec.clock.fetch_add(1);
            });
        for (std::uint32_t t = 0; t < sg.size(); ++t)
            for (const std::uint32_t s : sg.successors(t)) g.precede(TaskId{t}, TaskId{s});
        CompiledGraph c = g.compile();
        for (const unsigned w : {2u, 4u, 8u}) {
            const StaticPartitionStats ps = c.static_partition_stats(w);
            CHECK(ps.counted_edges <= ps.cross_edges);
            CHECK(ps.counted_edges <= sg.size() * (ps.lists - 1));
        }
        for (const ExecutorConfig& cfg : all_executor_configs()) {
            auto exec = cfg.make();
            for (int rep = 0; rep < 3; ++rep) {
                rec.reset();
                c.run(*exec, Strategy::static_partition);
                INFO(sg.describe() << " on " << cfg.describe() << " rep " << rep);
                check_run(sg, rec);
            }
        }
    }
}

TEST_CASE("a long ladder on the serial executor does not recurse", "[replay]") {
    // t_i -> {a_i, t_{i+1}}: with inline submission every fan-out would nest a call.
    constexpr std::uint32_t n = 200000;
    Graph g("ladder");
    std::vector<std::uint8_t> ran(2 * n, 0);
    for (std::uint32_t i = 0; i < 2 * n; ++i) g.emit("x", [&ran, i] { ran[i] = 1; });
    for (std::uint32_t i = 0; i + 1 < n; ++i) {
        g.precede(TaskId{2 * i}, TaskId{2 * i + 1});
        g.precede(TaskId{2 * i}, TaskId{2 * i + 2});
    }
    CompiledGraph c = g.compile();
    auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::serial, 1}.make();
    for (const Strategy s : all_strategies) {
        std::fill(ran.begin(), ran.end(), 0);
        c.run(*exec, s);
        CHECK(std::count(ran.begin(), ran.end(), 1) == static_cast<std::ptrdiff_t>(2 * n));
    }
}

TEST_CASE("nested runs inside fanned-out tasks complete on an inline executor", "[replay]") {
    // The serial executor runs a job inside submit(): the fanned-out composite tasks are
    // deferred, and each of their nested runs fans out again.
    constexpr int subs = 20;
    std::vector<CompiledGraph> inner;
    std::vector<int> done(subs * 10, 0);
    for (int s = 0; s < subs; ++s) {
        Graph g("inner");
        const TaskId root = g.emit("root", [] {});
        for (int k = 0; k < 10; ++k) g.emit("leaf", [&done, s, k] { ++done[static_cast<std::size_t>(s * 10 + k)]; }).succeed(root);
        inner.push_back(g.compile());
    }
    Graph outer("outer");
    const TaskId start = outer.emit("start", [] {});
    for (int s = 0; s < subs; ++s) outer.emit("sub", inner[static_cast<std::size_t>(s)]).succeed(start);
    CompiledGraph c = outer.compile();
    auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::serial, 1}.make();
    for (const Strategy s : all_strategies) {
        std::fill(done.begin(), done.end(), 0);
        c.run(*exec, s);
        INFO(to_string(s));
        CHECK(std::count(done.begin(), done.end(), 1) == subs * 10);
    }
}

TEST_CASE("an empty graph runs and returns", "[replay]") {
    auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::work_stealing, 2}.make();
    CompiledGraph empty;
    for (const Strategy s : all_strategies) empty.run(*exec, s);
    Graph g;
    CompiledGraph c = g.compile();
    CHECK(c.empty());
    c.run(*exec);
}

TEST_CASE("a compiled graph is composed into another as one task", "[concurrency][replay]") {
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        std::vector<int> a(64, 0), b(64, 0);
        Graph outer("outer");
        const DataHandle oa = outer.buffer("a", 64), ob = outer.buffer("b", 64);
        Graph inner = outer.subgraph("inner");
        for (int k = 0; k < 8; ++k)
            inner.emit("double", [&a, k] {
                     for (int i = 8 * k; i < 8 * k + 8; ++i) a[static_cast<std::size_t>(i)] *= 2;
                 }).read_write(oa.block(static_cast<std::uint64_t>(k), 8));
        CompiledGraph sub = inner.compile();

        outer.emit("init", [&a] { std::fill(a.begin(), a.end(), 3); }).write(oa);
        outer.emit("sub", sub).read_write(oa);
        outer.emit("sub again", sub).read_write(oa);  // the same graph, ordered after the first
        outer.emit("copy", [&] { b = a; }).read(oa).write(ob);
        CompiledGraph c = outer.compile();
        for (const Strategy s : all_strategies) {
            std::fill(b.begin(), b.end(), 0);
            c.run(*exec, s);
            INFO(cfg.describe() << " " << to_string(s));
            CHECK(b == std::vector<int>(64, 12));
        }
    }
}

TEST_CASE("composition takes ownership of a moved-in graph", "[replay]") {
    auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::work_stealing, 2}.make();
    int x = 0;
    Graph inner("inner");
    inner.emit("inc", [&x] { ++x; });
    Graph outer("outer");
    outer.emit("owned", inner.compile());
    CompiledGraph c = outer.compile();
    c.run(*exec);
    c.run(*exec);
    CHECK(x == 2);
}

TEST_CASE("a graph that runs itself is refused", "[replay]") {
    auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::work_stealing, 2}.make();
    CompiledGraph* self = nullptr;
    Graph g("selfish");
    g.emit("recurse", [&self](TaskContext& ctx) { ctx.run(*self); });
    CompiledGraph c = g.compile();
    self = &c;
    CHECK_THROWS_AS(c.run(*exec), std::logic_error);
    self = nullptr;
}

TEST_CASE("wide fan-outs hand every released task on once, with exclusion classes and affinity groups",
          "[concurrency][replay]") {
    // root -> 1000 tasks -> join, and each of the first 50 of them -> 5 more (nested fan-outs).
    // Every 7th of the 1000 accumulates relaxed into one buffer (an exclusion class among the
    // fanned-out tasks: each must take the class's token). Runs repeat, so affinity finds last
    // workers and groups the released tasks by them.
    Graph g("fans");
    const DataHandle acc = g.buffer("acc", 1);
    std::vector<std::atomic<int>> runs(1 + 1000 + 250 + 1);
    std::atomic<int> inside{0};
    std::atomic<bool> overlap{false};
    std::atomic<std::uint64_t> clock{0};
    std::vector<std::uint64_t> start(runs.size()), end(runs.size());
    auto body = [&](std::uint32_t t, bool exclusive) {
        return [&, t, exclusive] {
            start[t] = clock.fetch_add(1);
            if (exclusive && inside.fetch_add(1) != 0) overlap = true;
            runs[t].fetch_add(1, std::memory_order_relaxed);  // relaxed: read after run() returns
            if (exclusive) inside.fetch_sub(1);
            end[t] = clock.fetch_add(1);
        };
    };
    const TaskId root = g.emit("root", body(0, false));
    std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
    std::vector<TaskId> wide;
    for (std::uint32_t i = 0; i < 1000; ++i) {
        const std::uint32_t t = 1 + i;
        TaskBuilder b = g.emit("wide", body(t, i % 7 == 0));
        if (i % 7 == 0) b.accumulate(acc, AccumulateOrder::relaxed);
        g.precede(root, b.id());
        edges.emplace_back(0, t);
        wide.push_back(b.id());
    }
    const std::uint32_t join = static_cast<std::uint32_t>(runs.size() - 1);
    const TaskId last = g.emit("join", body(join, false));
    for (std::uint32_t i = 0; i < 1000; ++i) {
        g.precede(wide[i], last);
        edges.emplace_back(1 + i, join);
    }
    for (std::uint32_t i = 0; i < 50; ++i)
        for (std::uint32_t k = 0; k < 5; ++k) {
            const std::uint32_t t = 1001 + 5 * i + k;
            const TaskId leaf = g.emit("leaf", body(t, false));
            g.precede(wide[i], leaf);
            g.precede(leaf, last);
            edges.emplace_back(1 + i, t);
            edges.emplace_back(t, join);
        }
    CompiledGraph c = g.compile();
    for (const ExecutorConfig& cfg : all_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : {Strategy::fine, Strategy::affinity, Strategy::coarse})
            for (int rep = 0; rep < 3; ++rep) {
                for (auto& r : runs) r.store(0, std::memory_order_relaxed);  // relaxed: published by run()
                overlap = false;
                c.run(*exec, s);
                INFO(cfg.describe() << " " << to_string(s) << " rep " << rep);
                for (std::size_t t = 0; t < runs.size(); ++t) REQUIRE(runs[t].load() == 1);
                for (const auto& [a, b] : edges) REQUIRE(end[a] < start[b]);
                CHECK_FALSE(overlap.load());
            }
    }
}

TEST_CASE("exactly-once under stress", "[.stress][concurrency]") {
    // Sized by SETTEE_STRESS_ROUNDS (default 24: every shape three times, with three seeds and
    // sizes; 50 rounds took 50 s of scripts/test's release phase).
    const char* env = std::getenv("SETTEE_STRESS_ROUNDS");
    const int rounds = env ? std::atoi(env) : 24;
    for (int round = 0; round < rounds; ++round) {
        const Shape shape = all_shapes[static_cast<std::size_t>(round) % all_shapes.size()];
        const SyntheticGraph sg = make_synthetic_graph(shape, 2000 + 37 * static_cast<std::uint32_t>(round),
                                                       static_cast<std::uint64_t>(round));
        Recorder rec(sg.size());
        CompiledGraph c = build(sg, rec, 1 + static_cast<std::uint32_t>(round % 50));
        for (const ExecutorConfig& cfg : few_executor_configs()) {
            auto exec = cfg.make();
            for (const Strategy s : all_strategies)
                for (int rep = 0; rep < 5; ++rep) {
                    rec.reset();
                    c.run(*exec, s);
                    INFO(sg.describe() << " on " << cfg.describe() << " with " << to_string(s));
                    check_run(sg, rec);
                }
        }
    }
}
