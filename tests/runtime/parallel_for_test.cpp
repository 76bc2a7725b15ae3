// TaskContext::parallel_for: every index exactly once, in blocks fixed by the count alone;
// several tasks fanning out at once on pools down to one worker; the first exception reaches
// run(); traced runs show the blocks.
#include <chrono>
#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "settee/runtime/runtime.hpp"
#include "test_executors.hpp"

#if defined(SETTEE_TESTS_HAVE_JSON)
#include <nlohmann/json.hpp>
#endif

using namespace settee::runtime;
using namespace settee::runtime::test;

namespace {

struct BlockSeen {
    std::size_t begin = 0, end = 0;
    int calls = 0;
};

/// Terms of widely different magnitudes, so a sum depends on its order.
double term(std::size_t i) { return std::ldexp(1.0 + static_cast<double>(i % 97) * 0.31, static_cast<int>(i % 41) - 20); }

}  // namespace

TEST_CASE("parallel_for splits by the count alone and runs every index once", "[concurrency][parallel_for]") {
    CHECK(TaskContext::parallel_for_blocks(0) == 0);
    CHECK(TaskContext::parallel_for_blocks(1) == 1);
    CHECK(TaskContext::parallel_for_blocks(10) == 10);
    CHECK(TaskContext::parallel_for_blocks(1000) == 64);
    CHECK(TaskContext::parallel_for_blocks(1000, {.grain = 100}) == 10);
    CHECK(TaskContext::parallel_for_blocks(1001, {.grain = 100}) == 11);
    CHECK(TaskContext::parallel_for_blocks(1000, {.grain = 1, .max_blocks = 0}) == 1);
    CHECK(TaskContext::parallel_for_blocks(1000, {.grain = 1, .max_blocks = 1000}) == 64);

    constexpr int tasks = 6;
    const std::vector<std::size_t> counts{0, 1, 7, 64, 1000, 20011};
    std::vector<std::vector<std::atomic<int>>> hits(tasks);
    std::vector<std::vector<BlockSeen>> seen(tasks);
    std::vector<std::vector<double>> partial(tasks);
    std::vector<double> sums(tasks);
    Graph g("fan-out");
    for (int t = 0; t < tasks; ++t) {
        const std::size_t count = counts[static_cast<std::size_t>(t)];
        hits[t] = std::vector<std::atomic<int>>(count);
        g.emit("fan", [&, t, count](TaskContext& ctx) {
            const std::uint32_t blocks = TaskContext::parallel_for_blocks(count, {.grain = 16});
            seen[t].assign(blocks, {});
            partial[t].assign(blocks, 0.0);
            ctx.parallel_for(
                "fan.block", count,
                [&, t](std::size_t b, std::size_t e, std::uint32_t k) {
                    seen[t][k].begin = b;
                    seen[t][k].end = e;
                    ++seen[t][k].calls;
                    double s = 0;
                    for (std::size_t i = b; i < e; ++i) {
                        hits[t][i].fetch_add(1, std::memory_order_relaxed);
                        s += term(i);
                    }
                    partial[t][k] = s;
                },
                {.grain = 16});
            double s = 0;
            for (const double p : partial[t]) s += p;  // block order: deterministic
            sums[t] = s;
        });
    }
    CompiledGraph c = g.compile();

    // The serial truth: the same blocks, summed in order.
    std::vector<double> want(tasks);
    for (int t = 0; t < tasks; ++t) {
        const std::size_t count = counts[static_cast<std::size_t>(t)];
        const std::uint32_t blocks = TaskContext::parallel_for_blocks(count, {.grain = 16});
        double s = 0;
        for (std::uint32_t k = 0; k < blocks; ++k) {
            const std::size_t q = count / blocks, r = count % blocks;
            const std::size_t b = k * q + std::min<std::size_t>(k, r), e = b + q + (k < r ? 1 : 0);
            double p = 0;
            for (std::size_t i = b; i < e; ++i) p += term(i);
            s += p;
        }
        want[t] = s;
    }

    std::vector<ExecutorConfig> configs = few_executor_configs();
    configs.push_back({settee::scheduler::ExecutorKind::work_stealing, 1});
    configs.push_back({settee::scheduler::ExecutorKind::work_stealing, 1, false});
    for (const ExecutorConfig& cfg : configs) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            for (auto& h : hits)
                for (auto& x : h) x.store(0);
            c.run(*exec, s);
            INFO(cfg.describe() << " " << to_string(s));
            for (int t = 0; t < tasks; ++t) {
                const std::size_t count = counts[static_cast<std::size_t>(t)];
                for (std::size_t i = 0; i < count; ++i) REQUIRE(hits[t][i].load() == 1);
                std::size_t next = 0;  // blocks tile [0, count) in order, each run once
                for (const BlockSeen& b : seen[t]) {
                    REQUIRE(b.calls == 1);
                    REQUIRE(b.begin == next);
                    REQUIRE(b.end > b.begin);
                    next = b.end;
                }
                REQUIRE(next == count);
                REQUIRE(std::memcmp(&sums[t], &want[t], sizeof(double)) == 0);
            }
        }
    }
}

