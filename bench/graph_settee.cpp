// bench/graph_settee.cpp — the settee rows of `settee-bench graph`.
//
// The synthetic graph is turned into a runtime::Graph the way a hand-built graph is: one task per
// graph task, emitted in id order, with an explicit edge (precede) per dependency and, for the
// coarse strategy, a cluster key per task (consecutive runs of a topological order, which keeps
// the cluster graph acyclic). The time from the first emit to the end of compile() is the
// build_ns_per_task field (graph_workload.hpp: time_builds). The same graph is also built from
// data annotations (each task writes its own element of a buffer and reads its predecessors'),
// timed only, once per graph up to --annotation-build-max-tasks: build_annotations_ns_per_task, the
// cost of dependency inference. The compiled graph then replays on each selected executor: every
// graph strategy on the first executor strategy (work stealing by default), the strategies of
// --other-executor-graph-strategy (fine by default) on the others; each (graph strategy,
// executor) is one contender with its own counters, all replaying the one compiled graph (the
// closures call the body of whichever contender is replaying). With --trace, one traced replay
// per configuration is written as Chrome Trace Event JSON (scripts/plot_trace.py draws it), and
// tasks carry their role (root, fork, join, inner, sink) as category.
#ifdef SETTEE_BENCH_HAS_RUNTIME

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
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
    sub.add_option("--annotation-build-max-tasks", options.annotation_build_max_tasks,
                   "Also time building each graph from data annotations up to this size")
        ->capture_default_str();
    sub.add_option("--trace", options.trace_dir,
                   "Folder (must exist) for one Chrome trace per settee configuration, written after its "
                   "timed repetitions: graph_<shape>_<tasks>_<strategy>_<executor>_t<threads>.json")
        ->check(CLI::ExistingDirectory);
}

namespace {

/// A task's role in the graph, as a trace category.
const char* role(const runtime::SyntheticGraph& g, std::uint32_t t) {
    if (g.predecessors(t).empty()) return "root";
    if (g.successors(t).empty()) return "sink";
    if (g.predecessors(t).size() > 1) return "join";
    return g.successors(t).size() > 1 ? "fork" : "inner";
}

/// Everything the settee contenders of one (shape, size, threads) share: the compiled graph,
/// whose task closures call `current` (the running contender's body, set before each replay),
/// and one executor per selected executor strategy.
struct SetteeState {
    TaskBody current;
    runtime::CompiledGraph compiled;
    std::vector<std::shared_ptr<scheduler::Executor>> executors;
};

/// One traced replay, written as Chrome Trace Event JSON to the --trace folder.
void write_trace(const RunSpec& spec, SetteeState& st, Checker& checker, scheduler::Executor& exec,
                 runtime::Strategy gs, const std::string& executor_name, unsigned threads) {
    const runtime::SyntheticGraph& g = spec.gc->graph;
    runtime::RunOptions options;
    options.strategy = gs;
    options.trace = true;
    st.compiled.set_tracing(true);
    st.current = checker.body();
    st.compiled.run(exec, options);
    check_or_abort(*spec.gc, checker, 1, "settee traced run");
    std::string executor_file = executor_name;  // "ws-random/asym-fences" -> "ws-random-asym-fences"
    std::replace(executor_file.begin(), executor_file.end(), '/', '-');
    const std::string path = spec.settee->trace_dir + "/graph_" + runtime::to_string(g.shape) + "_" +
                             std::to_string(g.size()) + "_" + runtime::to_string(gs) + "_" + executor_file +
                             "_t" + std::to_string(threads) + ".json";
    std::ofstream out(path);
    st.compiled.write_chrome_trace(out);
    if (!out) std::cerr << "settee-bench graph: could not write " << path << '\n';
    st.compiled.set_tracing(false);
}

}  // namespace

