// Tests for settee/runtime/synthetic_graph.hpp: every shape is a DAG with the structure its
// documentation states, generation is reproducible from the seed, costs follow their model.
#include "settee/runtime/synthetic_graph.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

using namespace settee::runtime;

namespace {

/// Independent acyclicity check: iterative DFS with three colours (not the library's Kahn).
bool is_acyclic(const SyntheticGraph& g) {
    enum : std::uint8_t { white, grey, black };
    std::vector<std::uint8_t> colour(g.size(), white);
    std::vector<std::pair<std::uint32_t, std::uint32_t>> stack;  // (task, next successor index)
    for (std::uint32_t root = 0; root < g.size(); ++root) {
        if (colour[root] != white) continue;
        colour[root] = grey;
        stack.push_back({root, 0});
        while (!stack.empty()) {
            auto& [t, i] = stack.back();
            const auto succ = g.successors(t);
            if (i == succ.size()) {
                colour[t] = black;
                stack.pop_back();
                continue;
            }
            const std::uint32_t s = succ[i++];
            if (colour[s] == grey) return false;
            if (colour[s] == white) {
                colour[s] = grey;
                stack.push_back({s, 0});
            }
        }
    }
    return true;
}

/// CSR invariants: both directions hold the same edge set, lists sorted, no self-loops or
/// duplicate edges, one cost per task.
void check_csr(const SyntheticGraph& g) {
    const std::uint32_t n = g.size();
    REQUIRE(g.pred_begin.size() == n + 1);
    REQUIRE(g.succ_begin.size() == n + 1);
    REQUIRE(g.pred_begin.back() == g.preds.size());
    REQUIRE(g.succ_begin.back() == g.succs.size());
    REQUIRE(g.preds.size() == g.succs.size());
    REQUIRE(g.cost_ns.size() == n);
    std::set<std::pair<std::uint32_t, std::uint32_t>> from_preds, from_succs;
    for (std::uint32_t t = 0; t < n; ++t) {
        const auto p = g.predecessors(t);
        const auto s = g.successors(t);
        REQUIRE(std::adjacent_find(p.begin(), p.end(), [](auto a, auto b) { return a >= b; }) == p.end());
        REQUIRE(std::adjacent_find(s.begin(), s.end(), [](auto a, auto b) { return a >= b; }) == s.end());
        for (std::uint32_t x : p) {
            REQUIRE(x < n);
            REQUIRE(x != t);
            from_preds.insert({x, t});
        }
        for (std::uint32_t x : s) {
            REQUIRE(x < n);
            from_succs.insert({t, x});
        }
    }
    REQUIRE(from_preds == from_succs);
}

std::uint32_t in_degree(const SyntheticGraph& g, std::uint32_t t) { return static_cast<std::uint32_t>(g.predecessors(t).size()); }
std::uint32_t out_degree(const SyntheticGraph& g, std::uint32_t t) { return static_cast<std::uint32_t>(g.successors(t).size()); }

bool same_graph(const SyntheticGraph& a, const SyntheticGraph& b) {
    return a.pred_begin == b.pred_begin && a.preds == b.preds && a.succ_begin == b.succ_begin && a.succs == b.succs &&
           a.cost_ns == b.cost_ns;
}

}  // namespace

TEST_CASE("every shape is a well-formed DAG at many sizes", "[synthetic]") {
    const auto cost = CostModel::parse("uniform:0:1000");
    for (Shape shape : all_shapes) {
        for (std::uint32_t n : {1U, 2U, 3U, 4U, 5U, 7U, 16U, 100U, 1000U, 4097U}) {
            for (std::uint64_t seed : {1ULL, 2ULL, 0xdeadbeefULL}) {
                INFO(to_string(shape) << " n=" << n << " seed=" << seed);
                const SyntheticGraph g = make_synthetic_graph(shape, n, seed, cost);
                REQUIRE(g.size() >= 1);
                REQUIRE(g.size() <= n);
                check_csr(g);
                REQUIRE(is_acyclic(g));
                const auto order = topological_order(g);
                REQUIRE(order.size() == g.size());
                std::vector<std::uint32_t> position(g.size());
                for (std::uint32_t i = 0; i < order.size(); ++i) position[order[i]] = i;
                for (std::uint32_t t = 0; t < g.size(); ++t)
                    for (std::uint32_t p : g.predecessors(t)) REQUIRE(position[p] < position[t]);
                if (shape != Shape::random)
                    for (std::uint32_t t = 0; t < g.size(); ++t)
                        for (std::uint32_t p : g.predecessors(t)) REQUIRE(p < t);
            }
        }
    }
}

