// synthetic_graph.cpp — generators for settee/runtime/synthetic_graph.hpp.
//
// Every generator emits edges (from, to) into an EdgeList; to_csr() then builds both CSR
// directions with a counting sort, so all shapes share one O(n + e) construction path and the
// per-task predecessor / successor lists come out sorted. Random shapes draw from Rng, a
// xoshiro256** seeded through SplitMix64 (Blackman & Vigna, "Scrambled linear pseudorandom number
// generators", 2018); bounded integers use rejection on the modulo bias so the stream is the same
// on every platform.
#include "settee/runtime/synthetic_graph.hpp"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <utility>

namespace settee::runtime {
namespace {

// Stream tags mixed into the seed: structure and costs are independent draws.
constexpr std::uint64_t kStructureStream = 0x7374'7275'6374'7572ULL;  // "structur"
constexpr std::uint64_t kCostStream = 0x636f'7374'636f'7374ULL;       // "costcost"

std::uint64_t splitmix64(std::uint64_t& state) noexcept {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

class Rng {
public:
    Rng(std::uint64_t seed, std::uint64_t stream) noexcept {
        std::uint64_t sm = seed ^ stream;
        for (auto& word : s_) word = splitmix64(sm);
    }

    std::uint64_t next() noexcept {
        const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
        const std::uint64_t t = s_[1] << 17;
        s_[2] ^= s_[0];
        s_[3] ^= s_[1];
        s_[1] ^= s_[2];
        s_[0] ^= s_[3];
        s_[2] ^= t;
        s_[3] = rotl(s_[3], 45);
        return result;
    }

    /// Uniform in [0, bound), bound > 0.
    std::uint64_t below(std::uint64_t bound) noexcept {
        const std::uint64_t threshold = (0 - bound) % bound;  // 2^64 mod bound
        std::uint64_t x = next();
        while (x < threshold) x = next();
        return x % bound;
    }

    /// Uniform in (0, 1].
    double unit_open_closed() noexcept { return static_cast<double>((next() >> 11) + 1) * 0x1.0p-53; }

private:
    static std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }
    std::uint64_t s_[4];
};

struct Edge {
    std::uint32_t from, to;
};

using EdgeList = std::vector<Edge>;

void to_csr(std::uint32_t n, const EdgeList& edges, SyntheticGraph& g) {
    g.pred_begin.assign(std::size_t{n} + 1, 0);
    g.succ_begin.assign(std::size_t{n} + 1, 0);
    for (const Edge& e : edges) {
        ++g.pred_begin[e.to + 1];
        ++g.succ_begin[e.from + 1];
    }
    std::partial_sum(g.pred_begin.begin(), g.pred_begin.end(), g.pred_begin.begin());
    std::partial_sum(g.succ_begin.begin(), g.succ_begin.end(), g.succ_begin.begin());

    g.preds.resize(edges.size());
    std::vector<std::uint32_t> fill(g.pred_begin.begin(), g.pred_begin.end() - 1);
    for (const Edge& e : edges) g.preds[fill[e.to]++] = e.from;
    for (std::uint32_t t = 0; t < n; ++t)
        std::sort(g.preds.begin() + g.pred_begin[t], g.preds.begin() + g.pred_begin[t + 1]);

    // Walking targets in ascending order appends to each successor list in ascending order.
    g.succs.resize(edges.size());
    fill.assign(g.succ_begin.begin(), g.succ_begin.end() - 1);
    for (std::uint32_t t = 0; t < n; ++t)
        for (std::uint32_t i = g.pred_begin[t]; i < g.pred_begin[t + 1]; ++i) g.succs[fill[g.preds[i]]++] = t;
}

void gen_chain(std::uint32_t n, EdgeList& edges, SyntheticGraph& g) {
    edges.reserve(n - 1);
    for (std::uint32_t t = 1; t < n; ++t) edges.push_back({t - 1, t});
    g.width = n;
    g.height = 1;
}

std::uint32_t gen_tree(std::uint32_t n, EdgeList& edges, SyntheticGraph& g) {
    // Largest depth d with 3 * 2^(d-1) - 2 <= n.
    std::uint32_t d = 1;
    while (d < 31 && 3ULL * (1ULL << d) - 2 <= n) ++d;
    const std::uint32_t leaves = 1U << (d - 1);
    const std::uint32_t out_nodes = 2 * leaves - 1;
    const std::uint32_t first_leaf = leaves - 1;
    for (std::uint32_t i = 0; i < first_leaf; ++i) {
        edges.push_back({i, 2 * i + 1});
        edges.push_back({i, 2 * i + 2});
    }
    // In-tree: level by level, node j of a level joins nodes 2j and 2j+1 of the level below.
    std::uint32_t below_begin = first_leaf, below_size = leaves, next = out_nodes;
    while (below_size > 1) {
        const std::uint32_t level_begin = next;
        for (std::uint32_t j = 0; j < below_size / 2; ++j, ++next) {
            edges.push_back({below_begin + 2 * j, next});
            edges.push_back({below_begin + 2 * j + 1, next});
        }
        below_begin = level_begin;
        below_size /= 2;
    }
    g.width = d;
    g.height = leaves;
    return next;
}

std::uint32_t gen_forkjoin(std::uint32_t n, std::uint32_t width, EdgeList& edges, SyntheticGraph& g) {
    if (n < 3) {
        g.width = 0;
        g.height = 0;
        return 1;
    }
    std::uint32_t w = width != 0 ? width
                                 : static_cast<std::uint32_t>(std::lround(std::sqrt(static_cast<double>(n)))) - 1;
    w = std::clamp<std::uint32_t>(w, 1, n - 2);
    const std::uint32_t rounds = (n - 1) / (w + 1);
    edges.reserve(2ULL * w * rounds);
    std::uint32_t fork = 0;
    for (std::uint32_t r = 0; r < rounds; ++r) {
        const std::uint32_t base = 1 + r * (w + 1), join = base + w;
        for (std::uint32_t k = 0; k < w; ++k) {
            edges.push_back({fork, base + k});
            edges.push_back({base + k, join});
        }
        fork = join;
    }
    g.width = w;
    g.height = rounds;
    return 1 + rounds * (w + 1);
}

std::uint32_t gen_wavefront(std::uint32_t n, std::uint32_t width, EdgeList& edges, SyntheticGraph& g) {
    const std::uint32_t w =
        width != 0 ? std::min(width, n)
                   : std::max<std::uint32_t>(1, static_cast<std::uint32_t>(std::sqrt(static_cast<double>(n))));
    const std::uint32_t h = n / w;
    edges.reserve(2ULL * w * h);
    for (std::uint32_t y = 0; y < h; ++y)
        for (std::uint32_t x = 0; x < w; ++x) {
            const std::uint32_t id = y * w + x;
            if (x > 0) edges.push_back({id - 1, id});
            if (y > 0) edges.push_back({id - w, id});
        }
    g.width = w;
    g.height = h;
    return w * h;
}

/// Draws `count` distinct values from [lo, lo + range) (count <= range, count small).
void draw_distinct(Rng& rng, std::uint32_t lo, std::uint32_t range, std::uint32_t count, std::uint32_t* out) {
    for (std::uint32_t k = 0; k < count;) {
        const auto v = lo + static_cast<std::uint32_t>(rng.below(range));
        if (std::find(out, out + k, v) == out + k) out[k++] = v;
    }
}

void gen_layered(std::uint32_t n, std::uint32_t width, Rng& rng, EdgeList& edges, SyntheticGraph& g) {
    const std::uint32_t w =
        width != 0 ? std::min(width, n)
                   : std::max<std::uint32_t>(1, static_cast<std::uint32_t>(std::lround(std::sqrt(static_cast<double>(n)))));
    edges.reserve(n * 5ULL / 2);
    std::uint32_t chosen[4];
    for (std::uint32_t t = w; t < n; ++t) {
        const std::uint32_t prev_begin = (t / w - 1) * w;
        const auto in_degree = std::min<std::uint32_t>(1 + static_cast<std::uint32_t>(rng.below(4)), w);
        draw_distinct(rng, prev_begin, w, in_degree, chosen);
        for (std::uint32_t k = 0; k < in_degree; ++k) edges.push_back({chosen[k], t});
    }
    g.width = w;
    g.height = (n + w - 1) / w;
}

void gen_random(std::uint32_t n, Rng& rng, EdgeList& edges, SyntheticGraph& g) {
    std::vector<std::uint32_t> order(n);
    std::iota(order.begin(), order.end(), 0U);
    for (std::uint32_t i = n; i > 1; --i) std::swap(order[i - 1], order[rng.below(i)]);  // Fisher-Yates
    edges.reserve(n * 5ULL / 2);
    std::uint32_t chosen[4];
    for (std::uint32_t i = 1; i < n; ++i) {
        const auto in_degree = std::min<std::uint32_t>(1 + static_cast<std::uint32_t>(rng.below(4)), i);
        draw_distinct(rng, 0, i, in_degree, chosen);
        for (std::uint32_t k = 0; k < in_degree; ++k) edges.push_back({order[chosen[k]], order[i]});
    }
    g.width = n;
    g.height = 1;
}

/// Recursive series / parallel composition of two-terminal graphs with ids allocated in
/// topological order. Random splits shrink the parts geometrically, so the recursion depth is
/// O(log n) in expectation (about 4 ln n at worst in practice).
class SeriesParallel {
public:
    SeriesParallel(Rng& rng, EdgeList& edges) : rng_(rng), edges_(edges) {}