void add_settee(const RunSpec& spec, std::vector<Contender>& out) {
    const runtime::SyntheticGraph& g = spec.gc->graph;
    BenchContext& ctx = *spec.ctx;
    const std::vector<std::uint32_t> cluster = runtime::contiguous_clusters(g, spec.settee->cluster_tasks);

    std::vector<runtime::Strategy> first, others;
    try {
        for (const auto& s : spec.settee->graph_strategies) first.push_back(runtime::parse_strategy(s));
        for (const auto& s : spec.settee->other_executor_strategies) others.push_back(runtime::parse_strategy(s));
    } catch (const std::invalid_argument& e) {
        std::cerr << "settee-bench graph: " << e.what() << '\n';
        std::exit(2);
    }

    const auto st = std::make_shared<SetteeState>();
    const TaskBody* const b = &st->current;
    // With --trace, tasks carry their role in the graph as trace category (part of the build).
    const bool categories = !spec.settee->trace_dir.empty();
    const auto build = [&](runtime::CompiledGraph& into) {
        const auto t0 = std::chrono::steady_clock::now();
        runtime::Graph builder("synthetic");
        builder.reserve(g.size(), 0, g.edge_count());
        for (std::uint32_t t = 0; t < g.size(); ++t) {
            runtime::TaskBuilder task = builder.emit("task", [b, t] { (*b)(t); }).cluster(cluster[t]);
            if (categories) task.category(role(g, t));
        }
        for (std::uint32_t t = 0; t < g.size(); ++t)
            for (const std::uint32_t s : g.successors(t)) builder.precede(runtime::TaskId{t}, runtime::TaskId{s});
        into = builder.compile();
        return std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
    };
    // The same dependencies stated as data accesses, emitted in a topological order: task t
    // writes element t of one buffer and reads the elements of its predecessors, so inference
    // has to find exactly the synthetic edges. Timed only (the replayed graph is the one above).
    const auto build_annotated = [&](runtime::CompiledGraph& into) {
        const auto t0 = std::chrono::steady_clock::now();
        runtime::Graph builder("synthetic");
        builder.reserve(g.size(), g.size() + g.edge_count(), 0);
        const runtime::DataHandle x = builder.buffer("x", g.size());
        for (const std::uint32_t t : spec.gc->order) {
            runtime::TaskBuilder task = builder.emit("task", [b, t] { (*b)(t); }).cluster(cluster[t]);
            for (const std::uint32_t p : g.predecessors(t)) task.read(x.sub(p, p + 1));
            task.write(x.sub(t, t + 1));
        }
        into = builder.compile();
        return std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
    };
    runtime::CompiledGraph spare;
    fresh_heap();
    const double cold = build(st->compiled);
    const BuildTiming build_time =
        time_builds(cold, [&] { return build(spare); }, [&] { spare = runtime::CompiledGraph(); });
    if (!spec.gc->annotated_build && g.size() <= spec.settee->annotation_build_max_tasks)
        spec.gc->annotated_build =
            time_builds(-1.0, [&] { return build_annotated(spare); }, [&] { spare = runtime::CompiledGraph(); });
    const auto per_task = [&](double ns) { return std::round(ns / std::max<double>(1, g.size()) * 1000.0) / 1000.0; };

    // The first executor strategy (both fence policies of it, when --fences asks for both) runs
    // every --graph-strategy; the others run --other-executor-graph-strategy.
    const std::vector<BenchContext::SetteeConfig> configs = ctx.settee_configs();
    for (const BenchContext::SetteeConfig& config : configs) {
        const scheduler::ExecutorKind es = config.kind;
        if (ctx.skip_serial_kind(es, spec.threads)) continue;
        const auto& graph_strategies = es == configs.front().kind ? first : others;
        if (graph_strategies.empty()) continue;
        const unsigned threads = es == scheduler::ExecutorKind::serial ? 1 : spec.threads;
        const std::shared_ptr<scheduler::Executor> exec = ctx.make_executor(es, threads, config.asymmetric_fences);
        st->executors.push_back(exec);
        for (const runtime::Strategy gs : graph_strategies) {
            st->compiled.prepare(gs, exec->concurrency());
            ContenderSpec cs;
            cs.runtime = "settee";
            cs.strategy = std::string(runtime::to_string(gs)) + "/" + config.name;
            cs.threads = threads;
            cs.checker = std::make_shared<Checker>(g, *spec.gc->work);
            cs.replay = [&ctx, st, exec, gs, body = cs.checker->body()] {
                st->current = body;
                run_root(ctx, *exec, [&] {
                    st->compiled.run(*exec, gs);
                    return 0;
                });
            };
            cs.build = build_time;
            cs.extra = Json{{"graph_strategy", runtime::to_string(gs)},
                            {"executor", config.name},
                            {"root", ctx.root_direct() ? "direct" : "task"}};
            if (spec.gc->annotated_build) {
                cs.extra["build_annotations_ns_per_task"] = per_task(spec.gc->annotated_build->median_ns);
                cs.extra["build_annotations_min_ns_per_task"] = per_task(spec.gc->annotated_build->min_ns);
            }
            cs.extra["compiled_edges"] = st->compiled.edge_count();
            cs.extra["levels"] = st->compiled.stats().levels;
            if (!spec.settee->trace_dir.empty())
                cs.after = [spec, st, exec, gs, name = config.name, threads, checker = cs.checker](Record&) {
                    write_trace(spec, *st, *checker, *exec, gs, name, threads);
                };
            add_contender(spec, std::move(cs), out);
        }
    }
}

}  // namespace settee::bench::graph

#endif  // SETTEE_BENCH_HAS_RUNTIME