TEST_CASE("chain and fanout", "[synthetic]") {
    const auto chain = make_synthetic_graph(Shape::chain, 1000, 7);
    REQUIRE(chain.size() == 1000);
    REQUIRE(chain.edge_count() == 999);
    for (std::uint32_t t = 1; t < 1000; ++t) REQUIRE(chain.predecessors(t)[0] == t - 1);
    REQUIRE(depth(chain) == 1000);

    const auto fan = make_synthetic_graph(Shape::fanout, 1000, 7);
    REQUIRE(fan.size() == 1000);
    REQUIRE(fan.edge_count() == 0);
    REQUIRE(depth(fan) == 1);
}

TEST_CASE("tree fans out then in", "[synthetic]") {
    for (std::uint32_t n : {4U, 10U, 1000U, 100000U}) {
        const auto g = make_synthetic_graph(Shape::tree, n, 1);
        const std::uint32_t d = g.width, leaves = 1U << (d - 1);
        INFO("n=" << n << " d=" << d);
        REQUIRE(g.height == leaves);
        REQUIRE(g.size() == 3 * leaves - 2);
        REQUIRE(3 * (2 * leaves) - 2 > n);  // the next depth would not fit
        REQUIRE(g.edge_count() == 2 * (2 * leaves - 2));
        REQUIRE(depth(g) == 2 * d - 1);
        std::uint32_t fan_out = 0, leaf = 0, fan_in = 0;
        for (std::uint32_t t = 0; t < g.size(); ++t) {
            const auto in = in_degree(g, t), out = out_degree(g, t);
            if (t == 0) {
                REQUIRE(in == 0);
                REQUIRE(out == 2);
            } else if (t == g.size() - 1) {
                REQUIRE(in == 2);
                REQUIRE(out == 0);
            } else if (in == 1 && out == 2) {
                ++fan_out;
            } else if (in == 1 && out == 1) {
                ++leaf;
            } else {
                REQUIRE(in == 2);
                REQUIRE(out == 1);
                ++fan_in;
            }
        }
        REQUIRE(leaf == leaves);
        REQUIRE(fan_out == leaves - 2);
        REQUIRE(fan_in == leaves - 2);
    }
    REQUIRE(make_synthetic_graph(Shape::tree, 3, 1).size() == 1);
}

TEST_CASE("forkjoin rounds", "[synthetic]") {
    const auto g = make_synthetic_graph(Shape::forkjoin, 10000, 3);
    const std::uint32_t w = g.width, r = g.height;
    REQUIRE(w == 99);
    REQUIRE(g.size() == 1 + r * (w + 1));
    REQUIRE(g.size() <= 10000);
    REQUIRE(g.edge_count() == 2ULL * w * r);
    REQUIRE(depth(g) == 2 * r + 1);
    for (std::uint32_t k = 0; k <= r; ++k) {
        const std::uint32_t join = k * (w + 1);  // task 0 is the first fork; joins fork the next round
        REQUIRE(in_degree(g, join) == (k == 0 ? 0 : w));
        REQUIRE(out_degree(g, join) == (k == r ? 0 : w));
    }
    const auto narrow = make_synthetic_graph(Shape::forkjoin, 100, 3, {}, ShapeParams{4});
    REQUIRE(narrow.width == 4);
    REQUIRE(narrow.size() == 1 + 19 * 5);
}

TEST_CASE("wavefront grid", "[synthetic]") {
    for (std::uint32_t n : {1U, 10U, 10000U, 12345U}) {
        const auto g = make_synthetic_graph(Shape::wavefront, n, 1);
        const std::uint32_t w = g.width, h = g.height;
        INFO("n=" << n << " w=" << w << " h=" << h);
        REQUIRE(g.size() == w * h);
        REQUIRE(g.edge_count() == (w - 1) * h + w * (h - 1));
        REQUIRE(depth(g) == w + h - 1);
        for (std::uint32_t y = 0; y < h; ++y)
            for (std::uint32_t x = 0; x < w; ++x) {
                std::vector<std::uint32_t> expect;
                if (y > 0) expect.push_back((y - 1) * w + x);
                if (x > 0) expect.push_back(y * w + x - 1);
                std::sort(expect.begin(), expect.end());
                const auto p = g.predecessors(y * w + x);
                REQUIRE(std::vector<std::uint32_t>(p.begin(), p.end()) == expect);
            }
    }
    const auto wide = make_synthetic_graph(Shape::wavefront, 1000, 1, {}, ShapeParams{50});
    REQUIRE(wide.width == 50);
    REQUIRE(wide.height == 20);
}

