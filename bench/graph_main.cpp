// bench/graph_main.cpp — `settee-bench graph`: replaying prebuilt synthetic task graphs.
//
//   settee-bench graph [--shape chain,tree,...] [--tasks 1000,10000,...] [--cost empty]
//                      [--seed 1] [--graph-strategy fine,coarse,static,affinity] [--threads 1,2]
//
// For every (shape, size, thread count) the same graph runs on settee (each graph strategy on
// each selected executor strategy), oneTBB flow_graph (continue_nodes, built once, replayed),
// OpenMP tasks with `depend` clauses, and a serial loop over a topological order (the floor).
// One JSON line per configuration: the standard fields of bench_common.hpp plus `shape`, `edges`,
// `cost`, `seed`, `replays_per_rep`, `replays_per_s` and, where a graph is built ahead of the
// replays, `build_ns_per_task` (median of three warm builds; `build_min_ns_per_task` is their
// minimum, `build_cold_ns_per_task` the first build of the process's copy: graph_workload.hpp). Every repetition is validated (graph_workload.hpp).
//
// Default sizes are 1e3, 1e4, 1e5 and 1e6 tasks, but the 1e6 size only runs for the shapes whose
// replays are cheap on every peer (chain, fanout, wavefront): the default run then takes about
// two and a half minutes on the 2-core machine, and 1e6 tasks of the other five shapes would add
// about five more (OpenMP and oneTBB cost hundreds of ns to microseconds per task there). Name
// sizes with --tasks to run any of them on any shape.
#include "bench_common.hpp"

#ifdef SETTEE_BENCH_HAS_RUNTIME

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <stdexcept>

#include "graph_workload.hpp"

#ifdef __GLIBC__
#include <malloc.h>
#endif

