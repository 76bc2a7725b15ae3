// Recompiles that keep what was learnt: Graph::compile(CompiledGraph&& previous) hands the
// learnt costs, affinity records and static partition lists of unchanged tasks (same name,
// same accesses) to the new graph, and nothing to a task that changed. Every expected value
// is read from the previous graph itself (or from a fresh compile of the same stream, for what
// must not be inherited), never written into the test.
#include <catch2/catch.hpp>

#include <random>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "settee/runtime/cycle_error.hpp"
#include "settee/runtime/graph.hpp"
#include "test_executors.hpp"

using namespace settee::runtime;
using namespace settee::runtime::test;

namespace {

/// How the step-like stream of emit_step_stream differs from the plain one.
struct StreamChange {
    bool contact = false;  ///< one more task in object 1, emitted before its forces
    bool grown = false;    ///< object 2's first force reads one element more
    bool renamed = false;  ///< object 3's solve has another name
    /// Costs given at emit to the grown and the renamed task (0: none), so that a test can keep
    /// the lists' loads where they were: a recompile keeps inherited lists only while their
    /// heaviest load stays within 10% of a fresh plan's.
    double grown_cost = 0, renamed_cost = 0;
};

/// A step-like stream: per object o, blocks b: "force" reads x_o.block(b), accumulates
/// f_o.block(b); then "solve" reads f_o, read_writes v_o. 20 tasks without changes.
void emit_step_stream(Graph& g, StreamChange change = {}) {
    for (int o = 0; o < 4; ++o) {
        const std::string s = std::to_string(o);
        const DataHandle x = g.buffer("x" + s, 64), f = g.buffer("f" + s, 64), v = g.buffer("v" + s, 64);
        if (change.contact && o == 1) g.emit("contact", [] {}).read(x).accumulate(f).cost(1);
        for (std::uint64_t b = 0; b < 4; ++b) {
            DataHandle in = x.block(b, 4);
            const bool grown = change.grown && o == 2 && b == 0;
            if (grown) in = x.sub(0, 17);
            TaskBuilder t = g.emit("force", [] { spin(200); }).read(in).accumulate(f.block(b, 4));
            if (grown && change.grown_cost > 0) t.cost(change.grown_cost);
        }
        const bool renamed = change.renamed && o == 3;
        TaskBuilder t = g.emit(renamed ? "solve2" : "solve", [] { spin(100); }).read(f).read_write(v);
        if (renamed && change.renamed_cost > 0) t.cost(change.renamed_cost);
    }
}

/// The task of `c` emitted as number `k` among tasks named `name` (emission order).
TaskId nth_named(const CompiledGraph& c, std::string_view name, int k) {
    for (std::uint32_t t = 0; t < c.task_count(); ++t)
        if (c.task_name(TaskId{t}) == name && k-- == 0) return TaskId{t};
    FAIL("no task " << name);
    return TaskId{};
}

/// What a compiled graph knows about its tasks, copied out (the graph is moved from later).
struct Learnt {
    std::vector<double> cost;
    std::vector<int> worker;
    std::vector<std::uint32_t> list2, list3;
};

Learnt learnt_of(CompiledGraph& c) {
    Learnt l;
    for (std::uint32_t t = 0; t < c.task_count(); ++t) {
        l.cost.push_back(c.task_cost(TaskId{t}));
        l.worker.push_back(c.last_worker(TaskId{t}));
    }
    l.list2.assign(c.static_mapping(2).begin(), c.static_mapping(2).end());
    l.list3.assign(c.static_mapping(3).begin(), c.static_mapping(3).end());
    return l;
}

}  // namespace

