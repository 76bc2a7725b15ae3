// bench/graph_settee.cpp — the settee rows of `settee-bench graph`.
//
// The synthetic graph is turned into a runtime::Graph the way a hand-built graph is: one task per
// graph task, emitted in id order, with an explicit edge (precede) per dependency and, for the
// coarse strategy, a cluster key per task (consecutive runs of a topological order, which keeps
// the cluster graph acyclic). The time from the first emit to the end of compile() (of a second
// build: the first warms the allocator up) is the build_ns_per_task field. The compiled graph then replays on each selected executor: every
// graph strategy on the first executor strategy (work stealing by default), the strategies of
// --other-executor-graph-strategy (fine by default) on the others.
#ifdef SETTEE_BENCH_HAS_RUNTIME

#include <chrono>
#include <iostream>
#include <stdexcept>

#include "graph_workload.hpp"
#include "settee/runtime/graph.hpp"

namespace settee::bench::graph {

void add_settee_options(CLI::App& sub, SetteeOptions& options) {
    sub.add_option("--graph-strategy", options.graph_strategies,
                   "settee graph strategies on the first executor strategy: fine, coarse, static, affinity")
        ->delimiter(',')
        ->capture_default_str();
    sub.add_option("--other-executor-graph-strategy", options.other_executor_strategies,
                   "settee graph strategies on the other executor strategies")
        ->delimiter(',')
        ->capture_default_str();
    sub.add_option("--cluster-tasks", options.cluster_tasks, "Tasks per cluster of the coarse strategy")
        ->check(CLI::Range(1u, 1u << 30))
        ->capture_default_str();
}

void run_settee(const RunSpec& spec) {
    const runtime::SyntheticGraph& g = spec.gc->graph;
    BenchContext& ctx = *spec.ctx;
    const TaskBody body = spec.checker->body();
    const TaskBody* const b = &body;
    const std::vector<std::uint32_t> cluster = runtime::contiguous_clusters(g, spec.settee->cluster_tasks);

    std::vector<runtime::Strategy> first, others;
    try {
        for (const auto& s : spec.settee->graph_strategies) first.push_back(runtime::parse_strategy(s));
        for (const auto& s : spec.settee->other_executor_strategies) others.push_back(runtime::parse_strategy(s));
    } catch (const std::invalid_argument& e) {
        std::cerr << "settee-bench graph: " << e.what() << '\n';
        std::exit(2);
    }

    double build_ns = 0;
    const auto build = [&] {
        const auto t0 = std::chrono::steady_clock::now();
        runtime::Graph builder("synthetic");
        builder.reserve(g.size(), 0, g.edge_count());
        for (std::uint32_t t = 0; t < g.size(); ++t) builder.emit("task", [b, t] { (*b)(t); }).cluster(cluster[t]);
        for (std::uint32_t t = 0; t < g.size(); ++t)
            for (const std::uint32_t s : g.successors(t)) builder.precede(runtime::TaskId{t}, runtime::TaskId{s});
        runtime::CompiledGraph result = builder.compile();
        build_ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
        return result;
    };
    // Built twice, the second build timed (as for oneTBB): the first one pays for first-touch
    // page faults and the allocator's warm-up.
    (void)build();
    runtime::CompiledGraph compiled = build();

    bool first_executor = true;
    for (const scheduler::Strategy es : ctx.strategies()) {
        if (ctx.skip_serial_strategy(es, spec.threads)) continue;
        const auto& graph_strategies = first_executor ? first : others;
        first_executor = false;
        if (graph_strategies.empty()) continue;
        const unsigned threads = es == scheduler::Strategy::serial ? 1 : spec.threads;
        const auto exec = ctx.make_executor(es, threads);
        RunSpec one = spec;
        one.threads = threads;
        for (const runtime::Strategy gs : graph_strategies) {
            compiled.prepare(gs, exec->concurrency());
            const std::string label = std::string(runtime::to_string(gs)) + "/" + scheduler::to_string(es);
            Timing timing = time_replays(one, label.c_str(), [&] {
                run_root(ctx, *exec, [&] {
                    compiled.run(*exec, gs);
                    return 0;
                });
            });
            report(one, "settee", label, std::move(timing), build_ns,
                   Json{{"graph_strategy", runtime::to_string(gs)},
                        {"executor", scheduler::to_string(es)},
                        {"root", ctx.root_direct() ? "direct" : "task"},
                        {"compiled_edges", compiled.edge_count()},
                        {"levels", compiled.stats().levels}});
        }
    }
}

}  // namespace settee::bench::graph

#endif  // SETTEE_BENCH_HAS_RUNTIME
