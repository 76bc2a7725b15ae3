// Observability: Chrome Trace Event JSON parses and describes the run, DOT lists every task
// with its accesses, graph and run statistics are right.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <map>
#include <string>
#include <vector>

#include "settee/runtime/graph.hpp"
#include "test_executors.hpp"

#if defined(SETTEE_TESTS_HAVE_JSON)
#include <nlohmann/json.hpp>
#endif

using namespace settee::runtime;
using namespace settee::runtime::test;

namespace {


}  // namespace

#if defined(SETTEE_TESTS_HAVE_JSON)
TEST_CASE("the Chrome trace is JSON with one complete event per task on worker tracks", "[concurrency][trace]") {
    Graph g("traced \"graph\"");
    const DataHandle x = g.buffer("x", 8);
    const TaskId first = g.emit("first", [] { spin(20000); }).write(x).category("setup");
    std::vector<TaskId> mids;
    for (std::uint64_t b = 0; b < 8; ++b)
        mids.push_back(g.emit("mid \\ " + std::to_string(b), [] { spin(20000); }).read_write(x.block(b, 8)));
    const TaskId last = g.emit("last", [] { spin(20000); }).read(x);
    CompiledGraph c = g.compile();
    c.set_tracing(true);
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            RunOptions o;
            o.strategy = s;
            o.trace = true;
            c.run(*exec, o);
            INFO(cfg.describe() << " " << to_string(s));
            const nlohmann::json j = nlohmann::json::parse(c.chrome_trace());
            REQUIRE(j.contains("traceEvents"));
            std::map<std::string, nlohmann::json> by_name;
            int complete = 0;
            for (const auto& e : j["traceEvents"]) {
                REQUIRE(e.contains("ph"));
                REQUIRE(e.contains("pid"));
                REQUIRE(e.contains("tid"));
                if (e["ph"] != "X") continue;
                ++complete;
                for (const char* key : {"name", "cat", "ts", "dur"}) REQUIRE(e.contains(key));
                CHECK(e["dur"].get<double>() >= 0);
                CHECK(e["tid"].get<int>() >= 0);
                CHECK(e["tid"].get<int>() <= static_cast<int>(exec->concurrency()));
                by_name[e["name"].get<std::string>()] = e;
            }
            CHECK(complete == 10);
            REQUIRE(by_name.count("first") == 1);
            CHECK(by_name["first"]["cat"] == "setup");
            CHECK(by_name["last"]["cat"] == "task");
            REQUIRE(by_name.count("mid \\ 3") == 1);
            // Dependencies show in the times: a successor starts after its predecessor ended.
            const double first_end = by_name["first"]["ts"].get<double>() + by_name["first"]["dur"].get<double>();
            for (std::uint64_t b = 0; b < 8; ++b) {
                const auto& m = by_name["mid \\ " + std::to_string(b)];
                CHECK(m["ts"].get<double>() >= first_end - 0.0015);
                CHECK(by_name["last"]["ts"].get<double>() >= m["ts"].get<double>() + m["dur"].get<double>() - 0.0015);
            }
            (void)first;
            (void)last;
            (void)mids;
        }
    }
}
TEST_CASE("one trace of two graphs run one after the other puts each run where it happened", "[concurrency][trace]") {
    // A step graph and the graph run after it (as a simulation runs its mechanics, then its
    // detection): the combined trace has both graphs' events on one time base, so every task
    // of the second run starts after every task of the first ended, and each event names its
    // graph. An untraced graph adds no event.
    Graph ga("first graph");
    for (int k = 0; k < 4; ++k) ga.emit("a" + std::to_string(k), [] { spin(20000); });
    Graph gb("second graph");
    for (int k = 0; k < 3; ++k) gb.emit("b" + std::to_string(k), [] { spin(20000); });
    CompiledGraph a = ga.compile(), b = gb.compile();
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        INFO(cfg.describe());
        RunOptions o;
        o.trace = true;
        a.run(*exec, o);
        b.run(*exec, o);
        const CompiledGraph* both[] = {&a, &b};
        const nlohmann::json j = nlohmann::json::parse(CompiledGraph::chrome_trace(both));
        double a_end = 0, b_start = 1e300;
        int na = 0, nb = 0;
        for (const auto& e : j["traceEvents"]) {
            if (e["ph"] != "X") continue;
            REQUIRE(e["args"].contains("graph"));
            const std::string graph = e["args"]["graph"].get<std::string>();
            const double ts = e["ts"].get<double>(), dur = e["dur"].get<double>();
            CHECK(ts >= 0);
            if (graph == "first graph") {
                ++na;
                CHECK(e["name"].get<std::string>()[0] == 'a');
                a_end = std::max(a_end, ts + dur);
            } else {
                ++nb;
                CHECK(graph == "second graph");
                CHECK(e["name"].get<std::string>()[0] == 'b');
                b_start = std::min(b_start, ts);
            }
        }
        CHECK(na == 4);
        CHECK(nb == 3);
        CHECK(b_start >= a_end - 0.0015);
        // The second graph untraced: only the first one's events.
        b.run(*exec);
        const nlohmann::json k = nlohmann::json::parse(CompiledGraph::chrome_trace(both));
        int events = 0;
        for (const auto& e : k["traceEvents"]) events += e["ph"] == "X" ? 1 : 0;
        CHECK(events == 4);
    }
    const CompiledGraph* none[] = {nullptr};
    CHECK_THROWS_AS(CompiledGraph::chrome_trace(none), std::invalid_argument);
}
TEST_CASE("a traced run shows each iteration's body tasks of a loop, on the workers that ran them", "[concurrency][trace]") {
    // A loop of 3 iterations over a body of 4 independent tasks and a tail, nested in a
    // composite: the root's trace must hold every body task of every iteration exactly once,
    // inside the loop task's interval, under the body's names and categories.
    Graph g("outer");
    const DataHandle x = g.buffer("x", 4);
    Graph body = g.subgraph("body");
    for (std::uint64_t b = 0; b < 4; ++b)
        body.emit("piece " + std::to_string(b), [] { spin(20000); }).read_write(x.block(b, 4)).category("vector");
    body.emit("tail", [] {}).read(x);
    int iterations = 0;
    g.emit_loop("loop", std::move(body), [&iterations] { return iterations++ < 3; });
    CompiledGraph c = g.compile();
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            INFO(cfg.describe() << " " << to_string(s));
            RunOptions o;
            o.strategy = s;
            o.trace = true;
            iterations = 0;
            c.run(*exec, o);
            const nlohmann::json j = nlohmann::json::parse(c.chrome_trace());
            double loop_ts = -1, loop_end = -1;
            for (const auto& e : j["traceEvents"])
                if (e["ph"] == "X" && e["name"] == "loop") {
                    loop_ts = e["ts"].get<double>();
                    loop_end = loop_ts + e["dur"].get<double>();
                    CHECK(e["cat"] == "loop");
                }
            REQUIRE(loop_ts >= 0);
            std::map<std::pair<int, int>, int> seen;  // (run, sub_task) -> events
            for (const auto& e : j["traceEvents"]) {
                if (e["ph"] != "X" || e["name"] == "loop") continue;
                REQUIRE(e["args"].contains("sub_task"));
                const int sub = e["args"]["sub_task"].get<int>(), run = e["args"]["run"].get<int>();
                ++seen[{run, sub}];
                CHECK(e["args"]["task"] == 0);
                CHECK(e["name"] == (sub < 4 ? "piece " + std::to_string(sub) : std::string("tail")));
                CHECK(e["cat"] == (sub < 4 ? "vector" : "task"));
                CHECK(e["ts"].get<double>() >= loop_ts - 0.001);
                CHECK(e["ts"].get<double>() + e["dur"].get<double>() <= loop_end + 0.001);
                CHECK(e["tid"].get<int>() >= 0);
                CHECK(e["tid"].get<int>() <= static_cast<int>(exec->concurrency()));
            }
            CHECK(seen.size() == 15);
            for (const auto& [key, count] : seen) {
                CHECK(key.first >= 0);
                CHECK(key.first < 3);
                CHECK(count == 1);
            }
        }
    }
}
#endif

