// Dependency inference against a brute-force reference: every pair of tasks is checked for a
// conflict (overlapping ranges of one buffer, at least one side modifying, not both relaxed
// accumulates), the reference order is the transitive closure of those pairs (plus explicit
// edges), and the compiled graph's reachability must equal it exactly: no missing order (a race)
// and no extra order (lost parallelism).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <random>
#include <vector>

// The inference itself, for its segment and work counters (the library is static).
#include "../../runtime/src/dependency_inference.hpp"
#include "settee/runtime/graph.hpp"

using namespace settee::runtime;

namespace {

struct Acc {
    std::uint32_t buffer;
    std::uint64_t begin, end;
    Access access;
    AccumulateOrder order;
};

bool modifies(const Acc& a) { return a.access != Access::read; }
bool relaxed(const Acc& a) { return a.access == Access::accumulate && a.order == AccumulateOrder::relaxed; }

bool conflict(const Acc& a, const Acc& b) {
    if (a.buffer != b.buffer || a.end <= b.begin || b.end <= a.begin) return false;
    if (!modifies(a) && !modifies(b)) return false;
    if (relaxed(a) && relaxed(b)) return false;
    return true;
}

/// Dense bit rows: reach[j] has bit i when i must precede j.
using Rows = std::vector<std::vector<std::uint64_t>>;

void set_bit(std::vector<std::uint64_t>& row, std::uint32_t i) { row[i / 64] |= std::uint64_t{1} << (i % 64); }
bool get_bit(const std::vector<std::uint64_t>& row, std::uint32_t i) { return (row[i / 64] >> (i % 64)) & 1; }
void or_into(std::vector<std::uint64_t>& dst, const std::vector<std::uint64_t>& src) {
    for (std::size_t k = 0; k < dst.size(); ++k) dst[k] |= src[k];
}

/// Access kind k of 0..4: read, write, read_write, accumulate, relaxed accumulate.
void set_kind(Acc& acc, int k) {
    switch (k) {
        case 0: acc.access = Access::read; break;
        case 1: acc.access = Access::write; break;
        case 2: acc.access = Access::read_write; break;
        case 3: acc.access = Access::accumulate; break;
        default:
            acc.access = Access::accumulate;
            acc.order = AccumulateOrder::relaxed;
    }
}

struct Stream {
    std::uint32_t tasks = 0;
    std::vector<std::uint64_t> buffer_sizes;
    std::vector<std::vector<Acc>> accesses;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> explicit_edges;  // forward only
};

Stream random_stream(std::mt19937_64& rng, std::uint32_t tasks, std::uint32_t buffers, std::uint64_t size,
                     bool with_relaxed, bool with_explicit) {
    Stream s;
    s.tasks = tasks;
    s.buffer_sizes.assign(buffers, size);
    s.accesses.resize(tasks);
    std::uniform_int_distribution<int> n_acc(1, 3), kind(0, with_relaxed ? 4 : 3);
    std::uniform_int_distribution<std::uint32_t> buf(0, buffers - 1);
    std::uniform_int_distribution<std::uint64_t> pos(0, size - 1);
    std::uniform_int_distribution<int> whole(0, 4);
    for (std::uint32_t t = 0; t < tasks; ++t) {
        const int k = n_acc(rng);
        for (int a = 0; a < k; ++a) {
            Acc acc{};
            acc.buffer = buf(rng);
            if (whole(rng) == 0) {
                acc.begin = 0;
                acc.end = size;
            } else {
                std::uint64_t x = pos(rng), y = pos(rng);
                if (x > y) std::swap(x, y);
                acc.begin = x;
                acc.end = y + 1;
            }
            set_kind(acc, kind(rng));
            s.accesses[t].push_back(acc);
        }
    }
    if (with_explicit && tasks > 1) {
        std::uniform_int_distribution<std::uint32_t> task(0, tasks - 1);
        for (std::uint32_t e = 0; e < tasks / 4; ++e) {
            std::uint32_t a = task(rng), b = task(rng);
            if (a == b) continue;
            if (a > b) std::swap(a, b);
            s.explicit_edges.emplace_back(a, b);
        }
    }
    return s;
}

Rows reference_order(const Stream& s) {
    const std::size_t words = (s.tasks + 63) / 64;
    Rows reach(s.tasks, std::vector<std::uint64_t>(words, 0));
    std::vector<std::vector<std::uint32_t>> extra(s.tasks);
    for (const auto& [a, b] : s.explicit_edges) extra[b].push_back(a);
    for (std::uint32_t j = 0; j < s.tasks; ++j) {
        auto add = [&](std::uint32_t i) {
            set_bit(reach[j], i);
            or_into(reach[j], reach[i]);
        };
        for (std::uint32_t i = 0; i < j; ++i) {
            bool c = false;
            for (const Acc& a : s.accesses[i])
                for (const Acc& b : s.accesses[j]) c = c || conflict(a, b);
            if (c) add(i);
        }
        for (const std::uint32_t i : extra[j]) add(i);
    }
    return reach;
}

CompiledGraph compile_stream(const Stream& s, bool reduce, bool annotate_backwards) {
    Graph g("inference");
    std::vector<DataHandle> bufs;
    for (std::size_t b = 0; b < s.buffer_sizes.size(); ++b)
        bufs.push_back(g.buffer("b" + std::to_string(b), s.buffer_sizes[b]));
    for (std::uint32_t t = 0; t < s.tasks; ++t) g.emit("t" + std::to_string(t), [] {});
    // Annotating in reverse task order exercises the sort by task in compile().
    for (std::uint32_t k = 0; k < s.tasks; ++k) {
        const std::uint32_t t = annotate_backwards ? s.tasks - 1 - k : k;
        TaskBuilder tb = g.task(TaskId{t});
        for (const Acc& a : s.accesses[t])
            tb.access(bufs[a.buffer].sub(a.begin, a.end), a.access, a.order);
    }
    for (const auto& [a, b] : s.explicit_edges) g.precede(TaskId{a}, TaskId{b});
    CompileOptions o;
    o.reduce_edges = reduce;
    return g.compile(o);
}

Rows compiled_order(const CompiledGraph& c) {
    const auto n = static_cast<std::uint32_t>(c.task_count());
    const std::size_t words = (n + 63) / 64;
    Rows reach(n, std::vector<std::uint64_t>(words, 0));
    for (const std::uint32_t j : c.topological_order())
        for (const std::uint32_t p : c.predecessors(TaskId{j})) {
            set_bit(reach[j], p);
            or_into(reach[j], reach[p]);
        }
    return reach;
}

void check_equal(const Stream& s, const CompiledGraph& c) {
    const Rows want = reference_order(s);
    const Rows got = compiled_order(c);
    REQUIRE(got.size() == want.size());
    for (std::uint32_t j = 0; j < s.tasks; ++j)
        for (std::uint32_t i = 0; i < s.tasks; ++i) {
            if (get_bit(want[j], i) != get_bit(got[j], i)) {
                INFO("task " << i << " before task " << j << ": reference " << get_bit(want[j], i) << ", compiled "
                             << get_bit(got[j], i));
                REQUIRE(get_bit(want[j], i) == get_bit(got[j], i));
            }
        }
}

void check_csr(const CompiledGraph& c) {
    std::size_t edges = 0;
    for (std::uint32_t t = 0; t < c.task_count(); ++t) {
        const auto succ = c.successors(TaskId{t});
        edges += succ.size();
        for (std::size_t k = 1; k < succ.size(); ++k) REQUIRE(succ[k - 1] < succ[k]);  // sorted, unique
        for (const std::uint32_t s : succ) {
            const auto pred = c.predecessors(TaskId{s});
            REQUIRE(std::find(pred.begin(), pred.end(), t) != pred.end());
        }
    }
    REQUIRE(edges == c.edge_count());
}

}  // namespace

