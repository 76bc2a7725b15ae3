// accumulate: deterministic by default (bitwise identical floating-point sums for every
// strategy, executor and worker count, equal to the emission-order sum); relaxed accumulates
// never run two at once and may run in any order.
#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <cstring>
#include <vector>

#include "settee/runtime/graph.hpp"
#include "test_executors.hpp"

using namespace settee::runtime;
using namespace settee::runtime::test;

namespace {

/// Contributions of widely different magnitudes: their float sum depends on the order.
double contribution(int field, std::size_t i) {
    return std::ldexp(1.0 + 0.37 * static_cast<double>((field * 7919 + static_cast<int>(i) * 104729) % 1000),
                      (field * 13 + static_cast<int>(i)) % 60 - 30);
}

}  // namespace

TEST_CASE("deterministic accumulates give the emission-order sum bitwise everywhere", "[concurrency][accumulate]") {
    constexpr int fields = 40;
    constexpr std::size_t n = 256;
    std::vector<double> force(n), want(n, 0.0);
    for (int f = 0; f < fields; ++f)
        for (std::size_t i = 0; i < n; ++i) want[i] += contribution(f, i);

    // The reversed order gives different bits: the comparison below can fail.
    std::vector<double> reversed(n, 0.0);
    for (int f = fields - 1; f >= 0; --f)
        for (std::size_t i = 0; i < n; ++i) reversed[i] += contribution(f, i);
    REQUIRE(std::memcmp(want.data(), reversed.data(), n * sizeof(double)) != 0);

    Graph g("forces");
    const DataHandle fh = g.buffer("force", n);
    g.emit("clear", [&] { std::fill(force.begin(), force.end(), 0.0); }).write(fh);
    for (int f = 0; f < fields; ++f) {
        // Half the fields add into the whole vector, half into one of four blocks each.
        const DataHandle target = f % 2 == 0 ? fh : fh.block(static_cast<std::uint64_t>(f / 2 % 4), 4);
        g.emit("field", [&force, f, target] {
             for (std::size_t i = target.begin(); i < target.end(); ++i) force[i] += contribution(f, i);
         }).accumulate(target);
    }
    CompiledGraph c = g.compile();
    // Recompute the reference with the block structure.
    std::fill(want.begin(), want.end(), 0.0);
    for (int f = 0; f < fields; ++f) {
        const DataHandle target = f % 2 == 0 ? fh : fh.block(static_cast<std::uint64_t>(f / 2 % 4), 4);
        for (std::size_t i = target.begin(); i < target.end(); ++i) want[i] += contribution(f, i);
    }
    for (const ExecutorConfig& cfg : all_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            c.run(*exec, s);
            INFO(cfg.describe() << " " << to_string(s));
            REQUIRE(std::memcmp(force.data(), want.data(), n * sizeof(double)) == 0);
        }
    }
}

TEST_CASE("relaxed accumulates never overlap in time and lose no update", "[concurrency][accumulate]") {
    constexpr int adders = 64;
    std::vector<std::uint64_t> total(32, 0);
    std::atomic<int> inside{0}, overlaps{0};
    Graph g("relaxed");
    const DataHandle t = g.buffer("total", 32);
    g.emit("clear", [&] { std::fill(total.begin(), total.end(), 0); }).write(t);
    for (int a = 0; a < adders; ++a)
        g.emit("add", [&, a] {
             if (inside.fetch_add(1) != 0) overlaps.fetch_add(1);
             const std::size_t len = a % 3 == 0 ? 32 : 16;
             for (std::size_t i = 0; i < len; ++i) total[i] += static_cast<std::uint64_t>(a + 1) * (i + 1);
             volatile int x = 0;
             for (int k = 0; k < 3000; ++k) x = x + k;
             inside.fetch_sub(1);
         }).accumulate(a % 3 == 0 ? t : t.sub(0, 16), AccumulateOrder::relaxed);
    std::vector<std::uint64_t> seen;
    g.emit("read", [&] { seen = total; }).read(t);
    CompiledGraph c = g.compile();
    // No edges between the adders: they may run in any order.
    for (std::uint32_t a = 1; a <= adders; ++a) CHECK(c.predecessors(TaskId{a}).size() == 1);

    std::vector<std::uint64_t> want(32, 0);
    for (int a = 0; a < adders; ++a)
        for (std::size_t i = 0; i < (a % 3 == 0 ? 32u : 16u); ++i) want[i] += static_cast<std::uint64_t>(a + 1) * (i + 1);
    for (const ExecutorConfig& cfg : all_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies)
            for (int rep = 0; rep < 3; ++rep) {
                c.run(*exec, s);
                INFO(cfg.describe() << " " << to_string(s));
                REQUIRE(overlaps.load() == 0);
                REQUIRE(seen == want);
            }
    }
}

TEST_CASE("relaxed accumulates are ordered against reads and writes", "[accumulate]") {
    Graph g;
    const DataHandle x = g.buffer("x", 10);
    const TaskId w = g.emit("w", [] {}).write(x);
    const TaskId a1 = g.emit("a1", [] {}).accumulate(x, AccumulateOrder::relaxed);
    const TaskId a2 = g.emit("a2", [] {}).accumulate(x, AccumulateOrder::relaxed);
    const TaskId r = g.emit("r", [] {}).read(x.sub(2, 3));
    const TaskId a3 = g.emit("a3", [] {}).accumulate(x, AccumulateOrder::relaxed);
    const CompiledGraph c = g.compile();
    auto preds = [&](TaskId t) { return std::vector<std::uint32_t>(c.predecessors(t).begin(), c.predecessors(t).end()); };
    CHECK(preds(a1) == std::vector<std::uint32_t>{w.value});
    CHECK(preds(a2) == std::vector<std::uint32_t>{w.value});
    CHECK(preds(r) == (std::vector<std::uint32_t>{a1.value, a2.value}));
    // a3 waits for the reader where it read, and for the group {a1, a2} elsewhere.
    CHECK(preds(a3) == (std::vector<std::uint32_t>{w.value, r.value}));
}

TEST_CASE("deterministic accumulates chain in emission order", "[accumulate]") {
    Graph g;
    const DataHandle x = g.buffer("x");
    const TaskId a = g.emit("a", [] {}).accumulate(x);
    const TaskId b = g.emit("b", [] {}).accumulate(x);
    const TaskId r = g.emit("r", [] {}).read(x);
    const CompiledGraph c = g.compile();
    CHECK(c.successors(a).size() == 1);
    CHECK(c.successors(a)[0] == b.value);
    CHECK(c.successors(b)[0] == r.value);
}
