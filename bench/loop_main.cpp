// bench/loop_main.cpp — `settee-bench loop`: a conjugate-gradient-shaped loop, each iteration a
// nested run of a task graph, against the same body written as a plain C++ loop.
//
//   settee-bench loop [--iterations 100] [--n 16384] [--blocks 16] [--graph-strategy fine,static]
//                     [--mode nested,direct] [--threads 1,2] [--strategy ws]
//
// The iteration (CG on the 1-D Laplacian, `blocks` blocks of n / blocks elements):
//   matvec+dot   per block: q = A p on the block, partial of p.q      -> ScalarReduction "pq"
//   update+dot   per block: x += a p, r -= a q (a = rr / pq), partial of r.r -> "rr"
//   direction    per block: p = r + b p (b = rr_new / rr)
// that is 2 dot products and 3 vector updates (x, r, p) plus the matrix-vector product, 3 x
// blocks + 2 tasks per iteration; between iterations the loop condition moves rr_new into rr.
// The plain loop runs the same block functions in the same order and folds the partials in
// the reductions' tree, so both produce the same bits; the result (checked for every
// repetition) is a hash of x.
//
// Every row runs the same machine code on the same memory: the block kernels are compiled once
// (not inlined into the plain loop or into the task closures) and all rows share one CG state,
// reset before each repetition. Without that the comparison measured code placement and page
// placement: on one 2-vCPU machine the same graph row was 1.17x the plain loop in one build
// and 1.01-1.07x in another that only added a debug print, with the runtime's own
// functions under 1% of the samples (perf, cpu-clock). Pin the process (taskset) to compare
// runs: the two vCPUs of a VM need not be equally fast.
//
// Rows:
//   serial  plain/loop              the body as a plain C++ loop, 1 thread: the floor
//   settee  <exec>/<graph>/nested   one outer task, Graph::emit_loop over the body graph
//           <exec>/<graph>/direct   the calling thread runs body.run() per iteration itself
//   omp     parallel+for            the plain loop's body in one OpenMP parallel region, an
//                                   `omp for schedule(static)` per phase: what a barrier per
//                                   join costs on this machine, with no graph at all
// `tasks` = iterations, so ns_per_task is ns per iteration. Each settee row carries
// `overhead_ns_per_iteration` = (its median - the plain loop's median) / iterations and
// `vs_plain` = its median / the plain loop's median (both from the same invocation); the
// targets of issue 8 are <= 2000 ns and <= 1.10 on one thread. Settee rows add
// `jobs_per_iteration` and `steals_per_iteration` (the executor's counters, per iteration;
// absent on the serial executor, which keeps none, and always 0 steals on the central queue);
// static rows the body plan's `body_lists` (non-empty worker lists) and `body_cross_edges`
// (edges a run synchronises on).
#include "bench_common.hpp"

#ifdef SETTEE_BENCH_HAS_RUNTIME

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "settee/runtime/runtime.hpp"

#ifdef SETTEE_BENCH_HAS_OMP
#include <omp.h>
#endif

#if defined(_MSC_VER)
#define SETTEE_BENCH_NOINLINE __declspec(noinline)
#else
#define SETTEE_BENCH_NOINLINE __attribute__((noinline))
#endif

namespace settee::bench {
namespace {

struct LoopOptions {
    unsigned iterations = 100;
    std::size_t n = 16384;
    unsigned blocks = 16;
    std::vector<std::string> graph_strategies{"fine", "static"};
    std::vector<std::string> modes{"nested", "direct"};
};

/// The CG state and its block kernels, shared by the plain loop and the graph.
struct Cg {
    std::size_t n;
    unsigned blocks;
    std::vector<double> x, r, p, q, b;
    double rr = 0;  ///< r.r of the current iteration's start

    Cg(std::size_t size, unsigned block_count)
        : n(size), blocks(block_count), x(size), r(size), p(size), q(size), b(size) {
        for (std::size_t i = 0; i < n; ++i) b[i] = 1.0 + static_cast<double>(i % 13) * 0.125;
    }