TEST_CASE("inference equals the brute-force transitive closure of conflicts", "[inference]") {
    std::mt19937_64 rng(0x1f2e3d);
    for (int round = 0; round < 400; ++round) {
        const auto tasks = static_cast<std::uint32_t>(1 + rng() % 60);
        const auto buffers = static_cast<std::uint32_t>(1 + rng() % 4);
        const std::uint64_t size = 1 + rng() % 40;
        const bool with_relaxed = round % 2 == 1;
        const bool with_explicit = round % 3 == 2;
        const Stream s = random_stream(rng, tasks, buffers, size, with_relaxed, with_explicit);
        const bool reduce = round % 4 != 0;
        const bool backwards = round % 5 == 1;
        INFO("round " << round << " tasks " << tasks << " buffers " << buffers << " size " << size << " relaxed "
                      << with_relaxed << " explicit " << with_explicit << " reduce " << reduce);
        const CompiledGraph c = compile_stream(s, reduce, backwards);
        check_csr(c);
        check_equal(s, c);
    }
}

TEST_CASE("inference is exact on a large stream of block accesses", "[inference]") {
    std::mt19937_64 rng(42);
    const Stream s = random_stream(rng, 1500, 3, 256, true, true);
    const CompiledGraph c = compile_stream(s, true, false);
    check_csr(c);
    check_equal(s, c);
}

