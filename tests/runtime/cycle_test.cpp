// Cycles in explicit edges are reported by compile(), naming the tasks on the cycle in order.
#include <catch2/catch.hpp>

#include <algorithm>
#include <string>
#include <vector>

#include "settee/runtime/cycle_error.hpp"
#include "settee/runtime/graph.hpp"

using namespace settee::runtime;

namespace {

/// The cycle as a rotation starting at its smallest name, for order-sensitive comparison.
std::vector<std::string> canonical(std::vector<std::string> v) {
    std::rotate(v.begin(), std::min_element(v.begin(), v.end()), v.end());
    return v;
}

}  // namespace

TEST_CASE("a cycle of explicit edges names its tasks in edge order", "[cycle]") {
    Graph g("cyclic");
    const TaskId a = g.emit("a", [] {});
    const TaskId b = g.emit("b", [] {});
    const TaskId c = g.emit("c", [] {});
    const TaskId d = g.emit("d", [] {});
    const TaskId off = g.emit("off the cycle", [] {});
    g.precede(a, b);
    g.precede(b, c);
    g.precede(c, d);
    g.precede(d, b);  // b -> c -> d -> b
    g.precede(off, a);
    try {
        (void)g.compile();
        FAIL("compile() accepted a cycle");
    } catch (const CycleError& e) {
        CHECK(canonical(e.names()) == std::vector<std::string>{"b", "c", "d"});
        CHECK(e.tasks().size() == 3);
        const std::string what = e.what();
        CHECK(what.find("cyclic") != std::string::npos);
        CHECK((what.find("b -> c -> d -> b") != std::string::npos || what.find("c -> d -> b -> c") != std::string::npos ||
               what.find("d -> b -> c -> d") != std::string::npos));
    }
    CHECK(g.task_count() == 5);  // left as it was
}

TEST_CASE("a self edge is a cycle of one task", "[cycle]") {
    Graph g;
    const TaskId a = g.emit("lonely", [] {});
    g.precede(a, a);
    try {
        (void)g.compile();
        FAIL("compile() accepted a self edge");
    } catch (const CycleError& e) {
        CHECK(e.names() == std::vector<std::string>{"lonely"});
        CHECK(std::string(e.what()).find("lonely -> lonely") != std::string::npos);
    }
}

TEST_CASE("an explicit edge against an inferred dependency closes a cycle", "[cycle]") {
    Graph g;
    const DataHandle x = g.buffer("x");
    const TaskId w = g.emit("writer", [] {}).write(x);
    const TaskId r = g.emit("reader", [] {}).read(x);
    g.precede(r, w);
    try {
        (void)g.compile();
        FAIL("compile() accepted a cycle");
    } catch (const CycleError& e) {
        CHECK(canonical(e.names()) == std::vector<std::string>{"reader", "writer"});
    }
}

TEST_CASE("a large acyclic graph with backward explicit edges compiles", "[cycle]") {
    Graph g;
    constexpr std::uint32_t n = 1000;
    for (std::uint32_t i = 0; i < n; ++i) g.emit("t", [] {});
    for (std::uint32_t i = 0; i + 1 < n; ++i) g.precede(TaskId{i + 1}, TaskId{i});  // a reversed chain
    const CompiledGraph c = g.compile();
    CHECK(c.topological_order().front() == n - 1);
    CHECK(c.topological_order().back() == 0);
    CHECK(c.stats().levels == n);
}