TEST_CASE("a recompile of an unchanged stream keeps measured costs, last workers and static lists",
          "[recompile]") {
    Graph g("step");
    emit_step_stream(g);
    CompiledGraph before = g.compile();
    const std::uint32_t n = static_cast<std::uint32_t>(before.task_count());
    // Measured costs (a traced run; the serial executor's thread is worker 0 and the run
    // records it), then a set one on top, then the static partitions for 2 and 3 workers.
    auto serial = ExecutorConfig{settee::scheduler::ExecutorKind::serial, 1}.make();
    RunOptions traced;
    traced.strategy = Strategy::affinity;
    traced.trace = true;
    before.run(*serial, traced);
    REQUIRE(before.costs_from_trace());
    before.set_cost(TaskId{n - 1}, 1e6);
    const Learnt was = learnt_of(before);
    for (std::uint32_t t = 0; t < n; ++t) REQUIRE(was.worker[t] != -1);

    // A fresh compile of the same stream knows none of it: the checks below can fail.
    Graph fresh_g("step");
    emit_step_stream(fresh_g);
    CompiledGraph fresh = fresh_g.compile();
    int fresh_differs = 0;
    for (std::uint32_t t = 0; t < n; ++t)
        fresh_differs += fresh.task_cost(TaskId{t}) != was.cost[t] || fresh.last_worker(TaskId{t}) != was.worker[t];
    REQUIRE(fresh_differs > 0);

    emit_step_stream(g);
    CompiledGraph after = g.compile(std::move(before));
    REQUIRE(after.task_count() == n);
    const Learnt now = learnt_of(after);
    CHECK(now.cost == was.cost);
    CHECK(now.worker == was.worker);
    CHECK(now.list2 == was.list2);
    CHECK(now.list3 == was.list3);

    // Twice more, the second time without building any plan in between: lists that were
    // inherited but never built carry over too, and so do inherited costs.
    emit_step_stream(g);
    CompiledGraph again = g.compile(std::move(after));
    emit_step_stream(g);
    CompiledGraph third = g.compile(std::move(again));
    const Learnt last = learnt_of(third);
    CHECK(last.cost == was.cost);
    CHECK(last.worker == was.worker);
    CHECK(last.list2 == was.list2);
    CHECK(last.list3 == was.list3);
}

TEST_CASE("a recompile keeps what unchanged tasks learnt and gives nothing to changed ones", "[recompile]") {
    Graph g("step");
    emit_step_stream(g);
    CompiledGraph before = g.compile();
    const std::uint32_t n = static_cast<std::uint32_t>(before.task_count());
    // Distinct set costs, a recorded run, static partitions for 2 and 3 workers.
    for (std::uint32_t t = 0; t < n; ++t) before.set_cost(TaskId{t}, 1.0 + t);
    auto serial = ExecutorConfig{settee::scheduler::ExecutorKind::serial, 1}.make();
    before.run(*serial, Strategy::affinity);
    const Learnt was = learnt_of(before);
    for (std::uint32_t t = 0; t < n; ++t) REQUIRE(was.worker[t] != -1);

    // One task added (object 1, small), one with a grown access (object 2), one renamed
    // (object 3); the last two are given their predecessors' costs at emit, so the lists' loads
    // stay where they were and the inherited lists are kept.
    const StreamChange change{true, true, true, was.cost[nth_named(before, "force", 8).value],
                              was.cost[nth_named(before, "solve", 3).value]};
    emit_step_stream(g, change);
    CompiledGraph after = g.compile(std::move(before));
    REQUIRE(after.task_count() == n + 1);
    // The same stream compiled fresh: what a task that inherits nothing has. Given the same
    // costs, its 2-worker partition still moves some unchanged task, so the list checks below
    // test the inherited lists, not only the inherited costs.
    Graph fresh_g("step");
    emit_step_stream(fresh_g, change);
    CompiledGraph fresh = fresh_g.compile();

    const TaskId contact = nth_named(after, "contact", 0);
    const TaskId grown = nth_named(after, "force", 8);  // object 2, block 0
    const TaskId renamed = nth_named(after, "solve2", 0);
    for (const TaskId t : {contact, grown, renamed}) {
        INFO("changed task " << t.value << " (" << after.task_name(t) << ")");
        CHECK(after.task_cost(t) == fresh.task_cost(t));  // its own estimate from the emit
        CHECK(after.last_worker(t) == fresh.last_worker(t));
    }
    for (std::uint32_t t = 0; t < fresh.task_count(); ++t) fresh.set_cost(TaskId{t}, after.task_cost(TaskId{t}));

    const auto a2 = after.static_mapping(2), a3 = after.static_mapping(3), f2 = fresh.static_mapping(2);
    int differs_fresh = 0;
    for (std::uint32_t t = 0, old = 0; t < after.task_count(); ++t) {
        if (TaskId{t} == contact) continue;  // the only task without a counterpart before
        const std::uint32_t o = old++;
        if (TaskId{t} == grown || TaskId{t} == renamed) continue;
        INFO("task " << t << " (" << after.task_name(TaskId{t}) << "), previously " << o);
        CHECK(after.task_cost(TaskId{t}) == was.cost[o]);
        CHECK(after.last_worker(TaskId{t}) == was.worker[o]);
        CHECK(a2[t] == was.list2[o]);
        CHECK(a3[t] == was.list3[o]);
        differs_fresh += f2[t] != was.list2[o];
    }
    CHECK(differs_fresh > 0);
}

