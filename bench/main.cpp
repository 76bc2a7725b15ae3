// bench/main.cpp — settee-bench: fork-join, deque, graph and fiber micro-benchmarks.
//
//   settee-bench spawn  [--workload fib,skynet,flat] [--fib-n 32] ...
//   settee-bench deque  [--items N] ...
//   settee-bench graph  ...                          (when built with bench/graph_main.cpp)
//   settee-bench fiber  ...                          (when built with bench/fiber_switch.cpp)
//   settee-bench embed  [--items 100,1000,10000] ... (with the runtime: bench/embed_main.cpp)
//   settee-bench loop   [--iterations 100] ...       (with the runtime: bench/loop_main.cpp)
//   settee-bench scene  SCENE [--steps 20] ...       (with the simulation: bench/scene_main.cpp)
//   settee-bench cpus   [--kib 32] [--ms 20]         (are this machine's CPUs equally fast? bench/cpus_main.cpp)
// Common options (before or after the subcommand): --threads 1,2 --reps 7
//   --strategy ws,ws-locality,central,serial --runtime settee,tbb,omp,serial --table --json
#include "bench_common.hpp"

#ifdef SETTEE_BENCH_HAS_RUNTIME
namespace settee::bench {
void register_embed(CLI::App& app, BenchContext& ctx);  // bench/embed_main.cpp
void register_loop(CLI::App& app, BenchContext& ctx);   // bench/loop_main.cpp
void register_recompile(CLI::App& app, BenchContext& ctx);  // bench/recompile_main.cpp
}
#endif
#ifdef SETTEE_BENCH_HAS_SIM
namespace settee::bench {
void register_scene(CLI::App& app, BenchContext& ctx);  // bench/scene_main.cpp
}
#endif

int main(int argc, char** argv) {
    CLI::App app{"settee-bench: settee scheduler benchmarks against oneTBB, OpenMP and serial code. "
                 "One JSON object per line on stdout; an aligned table on a terminal or with --table."};
    app.require_subcommand(1);

    settee::bench::BenchContext ctx;
    ctx.add_common_options(app);
    settee::bench::register_spawn(app, ctx);
    settee::bench::register_deque(app, ctx);
    settee::bench::register_cpus(app, ctx);
#ifdef SETTEE_BENCH_HAS_GRAPH
    settee::bench::register_graph(app, ctx);
#endif
#ifdef SETTEE_BENCH_HAS_FIBER
    settee::bench::register_fiber(app, ctx);
#endif
#ifdef SETTEE_BENCH_HAS_RUNTIME
    settee::bench::register_embed(app, ctx);
    settee::bench::register_loop(app, ctx);
    settee::bench::register_recompile(app, ctx);
#endif
#ifdef SETTEE_BENCH_HAS_SIM
    settee::bench::register_scene(app, ctx);
#endif

    CLI11_PARSE(app, argc, argv);
    return ctx.run_selected();
}