TEST_CASE("the trace is empty until a traced run completes", "[trace]") {
    Graph g;
    g.emit("only", [] {});
    CompiledGraph c = g.compile();
    CHECK(c.chrome_trace().find("\"ph\":\"X\"") == std::string::npos);
    auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::serial, 1}.make();
    c.run(*exec);  // not traced
    CHECK(c.chrome_trace().find("\"ph\":\"X\"") == std::string::npos);
    RunOptions o;
    o.trace = true;
    c.run(*exec, o);
    CHECK(c.chrome_trace().find("\"name\":\"only\"") != std::string::npos);
    CHECK(c.costs_from_trace());
}

TEST_CASE("category times count the work of every task once, containers by what they ran", "[concurrency][trace]") {
    // Three "a" tasks; a loop of 4 iterations over a body of a "b" and a "c" task, the "c" one
    // running a composite of one "e" task; a "d" task running 5 parallel_for blocks. Each timed
    // task waits on the steady clock (the trace's clock) for a given time, so its duration has
    // a lower bound: the counts are exact, the times bounded below. (A sleep would not do: under
    // wine one shorter than a millisecond returns at once.) The containers (the loop, the
    // composite's task, the "d" task) must not appear: their time is the time of what they ran.
    using namespace std::chrono_literals;
    const auto busy_for = [](std::chrono::microseconds d) {
        const auto end = std::chrono::steady_clock::now() + d;
        while (std::chrono::steady_clock::now() < end) {
        }
    };
    Graph g("categories");
    const DataHandle x = g.buffer("x", 8);
    for (std::uint64_t k = 0; k < 3; ++k)
        g.emit("a" + std::to_string(k), [busy_for] { busy_for(1000us); }).write(x.block(k, 8)).category("a");
    Graph body = g.subgraph("body");
    body.emit("b", [busy_for] { busy_for(200us); }).read_write(x.block(3, 8)).category("b");
    Graph part = body.subgraph("part");
    part.emit("e", [busy_for] { busy_for(100us); }).read_write(x.block(4, 8)).category("e");
    body.emit("c", std::move(part)).category("c");
    int iterations = 0;
    g.emit_loop("loop", std::move(body), [&iterations] { return iterations++ < 4; });
    g.emit("d", [busy_for](TaskContext& ctx) {
         ctx.parallel_for("blocks", 5, [busy_for](std::size_t, std::size_t) { busy_for(300us); },
                          ParallelForOptions{1, 5});
     }).write(x.block(5, 8)).category("d");
    CompiledGraph c = g.compile();
    CHECK(c.category_times().empty());  // nothing traced yet
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            INFO(cfg.describe() << " " << to_string(s));
            RunOptions o;
            o.strategy = s;
            o.trace = true;
            iterations = 0;
            c.run(*exec, o);
            std::map<std::string, CategoryTime> by;
            for (const CategoryTime& t : c.category_times()) {
                CHECK(by.count(t.category) == 0);
                by[t.category] = t;
            }
            CHECK(by.size() == 4);
            CHECK(by["a"].tasks == 3);
            CHECK(by["b"].tasks == 4);
            CHECK(by["e"].tasks == 4);
            CHECK(by["parallel_for"].tasks == 5);
            CHECK(by["a"].busy_ns >= 3'000'000);
            CHECK(by["b"].busy_ns >= 4 * 200'000);
            CHECK(by["e"].busy_ns >= 4 * 100'000);
            CHECK(by["parallel_for"].busy_ns >= 5 * 300'000);
            CHECK(by.count("loop") == 0);
            CHECK(by.count("c") == 0);
            CHECK(by.count("d") == 0);
        }
    }
}

TEST_CASE("DOT lists every task with its reads and writes and every edge", "[dot]") {
    Graph g("pipeline");
    const DataHandle pos = g.buffer("pos", 100), force = g.buffer("force", 100);
    g.emit("compute forces", [] {}).read(pos).write(force.sub(0, 50));
    g.emit("add gravity", [] {}).accumulate(force, AccumulateOrder::relaxed);
    g.emit("integrate \"x\"", [] {}).read(force).read_write(pos);
    const CompiledGraph c = g.compile();
    const std::string dot = c.dot();
    CHECK(dot.rfind("digraph \"pipeline\" {", 0) == 0);
    CHECK(dot.find("t0 [label=\"compute forces\\nread pos\\nwrite force[0,50)\"]") != std::string::npos);
    CHECK(dot.find("accumulate (relaxed) force") != std::string::npos);
    CHECK(dot.find("integrate \\\"x\\\"\\nread force\\nread_write pos") != std::string::npos);
    CHECK(dot.find("t0 -> t1;") != std::string::npos);
    CHECK(dot.find("t1 -> t2;") != std::string::npos);
    CHECK(dot.find("t0 -> t2;") == std::string::npos);  // implied through t1, reduced
    CHECK(dot.back() == '\n');
}

TEST_CASE("graph statistics: work, span, parallelism, levels, critical path", "[stats]") {
    SECTION("chain") {
        Graph g;
        const DataHandle x = g.buffer("x");
        for (int i = 0; i < 100; ++i) g.emit("c", [] {}).read_write(x);
        const CompiledGraph c = g.compile();
        CHECK(c.stats().tasks == 100);
        CHECK(c.stats().edges == 99);
        CHECK(c.stats().levels == 100);
        CHECK(c.stats().work == 100);
        CHECK(c.stats().span == 100);
        CHECK(c.stats().parallelism == 1);
        CHECK(c.critical_path().size() == 100);
    }
    SECTION("independent") {
        Graph g;
        for (int i = 0; i < 100; ++i) g.emit("p", [] {});
        const CompiledGraph c = g.compile();
        CHECK(c.stats().levels == 1);
        CHECK(c.stats().parallelism == 100);
        CHECK(c.stats().roots == 100);
        CHECK(c.stats().sinks == 100);
    }
    SECTION("diamond with costs") {
        Graph g;
        const TaskId a = g.emit("a", [] {}).cost(1);
        const TaskId b = g.emit("b", [] {}).cost(5);
        const TaskId c2 = g.emit("c", [] {}).cost(2);
        const TaskId d = g.emit("d", [] {}).cost(1);
        g.precede(a, b);
        g.precede(a, c2);
        g.precede(b, d);
        g.precede(c2, d);
        CompiledGraph c = g.compile();
        CHECK(c.stats().work == 9);
        CHECK(c.stats().span == 7);
        CHECK(std::vector<std::uint32_t>(c.critical_path().begin(), c.critical_path().end()) ==
              std::vector<std::uint32_t>{a.value, b.value, d.value});
        c.set_cost(c2, 10);
        CHECK(c.stats().span == 12);
        CHECK(std::vector<std::uint32_t>(c.critical_path().begin(), c.critical_path().end()) ==
              std::vector<std::uint32_t>{a.value, c2.value, d.value});
    }
}

TEST_CASE("run statistics count every task once across workers", "[concurrency][stats]") {
    Graph g;
    for (int i = 0; i < 500; ++i) g.emit("p", [] { spin(500); });
    CompiledGraph c = g.compile();
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            RunOptions o;
            o.strategy = s;
            o.stats = true;
            c.run(*exec, o);
            const RunStats& r = c.last_run_stats();
            INFO(cfg.describe() << " " << to_string(s));
            CHECK(r.strategy == s);
            CHECK(r.workers == exec->concurrency());
            CHECK(r.tasks == 500);
            CHECK(r.parallelism == 500);
            std::uint64_t tasks = r.tasks_outside;
            for (const WorkerRunStats& w : r.per_worker) tasks += w.tasks;
            if (!r.per_worker.empty()) CHECK(tasks == 500);
            CHECK(r.wall_ns > 0);
        }
    }
}
