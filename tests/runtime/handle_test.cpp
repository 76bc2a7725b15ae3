// Handles know their graph and its compile generation: a handle of another graph, or one kept
// across compile(), is refused with the buffer's name instead of aliasing another buffer.
#include <catch2/catch.hpp>

#include <stdexcept>
#include <string>
#include <utility>

#include "settee/runtime/graph.hpp"

using namespace settee::runtime;
using Catch::Matchers::Contains;

TEST_CASE("a handle of another graph is refused, even with an index in range", "[builder][handle]") {
    Graph g("step"), other("other");
    const DataHandle x = g.buffer("x", 10);
    const DataHandle o = other.buffer("a", 10);  // index 0, like x
    REQUIRE(o.buffer() == x.buffer());
    TaskBuilder t = g.emit("t", [] {});
    CHECK_THROWS_AS(t.read(o), std::invalid_argument);
    CHECK_THROWS_WITH(t.read(o), Contains("another graph") && Contains("'step'") && Contains("'x'"));
    CHECK_THROWS_AS(t.write(o.sub(2, 4)), std::invalid_argument);  // sub-ranges keep the tag
    CHECK_FALSE(x.overlaps(o));
    CHECK_FALSE(bool(x == o));
    t.read(x);  // the graph's own handle still works
    // And the other way round.
    CHECK_THROWS_AS(other.emit("u", [] {}).read(x), std::invalid_argument);
}

TEST_CASE("a handle kept across compile() is refused, naming the buffer", "[builder][handle]") {
    Graph g("step");
    const DataHandle x = g.buffer("x", 10);
    g.emit("a", [] {}).write(x);
    CompiledGraph first = g.compile();
    CHECK(first.buffer_name(x.buffer()) == "x");  // the compiled graph keeps the names

    const DataHandle y = g.buffer("y", 10);  // index 0 again, in the new table
    REQUIRE(y.buffer() == x.buffer());
    TaskBuilder t = g.emit("b", [] {});
    CHECK_THROWS_AS(t.read(x), std::invalid_argument);
    CHECK_THROWS_WITH(t.read(x), Contains("'x'") && Contains("compile") && Contains("'step'"));
    CHECK_THROWS_AS(t.read(x.block(1, 2)), std::invalid_argument);
    t.read(y);
    CompiledGraph second = g.compile();
    // Two compiles later the name is gone, the error still says what happened.
    CHECK_THROWS_WITH(g.emit("c", [] {}).read(x), Contains("compile") && Contains("#0"));
    CHECK_THROWS_WITH(g.emit("d", [] {}).read(y), Contains("'y'") && Contains("compile"));
}

TEST_CASE("handles of no graph and invalid handles are refused", "[builder][handle]") {
    Graph g("step");
    g.buffer("x", 10);
    TaskBuilder t = g.emit("t", [] {});
    CHECK_THROWS_WITH(t.read(DataHandle{}), Contains("invalid") && Contains("'step'"));
    CHECK_THROWS_WITH(t.read(DataHandle(BufferId{0}, 0, 10)), Contains("no graph"));
}

TEST_CASE("a moved graph keeps accepting its handles", "[builder][handle]") {
    Graph g("step");
    const DataHandle x = g.buffer("x", 10);
    Graph moved = std::move(g);
    moved.emit("t", [] {}).read(x);
    const CompiledGraph c = moved.compile();
    REQUIRE(c.accesses(TaskId{0}).size() == 1);
    CHECK(bool(c.accesses(TaskId{0})[0].handle == x));
}

TEST_CASE("graphs built one after another get different tags", "[builder][handle]") {
    // The same address is likely reused: the clock in the seed tells them apart.
    std::uint32_t previous = 0;
    int same = 0;
    for (int i = 0; i < 100; ++i) {
        Graph g;
        const std::uint32_t tag = g.buffer("x").table_tag();
        CHECK(tag != 0);
        same += tag == previous;
        previous = tag;
    }
    CHECK(same == 0);
}
