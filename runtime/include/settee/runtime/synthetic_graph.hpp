// settee/runtime/synthetic_graph.hpp — task graphs of known shape, reproducible from a seed.
//
// Design note
// -----------
// Benchmarks and the stress tester need the same graph on every runtime they compare (settee's
// strategies, oneTBB flow_graph, OpenMP `depend`, a serial loop), and the same graph again when a
// failure is reproduced from its seed. So a SyntheticGraph is a plain description, independent of
// the runtime's builder: tasks are the integers [0, size()), edges are stored twice in CSR form
// (predecessors and successors of each task), and each task carries a cost in nanoseconds. The
// consumer turns it into whatever it runs.
//
// Shapes (the ones the field compares on: Taskflow's benchmark set, fork-join, and two random
// families):
//
//   chain            0 -> 1 -> ... -> n-1                                     n-1 edges
//   tree             binary out-tree of depth d, then an in-tree that reduces its leaves pairwise
//                    (fan-out then fan-in): 3 * 2^(d-1) - 2 tasks, d the largest that fits in n
//   fanout           n independent tasks (embarrassing parallelism)           no edges
//   forkjoin         repeated rounds: fork -> w workers -> join; a join is the next round's fork
//                    1 + r * (w + 1) tasks, w = round(sqrt(n)) - 1 unless given
//   wavefront        w x h grid, each cell after its left and upper neighbour (w-1)h + w(h-1) edges
//   layered          random DAG in layers of width w; each task of layer l > 0 takes 1..4
//                    distinct predecessors (mean 2.5) from layer l-1
//   random           random DAG over a random permutation: each task takes 1..4 distinct
//                    predecessors (mean 2.5) among the tasks before it in the permutation, so
//                    task ids are *not* a topological order
//   series_parallel  recursive random series / parallel composition of two-terminal graphs;
//                    a parallel composition adds a fork and a join task
//
// Except for `random`, task ids are a topological order (every edge goes from a smaller id to a
// larger one).
//
// Reproducibility: the generators use their own generator (SplitMix64 to seed, xoshiro256** to
// draw) and their own integer and real conversions, never <random>'s distributions, whose output
// differs between standard libraries. Structure and costs are drawn from separate streams derived
// from the seed, so changing the cost model keeps the structure. The same (shape, n, seed, cost,
// params) yields the same graph on every platform; lognormal costs go through std::log/std::exp
// and may differ in the last bit between math libraries.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace settee::runtime {

/// The synthetic shapes. See the design note above for their structure.
enum class Shape : std::uint8_t {
    chain,
    tree,
    fanout,
    forkjoin,
    wavefront,
    layered,
    random,
    series_parallel,
};

/// Every shape, in declaration order.
inline constexpr std::array<Shape, 8> all_shapes{Shape::chain,     Shape::tree,    Shape::fanout,
                                                 Shape::forkjoin,  Shape::wavefront, Shape::layered,
                                                 Shape::random,    Shape::series_parallel};

/// Canonical name of a shape ("chain", "tree", ..., "series_parallel").
[[nodiscard]] const char* to_string(Shape shape) noexcept;

/// Parses a shape name (also "sp" and "series-parallel"); throws std::invalid_argument naming
/// the bad value and listing the valid names.
[[nodiscard]] Shape parse_shape(std::string_view name);

/// How task costs are drawn. All values in nanoseconds of busy work.
///
///   CostModel::parse("uniform:100:2000")   // each task 100..2000 ns, uniformly
struct CostModel {
    enum class Kind : std::uint8_t {
        empty,      ///< every task costs 0
        fixed,      ///< every task costs `ns`
        uniform,    ///< uniform in [ns, max_ns]
        pareto,     ///< Pareto with scale `ns` and tail index `shape`, capped at max_ns
        lognormal,  ///< lognormal with median `ns` and sigma `shape`, capped at max_ns
    };
    Kind kind = Kind::empty;
    std::uint64_t ns = 0;
    /// Upper bound (uniform: the high end; heavy tails: the cap). 0 for the tails: 1000 * ns.
    std::uint64_t max_ns = 0;
    /// Pareto alpha or lognormal sigma.
    double shape = 1.5;

    /// Parses "empty", "fixed:NS", "uniform:LO:HI", "pareto:XMIN[:ALPHA[:CAP]]",
    /// "lognormal:MEDIAN[:SIGMA[:CAP]]"; throws std::invalid_argument on anything else.
    [[nodiscard]] static CostModel parse(std::string_view spec);
    /// The spec string parse() accepts for this model.
    [[nodiscard]] std::string to_string() const;
};

/// Optional knobs; zero means the shape's default.
struct ShapeParams {
    /// forkjoin: workers per round; layered: tasks per layer; wavefront: grid width.
    std::uint32_t width = 0;
};

