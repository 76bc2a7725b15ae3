// bench/fiber_main.cpp — `settee-bench fiber`: the cost of one fiber context switch.
//
// The measurement itself lives in bench/fiber_switch.cpp (it drives the scheduler's private
// FiberContext); this file only turns it into result lines. Each repetition calls
// settee_bench_fiber_switch_ns(switches), which returns nanoseconds per switch; the row's
// per-task figures are those values (tasks = switches). The function returns only a time, so
// `result` is the number of switches asked for; a repetition that reports a non-positive time
// counts as a wrong result and aborts the run.
#ifdef SETTEE_BENCH_HAS_FIBER

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "bench_common.hpp"

double settee_bench_fiber_switch_ns(std::size_t switches);

namespace settee::bench {
namespace {

struct FiberOptions {
    std::size_t switches = 1000000;
};

void run_fiber(BenchContext& ctx, const FiberOptions& o) {
    if (!ctx.wants("settee")) return;
    ctx.progress("fiber switch");
    const auto once = [&] { return settee_bench_fiber_switch_ns(o.switches); };
    Timing t;
    const auto w0 = std::chrono::steady_clock::now();
    once();  // warm-up: first stack allocation and page faults
    const auto w1 = std::chrono::steady_clock::now();
    const unsigned reps = ctx.reps().after_warmup(std::chrono::duration<double, std::nano>(w1 - w0).count());
    for (unsigned r = 0; r < reps; ++r) {
        const double ns = once();
        t.rep_ns.push_back(ns * static_cast<double>(o.switches));
        // A switch that took no time did not happen: count it as a wrong result.
        t.results.push_back(ns > 0 ? o.switches : 0);
    }
    Record rec;
    rec.bench = "fiber_switch";
    rec.runtime = "settee";
    rec.strategy = scheduler::has_fibers() ? "fiber" : "none";
    rec.threads = 1;
    rec.tasks = o.switches;
    rec.timing = std::move(t);
    ctx.reporter().report(std::move(rec), o.switches);
}

}  // namespace

void register_fiber(CLI::App& app, BenchContext& ctx) {
    auto opts = std::make_shared<FiberOptions>();
    CLI::App* sub = app.add_subcommand("fiber", "Fiber context switch cost (one thread)");
    sub->add_option("--switches", opts->switches, "Context switches per repetition")
        ->check(CLI::Range(std::size_t{1}, std::size_t{1} << 34))
        ->capture_default_str();
    ctx.add_command(sub, [&ctx, opts] { run_fiber(ctx, *opts); });
}

}  // namespace settee::bench

#endif  // SETTEE_BENCH_HAS_FIBER