namespace settee::bench {
namespace graph {

Checker::Checker(const runtime::SyntheticGraph& graph, const runtime::BusyWork& work)
    : graph_(graph), work_(work), count_(new std::atomic<std::uint32_t>[graph.size()]) {
    for (std::uint32_t t = 0; t < graph_.size(); ++t) count_[t].store(0, std::memory_order_relaxed);
}

TaskBody Checker::body() noexcept {
    TaskBody b;
    b.pred_begin = graph_.pred_begin.data();
    b.preds = graph_.preds.data();
    b.count = count_.get();
    b.cost_ns = graph_.total_cost_ns() == 0 ? nullptr : graph_.cost_ns.data();
    b.work = &work_;
    b.violations = &violations_;
    return b;
}

std::uint64_t Checker::finish_rep(unsigned replays, const char* who) {
    replays_done_ += replays;
    const std::uint64_t violations = violations_.load(std::memory_order_relaxed);
    std::uint64_t wrong = 0;
    std::uint32_t first_wrong = 0;
    for (std::uint32_t t = graph_.size(); t-- > 0;)
        if (count_[t].load(std::memory_order_relaxed) != replays_done_) {
            ++wrong;
            first_wrong = t;
        }
    if (violations == 0 && wrong == 0) return graph_.size();
    std::cerr << "settee-bench graph: " << who << " on " << graph_.describe() << ": " << violations
              << " order violations, " << wrong << " tasks with a wrong run count";
    if (wrong != 0)
        std::cerr << " (first: task " << first_wrong << " ran " << count_[first_wrong].load() << " times, expected "
                  << replays_done_ << ")";
    std::cerr << '\n';
    return (1ULL << 63) | (wrong << 32) | (violations & 0xffffffffULL);
}

void configure_heap() noexcept {
#ifdef __GLIBC__
    (void)mallopt(M_MMAP_THRESHOLD, 1 << 30);
    (void)mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
}

void fresh_heap() noexcept {
#ifdef __GLIBC__
    (void)malloc_trim(0);
#endif
}

void check_or_abort(const GraphCase& gc, Checker& checker, unsigned replays, const char* who) {
    if (checker.finish_rep(replays, who) != gc.graph.size()) std::abort();
}

void add_contender(const RunSpec& spec, ContenderSpec cs, std::vector<Contender>& out) {
    const GraphCase& gc = *spec.gc;
    const runtime::SyntheticGraph& g = gc.graph;
    const std::string who = cs.runtime + " " + cs.strategy + " T=" + std::to_string(cs.threads);

    // Size the repetitions from the faster of two replays (the first may start threads).
    double replay_ns = 0;
    for (int i = 0; i < 2; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        cs.replay();
        const double ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
        replay_ns = i == 0 ? ns : std::min(replay_ns, ns);
    }
    check_or_abort(gc, *cs.checker, 2, who.c_str());
    const double fit = gc.rep_budget_ns / std::max(replay_ns, 1.0);
    const unsigned k = std::max(1u, std::min(gc.max_replays_per_rep, static_cast<unsigned>(std::min(fit, 1e9))));

    Contender c;
    c.record.bench = "graph";
    c.record.runtime = cs.runtime;
    c.record.strategy = cs.strategy;
    c.record.threads = cs.threads;
    c.record.tasks = g.size();
    c.expected = g.size();
    c.run = [replay = cs.replay, k] {
        for (unsigned i = 0; i < k; ++i) replay();
        return std::uint64_t{0};
    };
    c.finish = [checker = cs.checker, k, who] { return checker->finish_rep(k, who.c_str()); };
    c.annotate = [&gc, k, build = cs.build, extra = std::move(cs.extra), after = std::move(cs.after)](Record& r) {
        const runtime::SyntheticGraph& graph = gc.graph;
        for (double& ns : r.timing.rep_ns) ns /= k;
        const double median = median_of(r.timing.rep_ns);
        const auto per_task = [&](double ns) {
            return std::round(ns / std::max<double>(1, graph.size()) * 1000.0) / 1000.0;
        };
        r.extra["shape"] = runtime::to_string(graph.shape);
        r.extra["edges"] = graph.edge_count();
        r.extra["cost"] = graph.cost.to_string();
        r.extra["seed"] = graph.seed;
        r.extra["replays_per_rep"] = k;
        r.extra["replays_per_s"] = median > 0 ? std::round(1e9 / median * 10.0) / 10.0 : 0.0;
        if (build.median_ns >= 0) {
            r.extra["build_ns_per_task"] = per_task(build.median_ns);
            r.extra["build_min_ns_per_task"] = per_task(build.min_ns);
            r.extra["build_cold_ns_per_task"] = per_task(build.cold_ns);
        }
        for (const auto& [key, value] : extra.items()) r.extra[key] = value;
        if (after) after(r);
    };
    out.push_back(std::move(c));
}

void add_serial(const RunSpec& spec, std::vector<Contender>& out) {
    ContenderSpec cs;
    cs.runtime = "serial";
    cs.strategy = "topo-loop";
    cs.threads = 1;
    cs.checker = std::make_shared<Checker>(spec.gc->graph, *spec.gc->work);
    cs.replay = [body = cs.checker->body(), order = &spec.gc->order] {
        for (const std::uint32_t task : *order) body(task);
    };
    add_contender(spec, std::move(cs), out);
}

namespace {

struct GraphOptions {
    std::vector<std::string> shapes;
    std::vector<std::uint32_t> tasks;
    std::string cost = "empty";
    std::uint64_t seed = 1;
    unsigned min_tasks_per_rep = 100000;
    double rep_budget_ms = 20;
    SetteeOptions settee;
};

bool default_million(runtime::Shape s) {
    return s == runtime::Shape::chain || s == runtime::Shape::fanout || s == runtime::Shape::wavefront;
}

void run_graph(BenchContext& ctx, const GraphOptions& opt, bool tasks_given) {
    std::vector<runtime::Shape> shapes;
    for (const auto& s : opt.shapes) shapes.push_back(runtime::parse_shape(s));
    const runtime::CostModel cost = runtime::CostModel::parse(opt.cost);
    configure_heap();
    const runtime::BusyWork work;

    std::vector<unsigned> threads = ctx.options().threads;
    std::sort(threads.begin(), threads.end());
    threads.erase(std::unique(threads.begin(), threads.end()), threads.end());

    if (!tasks_given)
        ctx.reporter().note("graph: the 1e6-task size runs only for chain, fanout and wavefront by default "
                            "(--tasks 1000000 runs it for every shape)");
    for (const runtime::Shape shape : shapes) {
        for (const std::uint32_t n : opt.tasks) {
            if (!tasks_given && n > 100000 && !default_million(shape)) continue;
            GraphCase gc;
            gc.graph = runtime::make_synthetic_graph(shape, n, opt.seed, cost);
            gc.order = runtime::topological_order(gc.graph);
            gc.max_replays_per_rep = std::max<unsigned>(1, opt.min_tasks_per_rep / gc.graph.size());
            gc.rep_budget_ns = opt.rep_budget_ms * 1e6;
            gc.work = &work;

            for (const unsigned t : threads) {
                const RunSpec spec{&ctx, &opt.settee, &gc, t};
                ctx.progress(std::string(runtime::to_string(shape)) + " " + std::to_string(gc.graph.size()) +
                             " tasks, " + std::to_string(t) + " threads: building");
                std::vector<Contender> contenders;
                if (ctx.wants("serial") && t == threads.front()) add_serial(spec, contenders);
                if (ctx.wants("settee")) add_settee(spec, contenders);
#ifdef SETTEE_BENCH_HAS_TBB
                if (ctx.wants("tbb")) add_tbb(spec, contenders);
#endif
#ifdef SETTEE_BENCH_HAS_OMP
                if (ctx.wants("omp")) add_omp(spec, contenders);
#endif
                run_contenders(ctx, contenders);
            }
        }
    }
}

}  // namespace
}  // namespace graph

void register_graph(CLI::App& app, BenchContext& ctx) {
    auto opt = std::make_shared<graph::GraphOptions>();
    for (const runtime::Shape s : runtime::all_shapes) opt->shapes.emplace_back(runtime::to_string(s));
    opt->tasks = {1000, 10000, 100000, 1000000};

    CLI::App* sub = app.add_subcommand("graph", "Replay prebuilt synthetic task graphs: settee strategies vs "
                                                "oneTBB flow_graph, OpenMP depend tasks and a serial loop");
    sub->add_option("--shape", opt->shapes, "Shapes, comma-separated: chain, tree, fanout, forkjoin, wavefront, "
                                            "layered, random, series_parallel")
        ->delimiter(',')
        ->capture_default_str();
    CLI::Option* tasks = sub->add_option("-n,--tasks", opt->tasks, "Graph sizes (tasks), comma-separated")
                             ->delimiter(',')
                             ->check(CLI::Range(1u, 1u << 30))
                             ->capture_default_str();
    sub->add_option("--cost", opt->cost,
                    "Task cost model: empty, fixed:NS, uniform:LO:HI, pareto:XMIN[:ALPHA[:CAP]], "
                    "lognormal:MEDIAN[:SIGMA[:CAP]]")
        ->capture_default_str();
    sub->add_option("--seed", opt->seed, "Seed of the random shapes and costs")->capture_default_str();
    sub->add_option("--min-tasks-per-rep", opt->min_tasks_per_rep,
                    "Small graphs are replayed until a timed repetition covers this many tasks")
        ->check(CLI::Range(1u, 1u << 30))
        ->capture_default_str();
    sub->add_option("--rep-budget-ms", opt->rep_budget_ms,
                    "...but a repetition replays a graph fewer times if that many replays would take longer")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    graph::add_settee_options(*sub, opt->settee);

    ctx.add_command(sub, [&ctx, opt, tasks] {
        try {
            for (const auto& s : opt->shapes) (void)runtime::parse_shape(s);
            (void)runtime::CostModel::parse(opt->cost);
        } catch (const std::invalid_argument& e) {
            std::cerr << "settee-bench graph: " << e.what() << '\n';
            std::exit(2);
        }
        graph::run_graph(ctx, *opt, tasks->count() != 0);
    });
}

}  // namespace settee::bench

#else  // !SETTEE_BENCH_HAS_RUNTIME

#include <cstdlib>
#include <iostream>

namespace settee::bench {

// Without the runtime library there are no synthetic graphs to replay; the subcommand says so.
void register_graph(CLI::App& app, BenchContext& ctx) {
    CLI::App* sub = app.add_subcommand("graph", "Replay synthetic task graphs (needs settee::runtime)");
    sub->allow_extras();
    ctx.add_command(sub, [] {
        std::cerr << "settee-bench graph: this settee-bench was built without settee::runtime\n";
        std::exit(1);
    });
}

}  // namespace settee::bench

#endif  // SETTEE_BENCH_HAS_RUNTIME