TEST_CASE("layered DAG takes 1..4 predecessors from the previous layer", "[synthetic]") {
    const auto g = make_synthetic_graph(Shape::layered, 100000, 11);
    const std::uint32_t w = g.width;
    REQUIRE(g.size() == 100000);
    REQUIRE(g.height == (100000 + w - 1) / w);
    for (std::uint32_t t = 0; t < g.size(); ++t) {
        const auto p = g.predecessors(t);
        if (t < w) {
            REQUIRE(p.empty());
            continue;
        }
        REQUIRE(p.size() >= 1);
        REQUIRE(p.size() <= 4);
        for (std::uint32_t x : p) REQUIRE(x / w == t / w - 1);
    }
    const double per_task = static_cast<double>(g.edge_count()) / g.size();
    REQUIRE(per_task > 2.4);
    REQUIRE(per_task < 2.55);
    REQUIRE(depth(g) == g.height);
}

TEST_CASE("random DAG is forward in a random order, not in id order", "[synthetic]") {
    const auto g = make_synthetic_graph(Shape::random, 100000, 5);
    REQUIRE(g.size() == 100000);
    std::uint32_t sources = 0, backward = 0;
    for (std::uint32_t t = 0; t < g.size(); ++t) {
        const auto p = g.predecessors(t);
        if (p.empty()) ++sources;
        REQUIRE(p.size() <= 4);
        for (std::uint32_t x : p) backward += x > t;
    }
    REQUIRE(sources == 1);  // the first task of the permutation
    REQUIRE(backward > g.edge_count() / 4);
    const double per_task = static_cast<double>(g.edge_count()) / g.size();
    REQUIRE(per_task > 2.4);
    REQUIRE(per_task < 2.6);
}

TEST_CASE("series-parallel is two-terminal with the requested size", "[synthetic]") {
    for (std::uint32_t n : {1U, 2U, 5U, 100U, 10000U, 200000U}) {
        for (std::uint64_t seed : {1ULL, 2ULL, 3ULL}) {
            const auto g = make_synthetic_graph(Shape::series_parallel, n, seed);
            INFO("n=" << n << " seed=" << seed);
            REQUIRE(g.size() == n);
            std::uint32_t sources = 0, sinks = 0;
            for (std::uint32_t t = 0; t < n; ++t) {
                sources += in_degree(g, t) == 0;
                sinks += out_degree(g, t) == 0;
            }
            REQUIRE(sources == 1);
            REQUIRE(sinks == 1);
            REQUIRE(is_acyclic(g));
        }
    }
    // Some parallelism: the longest path is much shorter than the task count.
    const auto big = make_synthetic_graph(Shape::series_parallel, 100000, 9);
    REQUIRE(depth(big) < 50000);
}

TEST_CASE("same seed, same graph; different seed, different random graph", "[synthetic]") {
    const auto cost = CostModel::parse("lognormal:500:1.0");
    for (Shape shape : all_shapes) {
        INFO(to_string(shape));
        const auto a = make_synthetic_graph(shape, 5000, 42, cost);
        const auto b = make_synthetic_graph(shape, 5000, 42, cost);
        REQUIRE(same_graph(a, b));
        REQUIRE(structure_hash(a) == structure_hash(b));
        const auto c = make_synthetic_graph(shape, 5000, 43, cost);
        REQUIRE(a.cost_ns != c.cost_ns);
        if (shape == Shape::layered || shape == Shape::random || shape == Shape::series_parallel) {
            REQUIRE(a.preds != c.preds);
            REQUIRE(structure_hash(a) != structure_hash(c));
        } else {
            REQUIRE(a.preds == c.preds);  // deterministic shapes ignore the seed
        }
        // The cost model does not change the structure.
        const auto d = make_synthetic_graph(shape, 5000, 42);
        REQUIRE(d.preds == a.preds);
        REQUIRE(d.pred_begin == a.pred_begin);
    }
}