    [[nodiscard]] std::size_t lo(unsigned k) const { return k * (n / blocks) + std::min<std::size_t>(k, n % blocks); }
    [[nodiscard]] std::size_t hi(unsigned k) const { return lo(k) + n / blocks + (k < n % blocks ? 1 : 0); }

    void reset() {
        std::fill(x.begin(), x.end(), 0.0);
        r = b;
        p = b;
        double s = 0;
        for (const double v : r) s += v * v;
        rr = s;
    }
    SETTEE_BENCH_NOINLINE double matvec_dot(unsigned k) {
        double s = 0;
        for (std::size_t i = lo(k), e = hi(k); i < e; ++i) {
            const double left = i > 0 ? p[i - 1] : 0.0, right = i + 1 < n ? p[i + 1] : 0.0;
            q[i] = 2.0 * p[i] - left - right;
            s += p[i] * q[i];
        }
        return s;
    }
    SETTEE_BENCH_NOINLINE double update_dot(unsigned k, double alpha) {
        double s = 0;
        for (std::size_t i = lo(k), e = hi(k); i < e; ++i) {
            x[i] += alpha * p[i];
            r[i] -= alpha * q[i];
            s += r[i] * r[i];
        }
        return s;
    }
    SETTEE_BENCH_NOINLINE void direction(unsigned k, double beta) {
        for (std::size_t i = lo(k), e = hi(k); i < e; ++i) p[i] = r[i] + beta * p[i];
    }
    [[nodiscard]] std::uint64_t hash() const {
        std::uint64_t h = 1469598103934665603ull;
        for (const double v : x) {
            std::uint64_t bits;
            std::memcpy(&bits, &v, sizeof bits);
            h = (h ^ bits) * 1099511628211ull;
        }
        return h;
    }
};

/// The ScalarReduction tree (split at lo + (hi - lo) / 2), for the plain loop.
double tree(const double* p, unsigned lo, unsigned hi) {
    if (hi - lo == 1) return p[lo];
    const unsigned mid = lo + (hi - lo) / 2;
    return tree(p, lo, mid) + tree(p, mid, hi);
}

void plain_loop(Cg& cg, unsigned iterations, std::vector<double>& part) {
    for (unsigned it = 0; it < iterations; ++it) {
        for (unsigned k = 0; k < cg.blocks; ++k) part[k] = cg.matvec_dot(k);
        const double alpha = cg.rr / tree(part.data(), 0, cg.blocks);
        for (unsigned k = 0; k < cg.blocks; ++k) part[k] = cg.update_dot(k, alpha);
        const double rr_new = tree(part.data(), 0, cg.blocks);
        const double beta = rr_new / cg.rr;
        for (unsigned k = 0; k < cg.blocks; ++k) cg.direction(k, beta);
        cg.rr = rr_new;
    }
}

#ifdef SETTEE_BENCH_HAS_OMP
/// The OpenMP peer: the plain loop's body in one parallel region for all iterations, each phase
/// an `omp for schedule(static)` over the blocks (its implicit barrier is the phase's join).
/// Every thread folds the partials itself after the barrier, in the same tree, so the bits are
/// the plain loop's and no `single` (a fourth barrier) is needed; the two reductions have their
/// own partials so that no thread overwrites a partial another one is still folding, and r.r is
/// a per-thread copy, written back once by the master.
void omp_loop(Cg& cg, unsigned iterations, int threads, std::vector<double>& pq_part, std::vector<double>& rr_part) {
    double* const pq = pq_part.data();
    double* const rr = rr_part.data();
    const int nb = static_cast<int>(cg.blocks);
    const double rr0 = cg.rr;
    double rr_end = rr0;
#pragma omp parallel num_threads(threads)
    {
        double rr_now = rr0;
        for (unsigned it = 0; it < iterations; ++it) {
#pragma omp for schedule(static)
            for (int k = 0; k < nb; ++k) pq[k] = cg.matvec_dot(static_cast<unsigned>(k));
            const double alpha = rr_now / tree(pq, 0, cg.blocks);
#pragma omp for schedule(static)
            for (int k = 0; k < nb; ++k) rr[k] = cg.update_dot(static_cast<unsigned>(k), alpha);
            const double rr_new = tree(rr, 0, cg.blocks);
            const double beta = rr_new / rr_now;
#pragma omp for schedule(static)
            for (int k = 0; k < nb; ++k) cg.direction(static_cast<unsigned>(k), beta);
            rr_now = rr_new;
        }
#pragma omp masked
        rr_end = rr_now;
    }
    cg.rr = rr_end;
}
#endif

/// The body graph of one iteration and the outer graph looping over it.
struct CgGraphs {
    runtime::CompiledGraph body;
    runtime::CompiledGraph outer;
    std::unique_ptr<runtime::ScalarReduction<double>> pq, rr_new;
    unsigned trips = 0;
};

std::shared_ptr<CgGraphs> build_graphs(Cg& cg, unsigned iterations) {
    using namespace settee::runtime;
    auto gs = std::make_shared<CgGraphs>();
    Graph outer("cg");
    // The body shares the outer graph's buffers, so the loop's hand-written accesses below are
    // checked against it (the body stays a CompiledGraph of its own: --mode direct runs it).
    Graph g = outer.subgraph("cg iteration");
    const std::uint64_t n = cg.n;
    const DataHandle x = g.buffer("x", n), r = g.buffer("r", n), p = g.buffer("p", n), q = g.buffer("q", n);
    const unsigned nb = cg.blocks;
    gs->pq = std::make_unique<ScalarReduction<double>>(g, "pq", nb);
    gs->rr_new = std::make_unique<ScalarReduction<double>>(g, "rr", nb);
    ScalarReduction<double> pq = *gs->pq, rr_new = *gs->rr_new;
    for (unsigned k = 0; k < nb; ++k)
        pq.partial("matvec+dot", k, [&cg, k] { return cg.matvec_dot(k); })
            .read(p.sub(cg.lo(k) > 0 ? cg.lo(k) - 1 : 0, std::min<std::uint64_t>(cg.hi(k) + 1, n)))
            .write(q.sub(cg.lo(k), cg.hi(k)));
    pq.finish();
    for (unsigned k = 0; k < nb; ++k)
        rr_new.partial("update+dot", k, [&cg, pq, k] { return cg.update_dot(k, cg.rr / pq.value()); })
            .read(pq.result())
            .read(p.sub(cg.lo(k), cg.hi(k)))
            .read(q.sub(cg.lo(k), cg.hi(k)))
            .read_write(x.sub(cg.lo(k), cg.hi(k)))
            .read_write(r.sub(cg.lo(k), cg.hi(k)));
    rr_new.finish();
    for (unsigned k = 0; k < nb; ++k)
        g.emit("direction", [&cg, rr_new, k] { cg.direction(k, rr_new.value() / cg.rr); })
            .read(rr_new.result())
            .read(r.sub(cg.lo(k), cg.hi(k)))
            .read_write(p.sub(cg.lo(k), cg.hi(k)));
    gs->body = g.compile();

    CgGraphs* raw = gs.get();
    outer.emit_loop("cg loop", gs->body, [&cg, raw, rr_new, iterations] {
             if (raw->trips > 0) cg.rr = rr_new.value();  // the previous iteration's r.r
             return raw->trips++ < iterations;
         })
        .read_write(x)
        .read_write(r)
        .read_write(p)
        .read_write(q)
        .read_write(pq.partials())
        .read_write(pq.result())
        .read_write(rr_new.partials())
        .read_write(rr_new.result());
    gs->outer = outer.compile();
    return gs;
}

class LoopBench {
public:
    LoopBench(BenchContext& ctx, const LoopOptions& o) : ctx_(ctx), o_(o) {}