    struct Terminals {
        std::uint32_t source, sink;
    };

    Terminals build(std::uint32_t n) {
        if (n == 1) {
            const std::uint32_t id = next_++;
            return {id, id};
        }
        const bool parallel = n >= 4 && rng_.below(2) == 0;
        std::uint32_t parts[8];
        if (!parallel) {
            const std::uint32_t k = 2 + static_cast<std::uint32_t>(rng_.below(std::min<std::uint32_t>(3, n - 1)));
            split(n, k, parts);
            const Terminals first = build(parts[0]);
            Terminals last = first;
            for (std::uint32_t i = 1; i < k; ++i) {
                const Terminals t = build(parts[i]);
                edges_.push_back({last.sink, t.source});
                last = t;
            }
            return {first.source, last.sink};
        }
        const std::uint32_t fork = next_++;
        const std::uint32_t m = n - 2;
        const std::uint32_t k = 2 + static_cast<std::uint32_t>(rng_.below(std::min<std::uint32_t>(7, m - 1)));
        split(m, k, parts);
        std::uint32_t sinks[8];
        for (std::uint32_t i = 0; i < k; ++i) {
            const Terminals t = build(parts[i]);
            edges_.push_back({fork, t.source});
            sinks[i] = t.sink;
        }
        const std::uint32_t join = next_++;
        for (std::uint32_t i = 0; i < k; ++i) edges_.push_back({sinks[i], join});
        return {fork, join};
    }

