// bench/recompile_main.cpp — `settee-bench recompile`: re-emitting and compiling an annotated
// step graph, as a simulation does when a contact changes its structure.
//
//   settee-bench recompile [--tasks 100,1000,10000] [--compiles 0]
//
// The graph (what a step of `objects` deformable objects emits): per object three buffers
// x, v, f of `blocks` blocks; tasks
//   clear       write f
//   force b     read x.block(b) and its neighbours, accumulate f.block(b)       (blocks tasks)
//   interact    for every object but the first: read both objects' x, accumulate both f
//   solve b     read f.block(b), read_write v.block(b)                          (blocks tasks)
//   integrate   read v, read_write x
// so 2 * blocks + 3 tasks per object (blocks = 4: 11) and a few accesses each. A repetition
// re-emits the whole graph on the same Graph object (buffers declared again, closures moved in)
// and compiles it, `compiles` times (0: enough for about 2 ms); the first warm-up runs make
// the measured compiles warm (the allocator holds the previous compile's memory).
// `tasks` = tasks per graph x compiles, so ns_per_task is the cost per task of re-emit +
// compile; issue 8's target is <= 50 ns. `result` is a hash of the compiled graph's edges.
// Rows: `emit+compile` (Graph::compile()) and `emit+compile(previous)` (Graph::compile(previous),
// what the simulation does: the new graph's unchanged tasks are matched to the old graph's, by
// name and accesses, to keep their costs, last workers and static lists; the previous graph
// here never ran, so the row times the matching, not the copying of learnt state).
#include "bench_common.hpp"

#ifdef SETTEE_BENCH_HAS_RUNTIME

#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "settee/runtime/runtime.hpp"

namespace settee::bench {

namespace {

struct RecompileOptions {
    std::vector<unsigned> tasks{100, 1000, 10000};
    unsigned compiles = 0;
    unsigned blocks = 4;
};

/// Emits the step graph of `objects` objects into `g` (empty) and compiles it, from `previous`
/// when given (Graph::compile(previous): unchanged tasks keep what the old graph learnt).
runtime::CompiledGraph emit_step(runtime::Graph& g, unsigned objects, unsigned blocks, std::vector<double>& sink,
                                 runtime::CompiledGraph* previous = nullptr) {
    using runtime::DataHandle;
    const std::uint64_t n = 64ull * blocks;  // elements per vector
    std::vector<DataHandle> xs(objects), fs(objects);
    double* const out = sink.data();
    for (unsigned o = 0; o < objects; ++o) {
        const DataHandle x = g.buffer("x", n), v = g.buffer("v", n), f = g.buffer("f", n);
        xs[o] = x;
        fs[o] = f;
        g.emit("clear", [out, o] { out[o] = 0; }).write(f).cluster(o);
        for (unsigned b = 0; b < blocks; ++b) {
            const std::uint64_t lo = b == 0 ? 0 : b - 1, hi = std::min<std::uint64_t>(b + 2, blocks);
            g.emit("force", [out, o, b] { out[o] += b; })
                .read(x.sub(lo * n / blocks, hi * n / blocks))
                .accumulate(f.block(b, blocks))
                .cluster(o);
        }
        if (o > 0)
            g.emit("interact", [out, o] { out[o] += out[o - 1]; })
                .read(xs[o - 1])
                .read(x)
                .accumulate(fs[o - 1])
                .accumulate(f);
        for (unsigned b = 0; b < blocks; ++b)
            g.emit("solve", [out, o, b] { out[o] *= 1.0 + b; })
                .read(f.block(b, blocks))
                .read_write(v.block(b, blocks))
                .cluster(o);
        g.emit("integrate", [out, o] { out[o] -= 1; }).read(v).read_write(x).cluster(o);
    }
    return previous != nullptr ? g.compile(std::move(*previous)) : g.compile();
}

std::uint64_t edge_hash(const runtime::CompiledGraph& c) {
    std::uint64_t h = 1469598103934665603ull;
    for (std::uint32_t t = 0; t < c.task_count(); ++t)
        for (const std::uint32_t s : c.successors(runtime::TaskId{t})) h = (h ^ (std::uint64_t{t} << 32 | s)) * 1099511628211ull;
    return h;
}

class RecompileBench {
public:
    RecompileBench(BenchContext& ctx, const RecompileOptions& o) : ctx_(ctx), o_(o) {}

    void run() {
        std::vector<Contender> cs;
        for (const unsigned want : o_.tasks)
            for (const bool from_previous : {false, true}) {
            const unsigned per_object = 2 * o_.blocks + 3;
            const unsigned objects = std::max(1u, want / per_object);
            struct State {
                runtime::Graph g{"step"};
                runtime::CompiledGraph compiled;
                std::vector<double> sink;
            };
            auto st = std::make_shared<State>();
            st->sink.assign(objects, 0.0);
            st->compiled = emit_step(st->g, objects, o_.blocks, st->sink);
            const std::uint64_t expected = edge_hash(st->compiled);
            const std::size_t tasks = st->compiled.task_count();
            unsigned compiles = o_.compiles;
            if (compiles == 0) compiles = static_cast<unsigned>(std::clamp<std::size_t>(20000 / tasks, 1, 2000));

            Contender c;
            c.record.bench = "recompile";
            c.record.runtime = "settee";
            c.record.strategy = from_previous ? "emit+compile(previous)" : "emit+compile";
            c.record.threads = 1;
            c.record.tasks = tasks * compiles;
            c.record.extra["shape"] = "step,objects=" + std::to_string(objects) + ",blocks=" + std::to_string(o_.blocks);
            c.record.extra["graph_tasks"] = tasks;
            c.record.extra["graph_edges"] = st->compiled.edge_count();
            c.record.extra["compiles_per_rep"] = compiles;
            c.expected = expected;
            const unsigned blocks = o_.blocks;
            c.run = [st, objects, blocks, compiles, from_previous] {
                for (unsigned k = 0; k < compiles; ++k)
                    st->compiled = emit_step(st->g, objects, blocks, st->sink, from_previous ? &st->compiled : nullptr);
                return std::uint64_t{0};
            };
            c.finish = [st] { return edge_hash(st->compiled); };
            cs.push_back(std::move(c));
        }
        run_contenders(ctx_, cs);
    }

private:
    BenchContext& ctx_;
    RecompileOptions o_;
};

}  // namespace

void register_recompile(CLI::App& app, BenchContext& ctx) {
    auto opts = std::make_shared<RecompileOptions>();
    CLI::App* sub = app.add_subcommand("recompile", "Re-emit and compile an annotated simulation step graph, warm");
    sub->add_option("--tasks", opts->tasks, "Approximate tasks per graph")
        ->delimiter(',')
        ->check(CLI::Range(1u, 10000000u))
        ->capture_default_str();
    sub->add_option("--compiles", opts->compiles, "Compiles per repetition (0: about 20000 tasks' worth)")
        ->capture_default_str();
    sub->add_option("--blocks", opts->blocks, "Blocks per state vector")->check(CLI::Range(1u, 64u))->capture_default_str();
    ctx.add_command(sub, [&ctx, opts] { RecompileBench{ctx, *opts}.run(); });
}

}  // namespace settee::bench

#endif  // SETTEE_BENCH_HAS_RUNTIME