TEST_CASE("readers of one version run concurrently, a writer waits for them all", "[inference]") {
    Graph g;
    const DataHandle x = g.buffer("x", 10);
    const TaskId w0 = g.emit("w0", [] {}).write(x);
    const TaskId r1 = g.emit("r1", [] {}).read(x);
    const TaskId r2 = g.emit("r2", [] {}).read(x.sub(0, 5));
    const TaskId w3 = g.emit("w3", [] {}).write(x);
    const CompiledGraph c = g.compile();
    CHECK(c.successors(w0).size() == 2);
    CHECK(c.predecessors(w3).size() == 2);  // WAR from both readers; WAW implied through them
    CHECK(std::vector<std::uint32_t>(c.predecessors(w3).begin(), c.predecessors(w3).end()) ==
          std::vector<std::uint32_t>{r1.value, r2.value});
    CHECK(c.edge_count() == 4);
}

TEST_CASE("disjoint sub-ranges of one buffer do not depend on each other", "[inference]") {
    Graph g;
    const DataHandle x = g.buffer("x", 100);
    for (int b = 0; b < 4; ++b) g.emit("init", [] {}).write(x.block(b, 4));
    for (int b = 0; b < 4; ++b) g.emit("step", [] {}).read_write(x.block(b, 4));
    g.emit("sum", [] {}).read(x);
    const CompiledGraph c = g.compile();
    for (std::uint32_t b = 0; b < 4; ++b) {
        CHECK(c.successors(TaskId{b}).size() == 1);
        CHECK(c.successors(TaskId{b})[0] == b + 4);
    }
    CHECK(c.predecessors(TaskId{8}).size() == 4);
    CHECK(c.stats().levels == 3);
}

TEST_CASE("one hop of transitive reduction drops implied edges", "[inference]") {
    // a -> b (explicit), a -> c, b -> c: the edge a -> c is implied.
    Graph g;
    const TaskId a = g.emit("a", [] {});
    const TaskId b = g.emit("b", [] {});
    const TaskId c = g.emit("c", [] {});
    g.precede(a, b);
    g.precede(b, c);
    g.precede(a, c);
    g.precede(a, c);  // a duplicate too
    const CompiledGraph reduced = g.compile();
    CHECK(reduced.edge_count() == 2);
    CHECK(reduced.stats().removed_edges == 1);

    Graph h;
    h.emit("a", [] {});
    h.emit("b", [] {});
    h.emit("c", [] {});
    h.precede(a, b);
    h.precede(b, c);
    h.precede(a, c);
    CompileOptions keep;
    keep.reduce_edges = false;
    CHECK(h.compile(keep).edge_count() == 3);
}