    [[nodiscard]] std::uint32_t allocated() const noexcept { return next_; }

private:
    /// Splits n into k >= 2 positive parts at k-1 distinct random cut points (k <= n <= 2^31).
    void split(std::uint32_t n, std::uint32_t k, std::uint32_t* parts) {
        std::uint32_t cuts[8];
        draw_distinct(rng_, 1, n - 1, k - 1, cuts);
        for (std::uint32_t i = 1; i + 1 < k; ++i)  // insertion sort: at most 7 cuts
            for (std::uint32_t j = i; j > 0 && cuts[j - 1] > cuts[j]; --j) std::swap(cuts[j - 1], cuts[j]);
        std::uint32_t prev = 0;
        for (std::uint32_t i = 0; i + 1 < k; ++i) {
            parts[i] = cuts[i] - prev;
            prev = cuts[i];
        }
        parts[k - 1] = n - prev;
    }

    Rng& rng_;
    EdgeList& edges_;
    std::uint32_t next_ = 0;
};

std::uint64_t draw_cost(const CostModel& c, Rng& rng) {
    const auto cap = [&](double v) {
        const double hi = static_cast<double>(c.max_ns != 0 ? c.max_ns : c.ns * 1000);
        return static_cast<std::uint64_t>(std::min(v, hi));
    };
    switch (c.kind) {
        case CostModel::Kind::empty:
            return 0;
        case CostModel::Kind::fixed:
            return c.ns;
        case CostModel::Kind::uniform:
            return c.ns + rng.below(c.max_ns - c.ns + 1);
        case CostModel::Kind::pareto:
            return cap(static_cast<double>(c.ns) / std::pow(rng.unit_open_closed(), 1.0 / c.shape));
        case CostModel::Kind::lognormal: {
            // Box-Muller: one standard normal from two uniforms.
            const double u1 = rng.unit_open_closed(), u2 = rng.unit_open_closed();
            const double z = std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
            return cap(static_cast<double>(c.ns) * std::exp(c.shape * z));
        }
    }
    return 0;
}

std::uint64_t parse_u64(std::string_view text, std::string_view spec) {
    std::uint64_t v = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc{} || end != text.data() + text.size() || text.empty())
        throw std::invalid_argument("cost model '" + std::string(spec) + "': '" + std::string(text) +
                                    "' is not a non-negative integer");
    return v;
}

double parse_double(std::string_view text, std::string_view spec) {
    const std::string s(text);
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || end != s.c_str() + s.size() || !(v > 0) || !std::isfinite(v))
        throw std::invalid_argument("cost model '" + std::string(spec) + "': '" + s + "' is not a positive number");
    return v;
}