TEST_CASE("a recompile matches equally described tasks in emission order", "[recompile]") {
    // Objects whose buffers have the same names: their tasks look alike, "t" read_writes x and
    // "t" reads x, once per object.
    auto emit = [](Graph& g, int objects, bool front) {
        if (front) g.emit("setup", [] {}).write(g.buffer("y", 1));
        for (int o = 0; o < objects; ++o) {
            const DataHandle x = g.buffer("x", 8);
            g.emit("t", [] {}).read_write(x);
            g.emit("t", [] {}).read(x);
        }
    };
    Graph g;
    emit(g, 3, false);
    CompiledGraph before = g.compile();
    for (std::uint32_t t = 0; t < 6; ++t) before.set_cost(TaskId{t}, 10.0 + t);
    std::vector<double> was(6);
    for (std::uint32_t t = 0; t < 6; ++t) was[t] = before.task_cost(TaskId{t});

    SECTION("a task added in front: the k-th equal task inherits from the k-th") {
        emit(g, 3, true);
        CompiledGraph after = g.compile(std::move(before));
        Graph fresh_g;
        emit(fresh_g, 3, true);
        const CompiledGraph fresh = fresh_g.compile();
        CHECK(after.task_cost(TaskId{0}) == fresh.task_cost(TaskId{0}));
        for (std::uint32_t t = 0; t < 6; ++t) CHECK(after.task_cost(TaskId{t + 1}) == was[t]);
        // The previous graph is moved from: running it is an error.
        CHECK_THROWS_AS(before.run(*ExecutorConfig{settee::scheduler::ExecutorKind::serial, 1}.make()),
                        std::logic_error);
    }
    SECTION("the last object removed: the first two keep theirs") {
        emit(g, 2, false);
        CompiledGraph after = g.compile(std::move(before));
        REQUIRE(after.task_count() == 4);
        for (std::uint32_t t = 0; t < 4; ++t) CHECK(after.task_cost(TaskId{t}) == was[t]);
    }
}

namespace {

/// One task of a random stream: a name out of three, one or two accesses on different buffers
/// out of six (two per name), with one of three ranges and four modes.
struct RandomTask {
    int name = 0;
    std::vector<std::tuple<int, int, int>> accesses;  // buffer, range, mode
};

RandomTask random_task(std::mt19937& rng) {
    RandomTask t;
    t.name = static_cast<int>(rng() % 3);
    const int first = static_cast<int>(rng() % 6);
    t.accesses.emplace_back(first, static_cast<int>(rng() % 3), static_cast<int>(rng() % 4));
    if (rng() % 2 == 0)
        t.accesses.emplace_back((first + 1 + static_cast<int>(rng() % 5)) % 6, static_cast<int>(rng() % 3),
                                static_cast<int>(rng() % 4));
    return t;
}

void emit_random_stream(Graph& g, const std::vector<RandomTask>& tasks) {
    const char* names[] = {"p", "q", "r"};
    std::vector<DataHandle> buffers;
    for (int b = 0; b < 6; ++b) buffers.push_back(g.buffer(std::string(1, static_cast<char>('a' + b / 2)), 8));
    for (const RandomTask& t : tasks) {
        TaskBuilder tb = g.emit(names[t.name], [] {});
        for (const auto& [b, range, mode] : t.accesses) {
            const DataHandle h = range == 2 ? buffers[b] : buffers[b].block(static_cast<std::uint64_t>(range), 2);
            if (mode == 0) tb.read(h);
            if (mode == 1) tb.write(h);
            if (mode == 2) tb.read_write(h);
            if (mode == 3) tb.accumulate(h);
        }
    }
}

/// A task's name and accesses as the public API shows them (buffers by name).
using PublicDescription =
    std::pair<std::string, std::vector<std::tuple<std::string, std::uint64_t, std::uint64_t, int, int>>>;

std::vector<PublicDescription> public_descriptions(const CompiledGraph& c) {
    std::vector<PublicDescription> out;
    for (std::uint32_t t = 0; t < c.task_count(); ++t) {
        PublicDescription d{std::string(c.task_name(TaskId{t})), {}};
        for (const AccessRecord& a : c.accesses(TaskId{t}))
            d.second.emplace_back(std::string(c.buffer_name(a.handle.buffer())), a.handle.begin(), a.handle.end(),
                                  static_cast<int>(a.access), static_cast<int>(a.order));
        out.push_back(std::move(d));
    }
    return out;
}

}  // namespace