TEST_CASE("explicit edges against emission order are honoured", "[inference]") {
    Graph g;
    const TaskId a = g.emit("a", [] {});
    const TaskId b = g.emit("b", [] {});
    const TaskId c = g.emit("c", [] {});
    g.precede(c, a);  // c before a, against emission order
    g.precede(b, c);
    const CompiledGraph cg = g.compile();
    const auto order = cg.topological_order();
    std::vector<std::uint32_t> pos(3);
    for (std::uint32_t i = 0; i < 3; ++i) pos[order[i]] = i;
    CHECK(pos[b.value] < pos[c.value]);
    CHECK(pos[c.value] < pos[a.value]);
    CHECK(cg.level(a) == 2);
}

// ---- many sub-ranges of one buffer ----------------------------------------------------------

namespace {

/// A stream over one large buffer, fragmented into thousands of segments: mostly short ranges,
/// some nested around a centre (lengths growing geometrically), a few whole-buffer accesses
/// that collapse the fragments again; every access kind.
Stream fragmenting_stream(std::mt19937_64& rng, std::uint32_t tasks, std::uint64_t size) {
    Stream s;
    s.tasks = tasks;
    s.buffer_sizes = {size, 64};
    s.accesses.resize(tasks);
    std::uniform_int_distribution<std::uint64_t> pos(0, size - 1);
    std::uniform_int_distribution<int> shape(0, 99), kind(0, 4), n_acc(1, 3), len_exp(0, 10);
    for (std::uint32_t t = 0; t < tasks; ++t) {
        const int k = n_acc(rng);
        for (int a = 0; a < k; ++a) {
            Acc acc{};
            acc.buffer = 0;
            const int sh = shape(rng);
            if (sh < 1) {
                acc.begin = 0;
                acc.end = size;
            } else if (sh < 5) {
                acc.buffer = 1;  // a second, small buffer interleaved
                acc.begin = pos(rng) % 64;
                acc.end = acc.begin + 1 + pos(rng) % (64 - acc.begin);
            } else if (sh < 25) {
                const std::uint64_t c = pos(rng);
                const std::uint64_t half = std::uint64_t{1} << len_exp(rng);
                acc.begin = c > half ? c - half : 0;
                acc.end = std::min(size, c + half);
            } else {
                acc.begin = pos(rng);
                acc.end = std::min(size, acc.begin + 1 + pos(rng) % 4);
            }
            set_kind(acc, kind(rng));
            s.accesses[t].push_back(acc);
        }
    }
    return s;
}

using settee::runtime::detail::DependencyInference;

/// Runs a stream through the inference directly (accesses in task order).
void run_direct(DependencyInference& inf, const Stream& s) {
    for (std::uint32_t t = 0; t < s.tasks; ++t) {
        inf.begin_task(t);
        for (const Acc& a : s.accesses[t]) inf.access(a.buffer, a.begin, a.end, a.access, a.order);
    }
}

/// The held segments are sorted, disjoint, and cover exactly the positions touched so far.
void check_segments(const DependencyInference& inf, const Stream& s, std::uint32_t buffer) {
    std::vector<std::uint8_t> touched(s.buffer_sizes[buffer], 0);
    for (const auto& task : s.accesses)
        for (const Acc& a : task)
            if (a.buffer == buffer) std::fill(touched.begin() + a.begin, touched.begin() + a.end, 1);
    std::vector<std::uint8_t> covered(s.buffer_sizes[buffer], 0);
    const auto segs = inf.segments(buffer);
    for (std::size_t k = 0; k < segs.size(); ++k) {
        REQUIRE(segs[k].first < segs[k].second);
        if (k > 0) REQUIRE(segs[k - 1].second <= segs[k].first);
        std::fill(covered.begin() + segs[k].first, covered.begin() + segs[k].second, 1);
    }
    REQUIRE(covered == touched);
}

}  // namespace