TEST_CASE("cost models", "[synthetic]") {
    constexpr std::uint32_t n = 20000;
    const auto cost_of = [](const char* spec) { return make_synthetic_graph(Shape::fanout, n, 3, CostModel::parse(spec)).cost_ns; };

    for (auto c : cost_of("empty")) REQUIRE(c == 0);
    for (auto c : cost_of("fixed:250")) REQUIRE(c == 250);

    const auto uni = cost_of("uniform:100:300");
    double sum = 0;
    for (auto c : uni) {
        REQUIRE(c >= 100);
        REQUIRE(c <= 300);
        sum += static_cast<double>(c);
    }
    REQUIRE(sum / n == Approx(200).epsilon(0.02));
    REQUIRE(std::count(uni.begin(), uni.end(), 100) > 0);
    REQUIRE(std::count(uni.begin(), uni.end(), 300) > 0);

    auto par = cost_of("pareto:100:1.5:50000");
    for (auto c : par) {
        REQUIRE(c >= 100);
        REQUIRE(c <= 50000);
    }
    std::sort(par.begin(), par.end());
    // Median of Pareto(xmin, alpha) is xmin * 2^(1/alpha) ~ 158.7; the tail is heavy.
    REQUIRE(static_cast<double>(par[n / 2]) == Approx(158.7).epsilon(0.05));
    REQUIRE(par[n - 1] > 20 * par[n / 2]);

    auto logn = cost_of("lognormal:500:1");
    std::sort(logn.begin(), logn.end());
    REQUIRE(static_cast<double>(logn[n / 2]) == Approx(500).epsilon(0.05));
    REQUIRE(logn.back() <= 500000);  // default cap: 1000 x median
}

TEST_CASE("names and specs parse, errors list the valid values", "[synthetic]") {
    for (Shape s : all_shapes) REQUIRE(parse_shape(to_string(s)) == s);
    REQUIRE(parse_shape("sp") == Shape::series_parallel);
    try {
        (void)parse_shape("ladder");
        FAIL("no exception");
    } catch (const std::invalid_argument& e) {
        const std::string what = e.what();
        REQUIRE(what.find("ladder") != std::string::npos);
        for (Shape s : all_shapes) REQUIRE(what.find(to_string(s)) != std::string::npos);
    }
    for (const char* spec : {"empty", "fixed:10", "uniform:1:9", "pareto:10:1.5:1000", "lognormal:10:0.5:100"}) {
        const auto c = CostModel::parse(spec);
        const auto again = CostModel::parse(c.to_string());
        REQUIRE(again.kind == c.kind);
        REQUIRE(again.ns == c.ns);
        REQUIRE(again.max_ns == c.max_ns);
        REQUIRE(again.shape == Approx(c.shape));
    }
    for (const char* bad : {"", "fixed", "fixed:-1", "uniform:9:1", "pareto:10:0", "gauss:1", "fixed:1:2"})
        REQUIRE_THROWS_AS(CostModel::parse(bad), std::invalid_argument);
    REQUIRE_THROWS_AS(make_synthetic_graph(Shape::chain, 0, 1), std::invalid_argument);
}

TEST_CASE("contiguous clusters form a DAG", "[synthetic]") {
    for (Shape shape : all_shapes) {
        const auto g = make_synthetic_graph(shape, 3000, 8);
        const auto key = contiguous_clusters(g, 64);
        INFO(to_string(shape));
        REQUIRE(key.size() == g.size());
        REQUIRE(*std::max_element(key.begin(), key.end()) == (g.size() - 1) / 64);
        for (std::uint32_t t = 0; t < g.size(); ++t)
            for (std::uint32_t p : g.predecessors(t)) REQUIRE(key[p] <= key[t]);
    }
}

TEST_CASE("busy work", "[synthetic]") {
    const BusyWork fixed_rate(0.5);
    REQUIRE(fixed_rate.spin(0) == 0);
    REQUIRE(fixed_rate.spin(1000) == BusyWork::loop(501));
    const BusyWork calibrated;
    REQUIRE(calibrated.loops_per_ns() > 0.0);
    REQUIRE(calibrated.loops_per_ns() < 100.0);
}