TEST_CASE("a recompile of a random edited stream matches a brute-force k-th-equal matching", "[recompile]") {
    // Many equal descriptions (three names, buffers named in pairs): the matching's chains and
    // probing are exercised. The expected match of each new task is the first previous task,
    // in emission order, with an equal public description that no earlier new task took.
    std::mt19937 rng(20261218);
    for (int round = 0; round < 4; ++round) {
        std::vector<RandomTask> was;
        for (int i = 0; i < 400; ++i) was.push_back(random_task(rng));
        std::vector<RandomTask> now;
        for (const RandomTask& t : was) {
            const unsigned r = rng() % 20;
            if (r == 0) continue;                        // removed
            if (r == 1) now.push_back(random_task(rng));  // inserted before it
            now.push_back(r == 2 ? random_task(rng) : t);  // changed or kept
        }
        Graph g;
        emit_random_stream(g, was);
        CompiledGraph before = g.compile();
        for (std::uint32_t t = 0; t < before.task_count(); ++t) before.set_cost(TaskId{t}, 2.0 + t);
        const std::vector<PublicDescription> old_d = public_descriptions(before);
        std::vector<double> old_cost;
        for (std::uint32_t t = 0; t < before.task_count(); ++t) old_cost.push_back(before.task_cost(TaskId{t}));

        emit_random_stream(g, now);
        CompiledGraph after = g.compile(std::move(before));
        Graph fresh_g;
        emit_random_stream(fresh_g, now);
        const CompiledGraph fresh = fresh_g.compile();
        const std::vector<PublicDescription> new_d = public_descriptions(after);
        REQUIRE(new_d.size() == now.size());
        std::vector<bool> used(old_d.size(), false);
        int matched = 0, unmatched = 0;
        for (std::uint32_t t = 0; t < new_d.size(); ++t) {
            std::size_t p = 0;
            while (p < old_d.size() && (used[p] || old_d[p] != new_d[t])) ++p;
            INFO("round " << round << " task " << t);
            if (p < old_d.size()) {
                used[p] = true;
                ++matched;
                CHECK(after.task_cost(TaskId{t}) == old_cost[p]);
            } else {
                ++unmatched;
                CHECK(after.task_cost(TaskId{t}) == fresh.task_cost(TaskId{t}));
            }
        }
        CHECK(matched > 0);
        CHECK(unmatched > 0);
    }
}

TEST_CASE("a recompile rejects a previous graph that is running", "[recompile]") {
    Graph g("step");
    CompiledGraph* running = nullptr;
    bool rejected = false;
    g.emit("recompile inside", [&] {
        Graph inner("inner");
        inner.emit("a", [] {});
        try {
            (void)inner.compile(std::move(*running));
        } catch (const std::logic_error&) {
            rejected = true;
        }
    });
    CompiledGraph before = g.compile();
    running = &before;
    before.set_cost(TaskId{0}, 7);
    const double cost = before.task_cost(TaskId{0});
    auto serial = ExecutorConfig{settee::scheduler::ExecutorKind::serial, 1}.make();
    before.run(*serial);
    CHECK(rejected);
    // Nothing was taken from it: it still runs (and rejects again) and keeps its cost.
    REQUIRE(before.task_count() == 1);
    CHECK(before.task_cost(TaskId{0}) == cost);
    rejected = false;
    before.run(*serial);
    CHECK(rejected);
}

TEST_CASE("a recompile that throws leaves the previous graph usable", "[recompile]") {
    Graph g;
    g.emit("a", [] {});
    CompiledGraph before = g.compile();
    before.set_cost(TaskId{0}, 5);
    const double cost = before.task_cost(TaskId{0});
    const TaskId a = g.emit("a", [] {}).id();
    const TaskId b = g.emit("b", [] {}).id();
    g.precede(a, b);
    g.precede(b, a);
    CHECK_THROWS_AS(g.compile(std::move(before)), CycleError);
    REQUIRE(before.task_count() == 1);
    CHECK(before.task_cost(TaskId{0}) == cost);
    before.run(*ExecutorConfig{settee::scheduler::ExecutorKind::serial, 1}.make());
    // And it can still be the previous graph of a compile that succeeds.
    Graph h;
    h.emit("a", [] {});
    CompiledGraph after = h.compile(std::move(before));
    CHECK(after.task_cost(TaskId{0}) == cost);
}