TEST_CASE("inference is exact with thousands of overlapping and nested sub-ranges of one buffer",
          "[inference]") {
    std::mt19937_64 rng(0xfa9);
    for (int round = 0; round < 3; ++round) {
        const Stream s = fragmenting_stream(rng, 2500, 4000 + 3000 * static_cast<std::uint64_t>(round));
        INFO("round " << round);
        const CompiledGraph c = compile_stream(s, round != 1, round == 2);
        check_csr(c);
        check_equal(s, c);

        DependencyInference inf(s.tasks, 2);
        run_direct(inf, s);
        check_segments(inf, s, 0);
        check_segments(inf, s, 1);

        // With lookup hints (what compile() plans for often-accessed buffers): the same edges.
        std::size_t accesses[2] = {0, 0};
        for (const auto& task : s.accesses)
            for (const Acc& a : task) ++accesses[a.buffer];
        DependencyInference hinted(s.tasks, 2);
        hinted.plan_buffer(0, s.buffer_sizes[0], accesses[0], false);
        hinted.plan_buffer(1, s.buffer_sizes[1], accesses[1], false);
        run_direct(hinted, s);
        CHECK(hinted.edges() == inf.edges());
        check_segments(hinted, s, 0);
    }
}

TEST_CASE("inference: a write of the whole buffer collapses its fragments into one segment", "[inference]") {
    // Fragment one buffer into 5000 element segments in a scrambled order, write it whole, then
    // fragment it again: the tree shrinks to one leaf and grows back.
    constexpr std::uint32_t kN = 5000;
    std::vector<std::uint32_t> order(kN);
    std::iota(order.begin(), order.end(), 0u);
    std::shuffle(order.begin(), order.end(), std::mt19937_64(7));
    Stream s;
    s.tasks = 2 * kN + 2;
    s.buffer_sizes = {kN};
    s.accesses.resize(s.tasks);
    for (std::uint32_t k = 0; k < kN; ++k)
        s.accesses[k].push_back({0, order[k], order[k] + 1, Access::write, AccumulateOrder::deterministic});
    s.accesses[kN].push_back({0, 0, kN, Access::write, AccumulateOrder::deterministic});
    for (std::uint32_t k = 0; k < kN; ++k)
        s.accesses[kN + 1 + k].push_back(
            {0, order[kN - 1 - k], order[kN - 1 - k] + 1, Access::read, AccumulateOrder::deterministic});
    s.accesses[2 * kN + 1].push_back({0, 0, kN, Access::read_write, AccumulateOrder::deterministic});

    DependencyInference inf(s.tasks, 1);
    for (std::uint32_t t = 0; t < s.tasks; ++t) {
        inf.begin_task(t);
        for (const Acc& a : s.accesses[t]) inf.access(a.buffer, a.begin, a.end, a.access, a.order);
        if (t == kN - 1) CHECK(inf.segments(0).size() == kN);  // every element its own version
        if (t == kN) CHECK(inf.segments(0).size() == 1);
        if (t == 2 * kN) CHECK(inf.segments(0).size() == kN);  // each element read by another task
        if (t == 2 * kN + 1) CHECK(inf.segments(0).size() == 1);
    }
    // Exactly the needed edges: every element writer -> the whole write; it -> every reader;
    // every reader -> the final read_write.
    CHECK(inf.edges().size() == 3 * std::size_t{kN});
    const CompiledGraph c = compile_stream(s, true, false);
    check_csr(c);
    CHECK(c.edge_count() == 3 * std::size_t{kN});
}

