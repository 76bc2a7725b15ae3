// bench/graph_tbb.cpp — the oneTBB peer of `settee-bench graph`: a flow graph of continue_nodes,
// one per task, with one make_edge per dependency, built once inside a task_arena of the
// requested concurrency and replayed by putting a message into every source node and waiting
// for the graph (oneTBB's way of re-running a dependency graph).
#if defined(SETTEE_BENCH_HAS_TBB) && defined(SETTEE_BENCH_HAS_RUNTIME)

#include <chrono>
#include <deque>
#include <optional>

#include <tbb/flow_graph.h>
#include <tbb/task_arena.h>

#include "graph_workload.hpp"

namespace settee::bench::graph {

void run_tbb(const RunSpec& spec) {
    using Node = tbb::flow::continue_node<tbb::flow::continue_msg>;
    const runtime::SyntheticGraph& g = spec.gc->graph;
    const TaskBody body = spec.checker->body();
    const TaskBody* const b = &body;

    tbb::task_arena arena(static_cast<int>(spec.threads));
    struct Flow {
        // Declared before the nodes so the nodes are destroyed first.
        std::optional<tbb::flow::graph> graph;
        std::deque<Node> nodes;
    };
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
    const auto destroy = [](Flow& f) {
        f.nodes.clear();
        f.graph.reset();
    };
    Flow flow, spare;
    BuildTiming build_time;
    fresh_heap();
    arena.execute([&] {
        const double cold = build(flow);
        build_time = time_builds(cold, [&] { return build(spare); }, [&] { destroy(spare); });
    });
    std::vector<std::uint32_t> sources;
    for (std::uint32_t t = 0; t < g.size(); ++t)
        if (g.predecessors(t).empty()) sources.push_back(t);

    ReplayTiming timing = time_replays(spec, "tbb flow_graph", [&] {
        arena.execute([&] {
            for (const std::uint32_t s : sources) flow.nodes[s].try_put(tbb::flow::continue_msg{});
            flow.graph->wait_for_all();
        });
    });
    report(spec, "tbb", "flow_graph", std::move(timing), build_time);

    arena.execute([&] { destroy(flow); });
}

}  // namespace settee::bench::graph

#endif  // SETTEE_BENCH_HAS_TBB