TEST_CASE("a recompile from an empty or default graph is a plain compile", "[recompile]") {
    auto emit = [](Graph& g) {
        const DataHandle x = g.buffer("x", 4);
        g.emit("w", [] {}).write(x).cost(3);
        g.emit("r", [] {}).read(x);
    };
    Graph g, fresh_g;
    emit(g);
    emit(fresh_g);
    CompiledGraph after = g.compile(CompiledGraph{});
    const CompiledGraph fresh = fresh_g.compile();
    REQUIRE(after.task_count() == fresh.task_count());
    for (std::uint32_t t = 0; t < after.task_count(); ++t) {
        CHECK(after.task_cost(TaskId{t}) == fresh.task_cost(TaskId{t}));
        CHECK(after.last_worker(TaskId{t}) == fresh.last_worker(TaskId{t}));
    }
}

TEST_CASE("a recompile carries learnt costs, not estimates given at emit", "[recompile]") {
    // "w" keeps its name and accesses but is emitted with another estimate: that one stands,
    // since nothing was learnt about the task. Once a cost is set, the set one is carried.
    auto emit = [](Graph& g, double estimate) {
        const DataHandle x = g.buffer("x", 4);
        g.emit("w", [] {}).write(x).cost(estimate);
        g.emit("r", [] {}).read(x);
    };
    Graph g, fresh_g;
    emit(g, 3);
    CompiledGraph before = g.compile();
    emit(fresh_g, 9);
    const CompiledGraph fresh = fresh_g.compile();
    REQUIRE(before.task_cost(TaskId{0}) != fresh.task_cost(TaskId{0}));
    emit(g, 9);
    CompiledGraph after = g.compile(std::move(before));
    CHECK(after.task_cost(TaskId{0}) == fresh.task_cost(TaskId{0}));

    after.set_cost(TaskId{0}, 2 * fresh.task_cost(TaskId{0}));
    const double learnt = after.task_cost(TaskId{0});
    emit(g, 9);
    CompiledGraph next = g.compile(std::move(after));
    CHECK(next.task_cost(TaskId{0}) == learnt);
}

TEST_CASE("inherited lists give way to a fresh plan when they would unbalance it", "[recompile]") {
    // Eight independent tasks of equal cost: a 2-worker plan puts four on each list. The
    // recompile keeps only the four of one list, all pinned there: kept as they are, one
    // worker would run everything while the other idles.
    auto emit = [](Graph& g, const std::vector<int>& which) {
        for (const int i : which) g.emit("t" + std::to_string(i), [] {}).write(g.buffer("b" + std::to_string(i), 1));
    };
    Graph g("objects");
    emit(g, {0, 1, 2, 3, 4, 5, 6, 7});
    CompiledGraph before = g.compile();
    const auto m = before.static_mapping(2);
    std::vector<int> kept;
    for (int i = 0; i < 8; ++i)
        if (m[i] == m[0]) kept.push_back(i);
    REQUIRE(kept.size() == 4);

    emit(g, kept);
    CompiledGraph after = g.compile(std::move(before));
    Graph fresh_g("objects");
    emit(fresh_g, kept);
    CompiledGraph fresh = fresh_g.compile();
    const auto a = after.static_mapping(2), f = fresh.static_mapping(2);
    CHECK(std::vector<std::uint32_t>(a.begin(), a.end()) == std::vector<std::uint32_t>(f.begin(), f.end()));
    std::vector<int> per_worker(2, 0);
    for (const std::uint32_t w : a) ++per_worker.at(w);
    CHECK(per_worker[0] == 2);
    CHECK(per_worker[1] == 2);
}

TEST_CASE("a recompile refuses a previous graph that the new graph runs by reference", "[recompile]") {
    Graph g("outer");
    Graph body_g = g.subgraph("body");
    body_g.emit("inner", [] {});
    CompiledGraph body = body_g.compile();
    int trips = 0;
    SECTION("as a loop body") { g.emit_loop("loop", body, [&] { return trips++ < 2; }); }
    SECTION("as a composite part") { g.emit("part", body); }
    CHECK_THROWS_AS(g.compile(std::move(body)), std::invalid_argument);
    // Nothing was compiled or destroyed: the body still runs, and so does the graph.
    auto serial = ExecutorConfig{settee::scheduler::ExecutorKind::serial, 1}.make();
    CHECK_NOTHROW(body.run(*serial));
    CompiledGraph outer = g.compile();
    CHECK_NOTHROW(outer.run(*serial));
}