/// A generated task graph. Tasks are [0, size()); the edge p -> t means t runs after p finishes.
/// Immutable after generation; safe to read from many threads.
struct SyntheticGraph {
    Shape shape = Shape::chain;
    std::uint64_t seed = 0;
    CostModel cost;
    /// Shape dimensions as generated: chain/fanout (n, 1); tree (depth, leaves); forkjoin
    /// (workers per round, rounds); wavefront (w, h); layered (width, layers); random and
    /// series_parallel (n, 1).
    std::uint32_t width = 0;
    std::uint32_t height = 0;

    /// CSR: predecessors of t are preds[pred_begin[t] .. pred_begin[t + 1]), sorted ascending.
    std::vector<std::uint32_t> pred_begin;
    std::vector<std::uint32_t> preds;
    /// CSR: successors of t, sorted ascending; the same edges as above.
    std::vector<std::uint32_t> succ_begin;
    std::vector<std::uint32_t> succs;
    /// Busy work of each task in nanoseconds (size() entries).
    std::vector<std::uint64_t> cost_ns;

    [[nodiscard]] std::uint32_t size() const noexcept {
        return pred_begin.empty() ? 0 : static_cast<std::uint32_t>(pred_begin.size() - 1);
    }
    [[nodiscard]] std::size_t edge_count() const noexcept { return preds.size(); }
    [[nodiscard]] std::span<const std::uint32_t> predecessors(std::uint32_t t) const noexcept {
        return {preds.data() + pred_begin[t], preds.data() + pred_begin[t + 1]};
    }
    [[nodiscard]] std::span<const std::uint32_t> successors(std::uint32_t t) const noexcept {
        return {succs.data() + succ_begin[t], succs.data() + succ_begin[t + 1]};
    }
    /// Sum of cost_ns.
    [[nodiscard]] std::uint64_t total_cost_ns() const noexcept;
    /// "shape/n/seed/cost", the text that regenerates this graph.
    [[nodiscard]] std::string describe() const;
};

/// Generates `shape` with about `tasks` tasks (exactly `tasks` for chain, fanout, layered, random,
/// series_parallel; the largest complete structure of at most `tasks` for tree, forkjoin and
/// wavefront, at least one task). Deterministic in all arguments. Throws std::invalid_argument
/// when tasks == 0 or tasks >= 2^31.
[[nodiscard]] SyntheticGraph make_synthetic_graph(Shape shape, std::uint32_t tasks, std::uint64_t seed,
                                                  const CostModel& cost = {}, const ShapeParams& params = {});

/// Tasks in a topological order, level by level (Kahn's algorithm, each level ascending by id).
/// Throws std::logic_error if the graph has a cycle (never for a generated graph).
[[nodiscard]] std::vector<std::uint32_t> topological_order(const SyntheticGraph& graph);

/// Length (in tasks) of the longest path.
[[nodiscard]] std::uint32_t depth(const SyntheticGraph& graph);

/// Cluster keys for the coarse-grained strategy: consecutive runs of `tasks_per_cluster` tasks of
/// topological_order(). Edges only go from a cluster to the same or a later one, so the clusters
/// form a DAG of their own. Returns one key per task, keys in [0, ceil(n / tasks_per_cluster)).
[[nodiscard]] std::vector<std::uint32_t> contiguous_clusters(const SyntheticGraph& graph,
                                                             std::uint32_t tasks_per_cluster);

/// FNV-1a over the structure (shape, size, CSR arrays) and costs: equal graphs hash equal.
[[nodiscard]] std::uint64_t structure_hash(const SyntheticGraph& graph) noexcept;

/// Calibrated busy work: spin(ns) burns about `ns` nanoseconds of CPU in a register-only loop
/// with a fixed instruction count per nanosecond (measured once at construction), so the work
/// does not depend on reading a clock and counts the same under callgrind. Construct once per
/// process (calibration takes ~20 ms); spin() is const and callable from any thread.
///
///   const BusyWork work;
///   work.spin(graph.cost_ns[t]);
class BusyWork {
public:
    BusyWork();
    /// Uses a given rate instead of measuring (tests, reproducible instruction counts).
    explicit BusyWork(double loops_per_ns) noexcept : loops_per_ns_(loops_per_ns) {}

    /// Spins about `ns` nanoseconds; returns a value derived from the loop so it cannot be
    /// optimised away. spin(0) returns at once.
    std::uint64_t spin(std::uint64_t ns) const noexcept {
        return ns == 0 ? 0 : loop(static_cast<std::uint64_t>(static_cast<double>(ns) * loops_per_ns_) + 1);
    }

    [[nodiscard]] double loops_per_ns() const noexcept { return loops_per_ns_; }

    /// The raw loop: `iterations` dependent multiply-adds.
    static std::uint64_t loop(std::uint64_t iterations) noexcept;

private:
    double loops_per_ns_;
};

}  // namespace settee::runtime
