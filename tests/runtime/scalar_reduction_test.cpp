// ScalarReduction: partials folded in a tree fixed by the block count, so the bits are those of
// a serial fold in the same tree for every executor, worker count and strategy; the result is
// read by later tasks through its handle and by loop conditions.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "settee/runtime/runtime.hpp"
#include "test_executors.hpp"

using namespace settee::runtime;
using namespace settee::runtime::test;

namespace {

/// Values of widely different magnitudes and both signs, so a sum depends on its order.
double value_at(std::size_t i) {
    const int h = static_cast<int>((i * 2654435761u) % 1000);
    const double v = std::ldexp(1.0 + 0.37 * h, static_cast<int>(i * 6 % 60) - 30);
    return (i * 5) % 7 < 3 ? -v : v;
}

/// The block's partial: a left-to-right sum of its elements.
double block_sum(const std::vector<double>& v, std::size_t lo, std::size_t hi) {
    double s = 0;
    for (std::size_t i = lo; i < hi; ++i) s += v[i];
    return s;
}

std::pair<std::size_t, std::size_t> block_range(std::size_t n, std::uint32_t k, std::uint32_t blocks) {
    const std::size_t q = n / blocks, r = n % blocks;
    const std::size_t b = k * q + std::min<std::size_t>(k, r);
    return {b, b + q + (k < r ? 1 : 0)};
}

/// The documented tree, written out independently: split [lo, hi) at lo + (hi - lo) / 2.
double tree(const std::vector<double>& p, std::size_t lo, std::size_t hi) {
    if (hi - lo == 1) return p[lo];
    const std::size_t mid = lo + (hi - lo) / 2;
    return tree(p, lo, mid) + tree(p, mid, hi);
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }


}  // namespace

TEST_CASE("a scalar reduction folds its partials in the fixed tree, bitwise, everywhere", "[concurrency][reduction]") {
    constexpr std::size_t n = 1000;
    std::vector<double> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = value_at(i);
    for (const std::uint32_t blocks : {1u, 5u, 16u, 37u}) {
        std::vector<double> partial(blocks);
        for (std::uint32_t k = 0; k < blocks; ++k) {
            const auto [lo, hi] = block_range(n, k, blocks);
            partial[k] = block_sum(v, lo, hi);
        }
        const double want = tree(partial, 0, blocks);
        if (blocks >= 5) {
            // A left-to-right fold gives other bits: the comparisons below can fail.
            double serial = 0;
            for (const double p : partial) serial += p;
            REQUIRE_FALSE(same_bits(serial, want));
        }

        Graph g("dot");
        const DataHandle vh = g.buffer("v", n);
        ScalarReduction<double> sum(g, "sum", blocks, -1.0);
        for (std::uint32_t k = 0; k < blocks; ++k) {
            const auto [lo, hi] = block_range(n, k, blocks);
            sum.partial("part", k, [&v, lo = lo, hi = hi, k] {
                   spin(static_cast<int>(k % 4) * 3000);  // finish in varying order
                   return block_sum(v, lo, hi);
               }).read(vh.block(k, blocks));
        }
        sum.finish();
        double seen = 0;
        const TaskId reader = g.emit("reader", [&seen, sum] { seen = sum.value(); }).read(sum.result());
        CompiledGraph c = g.compile();
        CHECK(c.predecessors(reader).size() == 1);  // the combine, inferred from the handle
        CHECK(sum.value() == -1.0);

        for (const ExecutorConfig& cfg : kPerturb || kTsan ? few_executor_configs() : all_executor_configs()) {
            auto exec = cfg.make();
            for (const Strategy s : all_strategies)
                for (int rep = 0; rep < 2; ++rep) {
                    seen = 0;
                    c.run(*exec, s);
                    INFO(blocks << " blocks, " << cfg.describe() << " " << to_string(s) << " replay " << rep);
                    REQUIRE(same_bits(seen, want));
                    REQUIRE(same_bits(sum.value(), want));
                }
        }
    }
}

TEST_CASE("a scalar reduction of small vectors, and a maximum", "[concurrency][reduction]") {
    constexpr std::uint32_t blocks = 12;
    using V3 = std::array<double, 3>;
    std::vector<V3> parts(blocks);
    std::vector<double> heights(blocks);
    for (std::uint32_t k = 0; k < blocks; ++k) {
        parts[k] = {value_at(k), value_at(k + 100), value_at(k + 200)};
        heights[k] = value_at(k + 300);
    }
    Graph g("vec");
    ScalarReduction<V3> moment(g, "moment", blocks);
    ScalarReduction<double, Max> top(g, "top", blocks, -INFINITY);
    for (std::uint32_t k = 0; k < blocks; ++k) {
        moment.partial("m", k, [&parts, k] { return parts[k]; });
        top.partial("h", k, [&heights, k] { return heights[k]; });
    }
    moment.finish();
    top.finish();
    CompiledGraph c = g.compile();

    V3 want{};
    for (std::size_t i = 0; i < 3; ++i) {
        std::vector<double> column(blocks);
        for (std::uint32_t k = 0; k < blocks; ++k) column[k] = parts[k][i];
        want[i] = tree(column, 0, blocks);
    }
    double highest = -INFINITY;
    for (const double h : heights) highest = h > highest ? h : highest;

    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            c.run(*exec, s);
            INFO(cfg.describe() << " " << to_string(s));
            for (std::size_t i = 0; i < 3; ++i) REQUIRE(same_bits(moment.value()[i], want[i]));
            REQUIRE(top.value() == highest);
        }
    }
}