    void run() {
        const std::string shape = "n=" + std::to_string(o_.n) + ",blocks=" + std::to_string(o_.blocks) +
                                  ",it=" + std::to_string(o_.iterations);
        // The serial truth.
        Cg ref(o_.n, o_.blocks);
        std::vector<double> part(o_.blocks);
        ref.reset();
        plain_loop(ref, o_.iterations, part);
        const std::uint64_t expected = ref.hash();

        auto plain_median = std::make_shared<double>(0);
        std::vector<Contender> cs;
        // One state for every row (see the top note); each repetition's prepare resets it.
        const auto cg = std::make_shared<Cg>(o_.n, o_.blocks);
        {
            auto scratch = std::make_shared<std::vector<double>>(o_.blocks);
            Contender c = contender(cg, shape, "serial", "plain/loop", 1, expected, plain_median, true);
            c.run = [cg, scratch, its = o_.iterations] {
                plain_loop(*cg, its, *scratch);
                return std::uint64_t{0};
            };
            cs.push_back(std::move(c));
        }
#ifdef SETTEE_BENCH_HAS_OMP
        if (ctx_.wants("omp")) {
            omp_set_dynamic(0);
            for (const unsigned threads : ctx_.options().threads) {
                auto pq = std::make_shared<std::vector<double>>(o_.blocks);
                auto rr = std::make_shared<std::vector<double>>(o_.blocks);
                Contender c = contender(cg, shape, "omp", "parallel+for", threads, expected, plain_median, false);
                c.run = [cg, pq, rr, its = o_.iterations, t = static_cast<int>(threads)] {
                    omp_loop(*cg, its, t, *pq, *rr);
                    return std::uint64_t{0};
                };
                c.annotate = [inner = c.annotate](Record& r) {
                    inner(r);
                    r.extra["omp_impl"] = kOmpImpl;
                };
                c.after = [] { settle_process(); };  // libgomp's threads spin after the region
                cs.push_back(std::move(c));
            }
        }
#endif
        if (ctx_.wants("settee")) {
            for (const unsigned threads : ctx_.options().threads)
                for (const auto& cfg : ctx_.settee_configs()) {
                    if (ctx_.skip_serial_kind(cfg.kind, threads)) continue;
                    const unsigned t = cfg.kind == scheduler::ExecutorKind::serial ? 1 : threads;
                    std::shared_ptr<scheduler::Executor> exec = ctx_.make_executor(cfg.kind, t, cfg.asymmetric_fences);
                    for (const std::string& gname : o_.graph_strategies) {
                        const runtime::Strategy gs = runtime::parse_strategy(gname);
                        for (const std::string& mode : o_.modes) {
                            std::shared_ptr<CgGraphs> graphs = build_graphs(*cg, o_.iterations);
                            graphs->body.prepare(gs, exec->concurrency());
                            graphs->outer.prepare(gs, exec->concurrency());
                            Contender c = contender(cg, shape, "settee",
                                                    cfg.name + "/" + runtime::to_string(gs) + "/" + mode, t, expected,
                                                    plain_median, false);
                            const unsigned its = o_.iterations;
                            if (mode == "nested") {
                                c.run = [cg, graphs, exec, gs] {
                                    graphs->trips = 0;
                                    graphs->outer.run(*exec, gs);
                                    return std::uint64_t{0};
                                };
                            } else {
                                c.run = [cg, graphs, exec, gs, its] {
                                    for (unsigned it = 0; it < its; ++it) {
                                        graphs->body.run(*exec, gs);
                                        cg->rr = graphs->rr_new->value();
                                    }
                                    return std::uint64_t{0};
                                };
                            }
                            // Jobs and steals per iteration, over the timed repetitions and
                            // the warm-up (worker_stats() counters, read around each run).
                            struct Counts {
                                std::uint64_t jobs = 0, steals = 0, runs = 0;
                            };
                            auto total = std::make_shared<Counts>(), mark = std::make_shared<Counts>();
                            const auto read = [exec] {
                                Counts k;
                                for (const scheduler::WorkerStats& w : exec->worker_stats()) {
                                    k.jobs += w.jobs;
                                    k.steals += w.steals;
                                }
                                return k;
                            };
                            c.before = [read, mark] { *mark = read(); };
                            c.after = [read, mark, total] {
                                const Counts now = read();
                                total->jobs += now.jobs - mark->jobs;
                                total->steals += now.steals - mark->steals;
                                ++total->runs;
                            };
                            c.annotate = [inner = c.annotate, total, its](Record& r) {
                                inner(r);
                                if (total->runs == 0 || total->jobs == 0) return;  // no counters (serial)
                                const double per = static_cast<double>(total->runs) * its;
                                r.extra["jobs_per_iteration"] = std::round(total->jobs / per * 10) / 10;
                                r.extra["steals_per_iteration"] = std::round(total->steals / per * 10) / 10;
                            };
                            if (gs == runtime::Strategy::static_partition) {
                                // The body's plan: how many lists, how many edges a run waits on.
                                const runtime::StaticPartitionStats st =
                                    graphs->body.static_partition_stats(exec->concurrency());
                                c.annotate = [inner = c.annotate, st](Record& r) {
                                    inner(r);
                                    r.extra["body_lists"] = st.lists;
                                    r.extra["body_cross_edges"] = st.counted_edges;
                                };
                            }
                            cs.push_back(std::move(c));
                        }
                    }
                }
        }
        run_contenders(ctx_, cs);
    }

private:
    Contender contender(const std::shared_ptr<Cg>& cg, const std::string& shape, const std::string& runtime,
                        const std::string& strategy, unsigned threads, std::uint64_t expected,
                        const std::shared_ptr<double>& plain_median, bool is_plain) {
        Contender c;
        c.record.bench = "loop";
        c.record.runtime = runtime;
        c.record.strategy = strategy;
        c.record.threads = threads;
        c.record.tasks = o_.iterations;
        c.record.extra["shape"] = shape;
        c.expected = expected;
        c.prepare = [cg] { cg->reset(); };
        c.finish = [cg] { return cg->hash(); };
        const unsigned its = o_.iterations;
        const unsigned tasks_per_iteration = 3 * o_.blocks + 2;
        c.annotate = [plain_median, is_plain, its, tasks_per_iteration](Record& r) {
            const double median = median_of(r.timing.rep_ns);
            r.extra["iterations"] = its;
            r.extra["tasks_per_iteration"] = tasks_per_iteration;
            if (is_plain) {
                *plain_median = median;  // annotated first: the plain loop is the first contender
                return;
            }
            if (*plain_median > 0) {
                r.extra["overhead_ns_per_iteration"] = std::round((median - *plain_median) / its);
                r.extra["vs_plain"] = std::round(median / *plain_median * 1000) / 1000;
            }
        };
        return c;
    }

