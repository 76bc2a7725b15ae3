// bench/graph_tbb.cpp — the oneTBB peer of `settee-bench graph`: a flow graph of continue_nodes,
// one per task, with one make_edge per dependency, built once inside a task_arena of the
// requested concurrency and replayed by putting a message into every source node and waiting
// for the graph (oneTBB's way of re-running a dependency graph).
#if defined(SETTEE_BENCH_HAS_TBB) && defined(SETTEE_BENCH_HAS_RUNTIME)

#include <chrono>
#include <deque>
#include <optional>

#include <tbb/flow_graph.h>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include "graph_workload.hpp"

namespace settee::bench::graph {

namespace {

using Node = tbb::flow::continue_node<tbb::flow::continue_msg>;

struct Flow {
    // Declared before the nodes so the nodes are destroyed first.
    std::optional<tbb::flow::graph> graph;
    std::deque<Node> nodes;

    void destroy() {
        nodes.clear();
        graph.reset();
    }
};

/// The arena and the graph replayed in it; the graph is built, and destroyed, inside the arena.
/// The global_control lifts oneTBB's default cap of one worker per core, so that an arena asked
/// for more threads than cores (oversubscription, as the settee executors allow) gets them.
struct TbbState {
    explicit TbbState(unsigned threads)
        : allow(tbb::global_control::max_allowed_parallelism, threads), arena(static_cast<int>(threads)) {}
    ~TbbState() {
        arena.execute([&] { flow.destroy(); });
    }
    TbbState(const TbbState&) = delete;
    TbbState& operator=(const TbbState&) = delete;

    tbb::global_control allow;
    tbb::task_arena arena;
    Flow flow;
    std::vector<std::uint32_t> sources;
    TaskBody body;
};

}  // namespace

void add_tbb(const RunSpec& spec, std::vector<Contender>& out) {
    const runtime::SyntheticGraph& g = spec.gc->graph;
    ContenderSpec cs;
    cs.runtime = "tbb";
    cs.strategy = "flow_graph";
    cs.threads = spec.threads;
    cs.checker = std::make_shared<Checker>(g, *spec.gc->work);
    const auto st = std::make_shared<TbbState>(spec.threads);
    st->body = cs.checker->body();
    const TaskBody* const b = &st->body;

    const auto build = [&](Flow& f) {
        // The graph attaches to the arena it is constructed in; its tasks run there.
        const auto t0 = std::chrono::steady_clock::now();
        f.graph.emplace();
        for (std::uint32_t t = 0; t < g.size(); ++t)
            f.nodes.emplace_back(*f.graph, [b, t](const tbb::flow::continue_msg&) {
                (*b)(t);
                return tbb::flow::continue_msg{};
            });
        for (std::uint32_t t = 0; t < g.size(); ++t)
            for (const std::uint32_t s : g.successors(t)) tbb::flow::make_edge(f.nodes[t], f.nodes[s]);
        return std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
    };
    Flow spare;
    fresh_heap();
    st->arena.execute([&] {
        const double cold = build(st->flow);
        cs.build = time_builds(cold, [&] { return build(spare); }, [&] { spare.destroy(); });
    });
    for (std::uint32_t t = 0; t < g.size(); ++t)
        if (g.predecessors(t).empty()) st->sources.push_back(t);

    cs.replay = [st] {
        st->arena.execute([&] {
            for (const std::uint32_t s : st->sources) st->flow.nodes[s].try_put(tbb::flow::continue_msg{});
            st->flow.graph->wait_for_all();
        });
    };
    add_contender(spec, std::move(cs), out);
}

}  // namespace settee::bench::graph

#endif  // SETTEE_BENCH_HAS_TBB
