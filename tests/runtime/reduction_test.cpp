// Reduction: contributors run concurrently (no edges between them), and the target receives
// ((target + s0) + s1) + ... in contributor order, bitwise, for every executor, worker count and
// strategy, on every replay.
#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <span>
#include <stdexcept>
#include <vector>

#include "settee/runtime/reduction.hpp"
#include "test_executors.hpp"

using namespace settee::runtime;
using namespace settee::runtime::test;

namespace {

/// Terms of widely different magnitudes, so a float sum depends on its order.
double term(int contributor, int k, std::size_t i) {
    const int h = (contributor * 7919 + k * 3571 + static_cast<int>(i) * 104729) % 1000;
    return std::ldexp(1.0 + 0.37 * h, (contributor * 13 + k * 5 + static_cast<int>(i)) % 60 - 30);
}

constexpr int kTermsPerContributor = 3;

/// Contributor c adds its terms into [lo, hi) of the target.
struct Range {
    std::size_t lo, hi;
};

/// The reduction's order, computed directly: s_c from zero, then target += s_c for c = 0, 1, ...
std::vector<double> reference(const std::vector<double>& initial, const std::vector<Range>& ranges, bool reversed) {
    std::vector<double> out = initial;
    const int n = static_cast<int>(ranges.size());
    for (int step = 0; step < n; ++step) {
        const int c = reversed ? n - 1 - step : step;
        for (std::size_t i = ranges[c].lo; i < ranges[c].hi; ++i) {
            double s = 0.0;
            for (int k = 0; k < kTermsPerContributor; ++k) s += term(c, k, i);
            out[i] += s;
        }
    }
    return out;
}

}  // namespace

TEST_CASE("a reduction sums contributor slots in contributor order, bitwise, everywhere", "[concurrency][accumulate]") {
    constexpr std::size_t n = 300;
    std::vector<Range> ranges;
    for (int c = 0; c < 24; ++c) {
        // Whole-target contributors and sub-range ones, some straddling combine blocks.
        if (c % 3 == 0)
            ranges.push_back({0, n});
        else
            ranges.push_back({static_cast<std::size_t>(c * 11 % 200), static_cast<std::size_t>(c * 11 % 200 + 40 + c)});
    }
    std::vector<double> initial(n);
    for (std::size_t i = 0; i < n; ++i) initial[i] = std::ldexp(1.0 + static_cast<double>(i % 17), static_cast<int>(i % 9));

    const std::vector<double> want = reference(initial, ranges, false);
    // Another order gives other bits: the bitwise comparison below can fail.
    REQUIRE(std::memcmp(want.data(), reference(initial, ranges, true).data(), n * sizeof(double)) != 0);

    std::vector<double> force(n), seen;
    std::atomic<int> contributing{0}, max_contributing{0}, bad_slots{0};  // checked on this thread
    Graph g("reduce");
    const DataHandle fh = g.buffer("force", n);
    g.emit("init", [&] { force = initial; }).write(fh);
    Reduction<double> r(g, "forces", fh, force.data(), {.blocks = 5});
    for (int c = 0; c < static_cast<int>(ranges.size()); ++c) {
        const Range rg = ranges[static_cast<std::size_t>(c)];
        r.contribute("contributor", fh.sub(rg.lo, rg.hi), [&, c, rg](std::span<double> slot) {
            const int now = contributing.fetch_add(1) + 1;
            for (int m = max_contributing.load(); now > m && !max_contributing.compare_exchange_weak(m, now);) {
            }
            if (slot.size() != rg.hi - rg.lo || std::any_of(slot.begin(), slot.end(), [](double v) { return v != 0.0; }))
                bad_slots.fetch_add(1);  // wrong size, or not zeroed on this run
            for (int k = 0; k < kTermsPerContributor; ++k)
                for (std::size_t i = rg.lo; i < rg.hi; ++i) slot[i - rg.lo] += term(c, k, i);
            volatile int spin = 0;  // long enough for contributors to overlap on a pool
            for (int k = 0; k < 20000; ++k) spin = spin + k;
            contributing.fetch_sub(1);
        });
    }
    r.finish();
    r.finish();  // idempotent
    REQUIRE_THROWS_AS(r.contribute("late", [](std::span<double>) {}), std::logic_error);
    g.emit("read", [&] { seen = force; }).read(fh);
    CompiledGraph compiled = g.compile();

    // Contributors (tasks 1..24) touch only their own slots: no predecessors at all.
    for (std::uint32_t t = 1; t <= ranges.size(); ++t) CHECK(compiled.predecessors(TaskId{t}).empty());

    bool overlapped = false;
    for (const ExecutorConfig& cfg : all_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies)
            for (int rep = 0; rep < 2; ++rep) {
                compiled.run(*exec, s);
                INFO(cfg.describe() << " " << to_string(s) << " replay " << rep);
                REQUIRE(bad_slots.load() == 0);
                REQUIRE(seen.size() == n);
                REQUIRE(std::memcmp(seen.data(), want.data(), n * sizeof(double)) == 0);
            }
        if (max_contributing.exchange(0) > 1) overlapped = true;
    }
    // With several workers, contributors did run at the same time somewhere.
    CHECK(overlapped);
}

TEST_CASE("a reduction is ordered against writes, reads and accumulates of its target", "[accumulate]") {
    Graph g("order");
    const DataHandle x = g.buffer("x", 8);
    std::vector<double> data(8, 0.0);
    const TaskId w = g.emit("w", [] {}).write(x);
    Reduction<double> r(g, "r", x, data.data(), {.blocks = 2});
    const TaskId c0 = r.contribute("c0", [](std::span<double>) {});
    const TaskId c1 = r.contribute("c1", x.sub(4, 8), [](std::span<double>) {});
    r.finish();  // combine tasks 3 (block [0,4)) and 4 (block [4,8))
    const TaskId rd = g.emit("rd", [] {}).read(x.sub(5, 6));
    const CompiledGraph c = g.compile();
    auto preds = [&](std::uint32_t t) {
        return std::vector<std::uint32_t>(c.predecessors(TaskId{t}).begin(), c.predecessors(TaskId{t}).end());
    };
    REQUIRE(c.task_count() == 6);
    CHECK(preds(c0.value).empty());
    CHECK(preds(c1.value).empty());
    CHECK(preds(3) == (std::vector<std::uint32_t>{w.value, c0.value}));             // c1 does not reach [0,4)
    CHECK(preds(4) == (std::vector<std::uint32_t>{w.value, c0.value, c1.value}));
    CHECK(preds(rd.value) == std::vector<std::uint32_t>{4});
}

TEST_CASE("a reduction rejects bad ranges and arguments", "[accumulate]") {
    Graph g;
    const DataHandle x = g.buffer("x", 8), y = g.buffer("y", 8);
    std::vector<double> data(8);
    Reduction<double> r(g, "r", x.sub(2, 6), data.data());
    CHECK_THROWS_AS(r.contribute("out", x.sub(0, 4), [](std::span<double>) {}), std::out_of_range);
    CHECK_THROWS_AS(r.contribute("other", y.sub(2, 4), [](std::span<double>) {}), std::out_of_range);
    CHECK_THROWS_AS(Reduction<double>(g, "z", x, data.data(), {.blocks = 0}), std::invalid_argument);
    CHECK_THROWS_AS(Reduction<double>(g, "z", x, nullptr), std::invalid_argument);
    CHECK(r.contributors() == 0);
    r.finish();  // nobody contributed: no task
    CHECK(g.task_count() == 0);
}