TEST_CASE("a loop condition reads a norm reduced in the loop's body", "[concurrency][reduction][loop]") {
    // Each iteration scales every element by 0.75 and reduces the squared norm; the loop runs
    // while the norm is above 1. The serial loop below does the same in the same tree order.
    constexpr std::size_t n = 256;
    constexpr std::uint32_t blocks = 16;
    std::vector<double> init(n);
    for (std::size_t i = 0; i < n; ++i) init[i] = 1.0 + value_at(i) * 1e-3 + static_cast<double>(i % 7);

    int want_trips = 0;
    double want_norm = 0;
    {
        std::vector<double> x = init;
        std::vector<double> p(blocks);
        for (;;) {
            for (double& e : x) e *= 0.75;
            for (std::uint32_t k = 0; k < blocks; ++k) {
                const auto [lo, hi] = block_range(n, k, blocks);
                double s = 0;
                for (std::size_t i = lo; i < hi; ++i) s += x[i] * x[i];
                p[k] = s;
            }
            ++want_trips;
            want_norm = std::sqrt(tree(p, 0, blocks));
            if (!(want_norm > 1.0)) break;
        }
        REQUIRE(want_trips > 5);
    }

    std::vector<double> x;
    int trips = 0;
    Graph outer("solve");
    const DataHandle xh = outer.buffer("x", n);
    Graph body = outer.subgraph("scale");
    ScalarReduction<double> norm2(body, "norm2", blocks);
    for (std::uint32_t k = 0; k < blocks; ++k) {
        const auto [lo, hi] = block_range(n, k, blocks);
        norm2.partial("scale+square", k, [&x, lo = lo, hi = hi] {
                 double s = 0;
                 for (std::size_t i = lo; i < hi; ++i) {
                     x[i] *= 0.75;
                     s += x[i] * x[i];
                 }
                 return s;
             }).read_write(xh.block(k, blocks));
    }
    norm2.finish();
    outer.emit_loop("loop", std::move(body), [&trips, norm2] { return trips++ == 0 || std::sqrt(norm2.value()) > 1.0; });
    CompiledGraph c = outer.compile();
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            x = init;
            trips = 0;
            c.run(*exec, s);
            INFO(cfg.describe() << " " << to_string(s));
            REQUIRE(trips - 1 == want_trips);  // the condition ran once more, and said no
            REQUIRE(same_bits(std::sqrt(norm2.value()), want_norm));
        }
    }
}

TEST_CASE("a scalar reduction rejects missing, repeated and out-of-range blocks", "[reduction]") {
    Graph g("bad");
    CHECK_THROWS_AS(ScalarReduction<double>(g, "none", 0), std::invalid_argument);
    ScalarReduction<double> r(g, "r", 3);
    r.partial("p", 0, [] { return 1.0; });
    CHECK_THROWS_AS(r.partial("p", 0, [] { return 1.0; }), std::logic_error);
    CHECK_THROWS_AS(r.partial("p", 3, [] { return 1.0; }), std::out_of_range);
    CHECK_THROWS_WITH(r.finish(), Catch::Contains("'r'") && Catch::Contains("block 1"));
    r.partial("p", 1, [] { return 2.0; });
    r.partial("p", 2, [] { return 4.0; });
    r.finish();
    CHECK_THROWS_AS(r.finish(), std::logic_error);
    CHECK_THROWS_AS(r.partial("p", 2, [] { return 1.0; }), std::logic_error);
    CompiledGraph c = g.compile();
    auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::serial, 1}.make();
    c.run(*exec);
    CHECK(r.value() == 7.0);
}

TEST_CASE("a scalar reduction can store its result into storage bound at run time", "[concurrency][reduction][binding]") {
    constexpr std::uint32_t blocks = 8;
    Graph g("into bound");
    const DataHandle energies = g.buffer<double>("energies", 3);
    ScalarReduction<double> kinetic(g, "kinetic", blocks);
    for (std::uint32_t k = 0; k < blocks; ++k) kinetic.partial("ke", k, [k] { return value_at(k); });
    CHECK_THROWS_AS(ScalarReduction<double>(kinetic).finish(energies.sub(0, 2)), std::invalid_argument);
    kinetic.finish(energies.sub(1, 2));
    double seen = 0;
    g.emit("reader", [&seen, energies](TaskContext& ctx) { seen = ctx.data<const double>(energies)[1]; }).read(energies);
    CompiledGraph c = g.compile();
    std::vector<double> part(blocks);
    for (std::uint32_t k = 0; k < blocks; ++k) part[k] = value_at(k);
    const double want = tree(part, 0, blocks);
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            std::vector<double> e(3, -1.0);  // fresh storage every run
            c.bind(energies, e);
            c.run(*exec, s);
            INFO(cfg.describe() << " " << to_string(s));
            REQUIRE(same_bits(e[1], want));
            REQUIRE(e[0] == -1.0);
            REQUIRE(e[2] == -1.0);
            REQUIRE(same_bits(seen, want));
        }
    }
}
