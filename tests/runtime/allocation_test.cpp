// Replaying a compiled graph performs no heap allocation: counted by the replaced global
// operator new of this test executable (allocation_counter.cpp), on every thread, during run() only.
#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <vector>

#include "allocation_counter.hpp"
#include "random_program.hpp"
#include "settee/runtime/graph.hpp"
#include "settee/runtime/synthetic_graph.hpp"
#include "test_executors.hpp"

using namespace settee::runtime;
using namespace settee::runtime::test;

namespace {

/// Allocations during `runs` replays. Background workers of a fresh executor allocate their
/// fibers when they start, which may happen during the first counted window on a loaded
/// machine: that is the executor starting, not the replay. So up to three windows are counted
/// and the smallest count returned; an allocation made by the replay itself appears in every
/// window.
std::uint64_t allocations_during(CompiledGraph& c, settee::scheduler::Executor& exec, const RunOptions& o, int runs) {
    std::uint64_t least = ~std::uint64_t{0};
    for (int window = 0; window < 3 && least != 0; ++window) {
        start_counting_allocations();
        for (int i = 0; i < runs; ++i) c.run(exec, o);
        least = std::min(least, stop_counting_allocations());
    }
    return least;
}

}  // namespace

TEST_CASE("the counting allocator sees allocations", "[allocation]") {
    start_counting_allocations();
    auto* p = new std::vector<int>(100);
    const std::uint64_t n = stop_counting_allocations();
    delete p;
    CHECK(n >= 1);
}

TEST_CASE("replay allocates nothing, for every strategy, traced or not", "[concurrency][allocation]") {
    // A mixed graph: an annotated random program (relaxed accumulates included) and a random DAG
    // of explicit edges beside it.
    const std::vector<Op> ops = random_program(5, 400);
    ProgramState state(ops.size());
    Graph g("mixed");
    emit_program(g, ops, state);
    const SyntheticGraph sg = make_synthetic_graph(Shape::random, 2000, 3);
    std::atomic<std::uint64_t> sum{0};
    const auto base = static_cast<std::uint32_t>(g.task_count());
    for (std::uint32_t t = 0; t < sg.size(); ++t) g.emit("r", [&sum, t] {
            sum.fetch_add(t, std::memory_order_relaxed);  // relaxed: never read concurrently
        });
    for (std::uint32_t t = 0; t < sg.size(); ++t)
        for (const std::uint32_t s : sg.successors(t)) g.precede(TaskId{base + t}, TaskId{base + s});
    CompiledGraph c = g.compile();

    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            for (const bool trace : {false, true}) {
                RunOptions o;
                o.strategy = s;
                o.trace = trace;
                c.prepare(s, exec->concurrency());
                if (trace) c.set_tracing(true);
                c.run(*exec, o);  // warm-up: executor-internal first-use work, if any
                INFO(cfg.describe() << " " << to_string(s) << (trace ? " traced" : ""));
                CHECK(allocations_during(c, *exec, o, 10) == 0);
            }
        }
    }
}

TEST_CASE("a data-dependent loop replays without allocating", "[concurrency][allocation]") {
    std::vector<double> x(16, 100.0);
    int iterations = 0;
    Graph outer("outer");
    const DataHandle xh = outer.buffer("x", 16);
    Graph body = outer.subgraph("halve");
    for (std::uint64_t b = 0; b < 4; ++b)
        body.emit("halve", [&x, b] {
                for (std::size_t i = 4 * b; i < 4 * b + 4; ++i) x[i] *= 0.5;
            }).read_write(xh.block(b, 4));
    CompiledGraph body_graph = body.compile();
    outer.emit_loop("until small", body_graph, [&] { return x[0] > 1.0 && ++iterations < 1000; }).read_write(xh);
    CompiledGraph c = outer.compile();
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            c.prepare(s, exec->concurrency());
            body_graph.prepare(s, exec->concurrency());
            std::fill(x.begin(), x.end(), 100.0);
            iterations = 0;
            c.run(*exec, s);
            std::fill(x.begin(), x.end(), 100.0);
            iterations = 0;
            RunOptions o;
            o.strategy = s;
            INFO(cfg.describe() << " " << to_string(s));
            CHECK(allocations_during(c, *exec, o, 1) == 0);
            CHECK(x[0] <= 1.0);
        }
    }
}

TEST_CASE("the first run after prepare() allocates nothing, fan-out slots included", "[concurrency][allocation]") {
    // A root releasing 64 tasks, each releasing 4: both levels go out as fan ranges, whose
    // slots are built on the first run unless prepare() built them.
    auto emit = [](Graph& g) {
        const TaskId root = g.emit("root", [] {});
        for (int i = 0; i < 64; ++i) {
            const TaskId mid = g.emit("mid", [] {});
            g.precede(root, mid);
            for (int k = 0; k < 4; ++k) g.precede(mid, g.emit("leaf", [] {}));
        }
    };
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        {
            // The executor's own first-use work (workers starting, fibers) before counting.
            Graph warm;
            emit(warm);
            CompiledGraph w = warm.compile();
            w.run(*exec);
        }
        for (const Strategy s : {Strategy::fine, Strategy::affinity, Strategy::coarse}) {
            Graph g;
            emit(g);
            CompiledGraph c = g.compile();
            c.prepare(s, exec->concurrency());
            INFO(cfg.describe() << " " << to_string(s));
            start_counting_allocations();
            c.run(*exec, s);
            CHECK(stop_counting_allocations() == 0);
        }
    }
}