TEST_CASE("the blocks of a parallel_for run at the same time on a pool", "[concurrency][parallel_for]") {
    std::atomic<int> running{0}, most{0};
    Graph g("overlap");
    g.emit("fan", [&](TaskContext& ctx) {
        ctx.parallel_for("spin", 16, [&](std::size_t, std::size_t) {
            const int now = running.fetch_add(1) + 1;
            for (int m = most.load(); now > m && !most.compare_exchange_weak(m, now);) {
            }
            volatile unsigned x = 0;  // long enough for the helpers to start
            for (unsigned k = 0; k < 200000; ++k) x = x + k;
            running.fetch_sub(1);
        });
    });
    CompiledGraph c = g.compile();
    // One run may see no overlap when the machine is loaded (a ThreadSanitizer run beside a CPU
    // hog once ran every block of every configuration on one thread): runs repeat until some
    // run on a pool overlaps two blocks, or 20 s have passed.
    bool overlapped = false;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    int runs = 0;
    while (!overlapped && (runs == 0 || std::chrono::steady_clock::now() < deadline)) {
        for (const ExecutorConfig& cfg : few_executor_configs()) {
            auto exec = cfg.make();
            c.run(*exec);
            ++runs;
            if (exec->concurrency() > 1 && most.exchange(0) > 1) overlapped = true;
            most.store(0);
        }
    }
    INFO("runs: " << runs);
    CHECK(overlapped);
}

TEST_CASE("a block that throws fails its task and the run, and the graph stays usable", "[concurrency][parallel_for]") {
    std::atomic<int> ran{0};
    bool fail = true;
    Graph g("throws");
    const DataHandle h = g.buffer("h");
    g.emit("fan", [&](TaskContext& ctx) {
         ctx.parallel_for("blocks", 640, [&](std::size_t b, std::size_t) {
             ran.fetch_add(1);
             if (fail && b == 300) throw std::runtime_error("block at 300 failed");
         });
     }).write(h);
    std::atomic<int> after{0};
    g.emit("after", [&] { after.fetch_add(1); }).read(h);
    CompiledGraph c = g.compile();
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            INFO(cfg.describe() << " " << to_string(s));
            fail = true;
            ran.store(0);
            after.store(0);
            CHECK_THROWS_WITH(c.run(*exec, s), "block at 300 failed");
            CHECK(ran.load() >= 1);
            CHECK(after.load() == 0);  // cancelled with the rest of the run
            fail = false;
            ran.store(0);
            c.run(*exec, s);
            CHECK(ran.load() == 64);
            CHECK(after.load() == 1);
        }
    }
}

#if defined(SETTEE_TESTS_HAVE_JSON)
TEST_CASE("a traced run shows the blocks of a parallel_for", "[concurrency][parallel_for][trace]") {
    Graph g("traced fan-out");
    const DataHandle h = g.buffer("h");
    g.emit("fan", [](TaskContext& ctx) {
         ctx.parallel_for("pairs", 100, [](std::size_t b, std::size_t e) {
             volatile double x = 0;
             for (std::size_t i = b; i < e; ++i)
                 for (int k = 0; k < 2000; ++k) x = x + 1.0;
         }, {.grain = 10});
     }).write(h);
    g.emit("tail", [] {}).read(h);
    CompiledGraph c = g.compile();
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        RunOptions o;
        o.trace = true;
        c.run(*exec, o);
        INFO(cfg.describe());
        const nlohmann::json j = nlohmann::json::parse(c.chrome_trace());
        std::vector<int> blocks(10, 0);
        double fan_ts = -1, fan_end = -1;
        for (const auto& e : j["traceEvents"]) {
            if (e["ph"] != "X") continue;
            if (e["name"] == "fan") {
                fan_ts = e["ts"].get<double>();
                fan_end = fan_ts + e["dur"].get<double>();
            }
        }
        REQUIRE(fan_ts >= 0);
        for (const auto& e : j["traceEvents"]) {
            if (e["ph"] != "X" || e["cat"] != "parallel_for") continue;
            CHECK(e["name"] == "pairs");
            CHECK(e["args"]["task"] == 0);
            CHECK(e["args"]["blocks"] == 10);
            const int k = e["args"]["block"].get<int>();
            REQUIRE(k >= 0);
            REQUIRE(k < 10);
            ++blocks[static_cast<std::size_t>(k)];
            CHECK(e["ts"].get<double>() >= fan_ts);  // inside the task that fanned out
            CHECK(e["ts"].get<double>() + e["dur"].get<double>() <= fan_end + 0.001);
            CHECK(e["tid"].get<int>() >= 0);
            CHECK(e["tid"].get<int>() <= static_cast<int>(exec->concurrency()));
        }
        CHECK(blocks == std::vector<int>(10, 1));
    }
}
#endif