void fnv(std::uint64_t& h, const void* data, std::size_t bytes) noexcept {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < bytes; ++i) {
        h ^= p[i];
        h *= 0x100000001b3ULL;
    }
}

}  // namespace

const char* to_string(Shape shape) noexcept {
    switch (shape) {
        case Shape::chain: return "chain";
        case Shape::tree: return "tree";
        case Shape::fanout: return "fanout";
        case Shape::forkjoin: return "forkjoin";
        case Shape::wavefront: return "wavefront";
        case Shape::layered: return "layered";
        case Shape::random: return "random";
        case Shape::series_parallel: return "series_parallel";
    }
    return "?";
}

Shape parse_shape(std::string_view name) {
    for (Shape s : all_shapes)
        if (name == to_string(s)) return s;
    if (name == "sp" || name == "series-parallel") return Shape::series_parallel;
    std::string valid;
    for (Shape s : all_shapes) {
        if (!valid.empty()) valid += ", ";
        valid += to_string(s);
    }
    throw std::invalid_argument("unknown graph shape '" + std::string(name) + "'; valid shapes: " + valid);
}

CostModel CostModel::parse(std::string_view spec) {
    std::vector<std::string_view> f;
    for (std::size_t start = 0;;) {
        const std::size_t colon = spec.find(':', start);
        f.push_back(spec.substr(start, colon == std::string_view::npos ? std::string_view::npos : colon - start));
        if (colon == std::string_view::npos) break;
        start = colon + 1;
    }
    CostModel c;
    const auto arity = [&](std::size_t lo, std::size_t hi) {
        if (f.size() < lo || f.size() > hi)
            throw std::invalid_argument("cost model '" + std::string(spec) + "': wrong number of fields");
    };
    if (f[0] == "empty") {
        arity(1, 1);
    } else if (f[0] == "fixed") {
        arity(2, 2);
        c.kind = Kind::fixed;
        c.ns = parse_u64(f[1], spec);
    } else if (f[0] == "uniform") {
        arity(3, 3);
        c.kind = Kind::uniform;
        c.ns = parse_u64(f[1], spec);
        c.max_ns = parse_u64(f[2], spec);
        if (c.max_ns < c.ns) throw std::invalid_argument("cost model '" + std::string(spec) + "': HI < LO");
    } else if (f[0] == "pareto" || f[0] == "lognormal") {
        arity(2, 4);
        c.kind = f[0] == "pareto" ? Kind::pareto : Kind::lognormal;
        c.ns = parse_u64(f[1], spec);
        c.shape = f.size() > 2 ? parse_double(f[2], spec) : (c.kind == Kind::pareto ? 1.5 : 1.0);
        if (f.size() > 3) c.max_ns = parse_u64(f[3], spec);
    } else {
        throw std::invalid_argument("unknown cost model '" + std::string(spec) +
                                    "'; valid: empty, fixed:NS, uniform:LO:HI, pareto:XMIN[:ALPHA[:CAP]], "
                                    "lognormal:MEDIAN[:SIGMA[:CAP]]");
    }
    return c;
}