TEST_CASE("inference cost per access grows like log S, not like S", "[inference]") {
    // The work counter counts segments and tree slots visited or moved. A flat sorted array
    // would move about S/2 segments per insertion (work per access growing 16x from n to 16 n);
    // a balanced tree grows by the log factor only.
    const auto work_per_access = [](std::uint32_t n, int pattern, bool hinted) {
        std::mt19937_64 rng(n + 17u * static_cast<unsigned>(pattern));
        std::vector<std::uint32_t> order(n);
        std::iota(order.begin(), order.end(), 0u);
        if (pattern == 0) std::shuffle(order.begin(), order.end(), rng);  // random positions
        // pattern 1: ascending (the wavefront benchmark's emission order); 2: descending
        if (pattern == 2) std::reverse(order.begin(), order.end());
        DependencyInference inf(n, 1);
        if (hinted) inf.plan_buffer(0, n, 3 * std::size_t{n}, false);  // as compile() plans it
        std::uint64_t accesses = 0;
        for (std::uint32_t k = 0; k < n; ++k) {
            inf.begin_task(k);
            const std::uint32_t x = order[k];
            // Read two earlier elements (as the benchmark's predecessors), write its own.
            for (const std::uint32_t p : {order[k / 2], order[k - std::min<std::uint32_t>(k, 3)]}) {
                if (p == x) continue;
                inf.access(0, p, p + 1, Access::read, AccumulateOrder::deterministic);
                ++accesses;
            }
            inf.access(0, x, x + 1, Access::write, AccumulateOrder::deterministic);
            ++accesses;
        }
        REQUIRE(inf.segments(0).size() == n);
        return static_cast<double>(inf.work()) / static_cast<double>(accesses);
    };
    for (const bool hinted : {false, true})
        for (int pattern = 0; pattern < 3; ++pattern) {
            const double small = work_per_access(2000, pattern, hinted);
            const double large = work_per_access(32000, pattern, hinted);
            INFO("pattern " << pattern << (hinted ? " with hints" : "") << ": work per access " << small
                            << " at 2000, " << large << " at 32000");
            CHECK(large < 1.5 * small);
            CHECK(large < 30.0);
        }
}

TEST_CASE("inference: element-only buffers kept per element give the tree's edges", "[inference]") {
    std::mt19937_64 rng(0xe1e);
    for (int round = 0; round < 4; ++round) {
        // Every access is one element (of a buffer at most 8x its access count), all kinds.
        const std::uint64_t size = round == 3 ? 4000 : 300;
        Stream s;
        s.tasks = 1200;
        s.buffer_sizes = {size};
        s.accesses.resize(s.tasks);
        std::uniform_int_distribution<std::uint64_t> pos(0, size - 1);
        std::uniform_int_distribution<int> kind(0, 4), n_acc(1, 4);
        for (std::uint32_t t = 0; t < s.tasks; ++t)
            for (int a = n_acc(rng); a > 0; --a) {
                Acc acc{0, pos(rng), 0, Access::read, AccumulateOrder::deterministic};
                acc.end = acc.begin + 1;
                const int k = kind(rng);
                acc.access = k == 0 ? Access::read : k == 1 ? Access::write : k == 2 ? Access::read_write
                                                                                        : Access::accumulate;
                if (k == 4) acc.order = AccumulateOrder::relaxed;
                s.accesses[t].push_back(acc);
            }
        if (round == 2) {
            // A range of several elements in a buffer planned as element-only: handled element
            // by element, still exact.
            s.accesses[600].push_back({0, 10, 200, Access::read_write, AccumulateOrder::deterministic});
            s.accesses[900].push_back({0, 0, size, Access::read, AccumulateOrder::deterministic});
        }
        std::size_t accesses = 0;
        for (const auto& task : s.accesses) accesses += task.size();
        INFO("round " << round);

        DependencyInference tree(s.tasks, 1);
        run_direct(tree, s);
        DependencyInference elements(s.tasks, 1);
        elements.plan_buffer(0, size, accesses, true);
        run_direct(elements, s);
        CHECK(elements.edges() == tree.edges());
        check_segments(elements, s, 0);
        // Per element there is no search: the work is one per element accessed.
        if (round == 2)
            CHECK(elements.work() == accesses - 2 + 190 + size);
        else
            CHECK(elements.work() == accesses);

        if (round != 2) {  // through compile() (which plans element-only buffers itself)
            const CompiledGraph c = compile_stream(s, true, false);
            check_csr(c);
            check_equal(s, c);
        }
    }
}