    BenchContext& ctx_;
    LoopOptions o_;
};

}  // namespace

void register_loop(CLI::App& app, BenchContext& ctx) {
    auto opts = std::make_shared<LoopOptions>();
    CLI::App* sub = app.add_subcommand(
        "loop", "A CG-shaped loop (2 dot products, 3 vector updates per iteration) as nested graph runs vs a plain loop");
    sub->add_option("--iterations", opts->iterations, "Iterations per repetition")
        ->check(CLI::Range(1u, 1000000u))
        ->capture_default_str();
    sub->add_option("--n", opts->n, "Vector length")->check(CLI::Range(1, 1 << 26))->capture_default_str();
    sub->add_option("--blocks", opts->blocks, "Blocks per vector operation")
        ->check(CLI::Range(1u, 4096u))
        ->capture_default_str();
    sub->add_option("--graph-strategy", opts->graph_strategies, "Graph strategies: fine, coarse, static, affinity")
        ->delimiter(',')
        ->capture_default_str();
    sub->add_option("--mode", opts->modes, "nested (emit_loop inside a task), direct (body.run() per iteration)")
        ->delimiter(',')
        ->check(CLI::IsMember({"nested", "direct"}))
        ->capture_default_str();
    ctx.add_command(sub, [&ctx, opts] {
        if (opts->blocks > opts->n) throw CLI::ValidationError("--blocks", "more blocks than elements");
        LoopBench{ctx, *opts}.run();
    });
}

}  // namespace settee::bench

#endif  // SETTEE_BENCH_HAS_RUNTIME