std::string CostModel::to_string() const {
    const auto tail = [&] {
        std::string s = std::to_string(ns) + ":" + std::to_string(shape);
        if (max_ns != 0) s += ":" + std::to_string(max_ns);
        return s;
    };
    switch (kind) {
        case Kind::empty: return "empty";
        case Kind::fixed: return "fixed:" + std::to_string(ns);
        case Kind::uniform: return "uniform:" + std::to_string(ns) + ":" + std::to_string(max_ns);
        case Kind::pareto: return "pareto:" + tail();
        case Kind::lognormal: return "lognormal:" + tail();
    }
    return "empty";
}

std::uint64_t SyntheticGraph::total_cost_ns() const noexcept {
    return std::accumulate(cost_ns.begin(), cost_ns.end(), std::uint64_t{0});
}

std::string SyntheticGraph::describe() const {
    return std::string(runtime::to_string(shape)) + "/" + std::to_string(size()) + "/seed=" + std::to_string(seed) +
           "/cost=" + cost.to_string();
}

SyntheticGraph make_synthetic_graph(Shape shape, std::uint32_t tasks, std::uint64_t seed, const CostModel& cost,
                                    const ShapeParams& params) {
    if (tasks == 0 || tasks >= (1U << 31))
        throw std::invalid_argument("synthetic graph size must be in [1, 2^31), got " + std::to_string(tasks));
    SyntheticGraph g;
    g.shape = shape;
    g.seed = seed;
    g.cost = cost;
    Rng rng(seed, kStructureStream);
    EdgeList edges;
    std::uint32_t n = tasks;
    switch (shape) {
        case Shape::chain: gen_chain(n, edges, g); break;
        case Shape::tree: n = gen_tree(n, edges, g); break;
        case Shape::fanout:
            g.width = n;
            g.height = 1;
            break;
        case Shape::forkjoin: n = gen_forkjoin(n, params.width, edges, g); break;
        case Shape::wavefront: n = gen_wavefront(n, params.width, edges, g); break;
        case Shape::layered: gen_layered(n, params.width, rng, edges, g); break;
        case Shape::random: gen_random(n, rng, edges, g); break;
        case Shape::series_parallel: {
            SeriesParallel sp(rng, edges);
            sp.build(n);
            g.width = n;
            g.height = 1;
            break;
        }
    }
    to_csr(n, edges, g);

    Rng cost_rng(seed, kCostStream);
    g.cost_ns.resize(n);
    for (auto& c : g.cost_ns) c = draw_cost(cost, cost_rng);
    return g;
}

std::vector<std::uint32_t> topological_order(const SyntheticGraph& g) {
    const std::uint32_t n = g.size();
    std::vector<std::uint32_t> missing(n), order;
    order.reserve(n);
    for (std::uint32_t t = 0; t < n; ++t) {
        missing[t] = g.pred_begin[t + 1] - g.pred_begin[t];
        if (missing[t] == 0) order.push_back(t);
    }
    // order[level_begin, level_end) is the current level; its successors that become ready form
    // the next level, sorted so the order does not depend on edge order.
    std::size_t level_begin = 0;
    while (level_begin < order.size()) {
        const std::size_t level_end = order.size();
        for (std::size_t i = level_begin; i < level_end; ++i)
            for (std::uint32_t s : g.successors(order[i]))
                if (--missing[s] == 0) order.push_back(s);
        std::sort(order.begin() + static_cast<std::ptrdiff_t>(level_end), order.end());
        level_begin = level_end;
    }
    if (order.size() != n) throw std::logic_error("synthetic graph " + g.describe() + " has a cycle");
    return order;
}

std::uint32_t depth(const SyntheticGraph& g) {
    std::vector<std::uint32_t> longest(g.size(), 1);
    std::uint32_t best = 0;
    for (std::uint32_t t : topological_order(g)) {
        for (std::uint32_t p : g.predecessors(t)) longest[t] = std::max(longest[t], longest[p] + 1);
        best = std::max(best, longest[t]);
    }
    return best;
}

std::vector<std::uint32_t> contiguous_clusters(const SyntheticGraph& g, std::uint32_t tasks_per_cluster) {
    if (tasks_per_cluster == 0) throw std::invalid_argument("contiguous_clusters: tasks_per_cluster must be > 0");
    const std::vector<std::uint32_t> order = topological_order(g);
    std::vector<std::uint32_t> key(g.size());
    for (std::uint32_t i = 0; i < order.size(); ++i) key[order[i]] = i / tasks_per_cluster;
    return key;
}

std::uint64_t structure_hash(const SyntheticGraph& g) noexcept {
    std::uint64_t h = 0xcbf29ce484222325ULL;
    const auto shape = static_cast<std::uint8_t>(g.shape);
    const std::uint32_t n = g.size();
    fnv(h, &shape, sizeof shape);
    fnv(h, &n, sizeof n);
    fnv(h, g.pred_begin.data(), g.pred_begin.size() * sizeof(std::uint32_t));
    fnv(h, g.preds.data(), g.preds.size() * sizeof(std::uint32_t));
    fnv(h, g.cost_ns.data(), g.cost_ns.size() * sizeof(std::uint64_t));
    return h;
}

std::uint64_t BusyWork::loop(std::uint64_t iterations) noexcept {
    std::uint64_t x = iterations | 1;
    for (std::uint64_t i = 0; i < iterations; ++i) {
        x = x * 6364136223846793005ULL + 1442695040888963407ULL;  // one dependent multiply-add
#if defined(__GNUC__) || defined(__clang__)
        __asm__ volatile("" : "+r"(x));  // keep the loop: no closed form, no vectorisation
#endif
    }
    return x;
}

BusyWork::BusyWork() : loops_per_ns_(1.0) {
    using clock = std::chrono::steady_clock;
    // Grow the probe until it takes >= 2 ms, then keep the fastest of a few runs: preemption only
    // ever makes a run slower.
    std::uint64_t iterations = 1 << 14;
    for (;;) {
        const auto t0 = clock::now();
        (void)loop(iterations);
        const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(clock::now() - t0).count();
        if (ns >= 2'000'000 || iterations >= (1ULL << 40)) break;
        iterations *= 2;
    }
    double best_ns = std::numeric_limits<double>::infinity();
    for (int rep = 0; rep < 5; ++rep) {
        const auto t0 = clock::now();
        (void)loop(iterations);
        best_ns = std::min(best_ns, static_cast<double>(
                                        std::chrono::duration_cast<std::chrono::nanoseconds>(clock::now() - t0).count()));
    }
    loops_per_ns_ = static_cast<double>(iterations) / std::max(best_ns, 1.0);
}

}  // namespace settee::runtime
