// bench/spawn_main.cpp — `settee-bench spawn`: fork-join spawn cost, settee against its peers.
//
// Workloads (the fork-join set of the field, one spawn per call, no cut-off):
//   fib     fib(n): spawn fib(n-1), compute fib(n-2) inline, join. tasks = spawns = fib(n+1)-1.
//   skynet  a 10-way tree of depth d (10^d leaves, leaf i returns i): every node spawns all ten
//           children, then waits for them. tasks = spawns = 10 + 100 + ... + 10^d.
//   flat    N empty tasks spawned one after another by one thread, then one wait. Each task sets
//           its own byte (so the result is checkable); tasks = N.
//   nqueens count the placements of n queens (bitmask board): every node spawns one task per
//           free square of its row, then waits for them. tasks = spawns (counted serially).
// The same structure runs on every runtime:
//   settee  Task fork/join (fib, skynet) and TaskGroup (flat) on make_executor() of each strategy;
//           the root is a Task forked and joined from the main thread (see run_root), or with
//           --root direct the recursion is called on the main thread itself.
//   tbb     tbb::task_group per call inside tbb::task_arena(T).execute, with a global_control
//           capping the process at T threads.
//   omp     #pragma omp task / taskwait inside parallel num_threads(T) + single.
//   serial  the plain recursion / loop: the floor.
// Each repetition's result is checked against the closed-form value.
//
// Executors, arenas and task groups are made once per configuration, outside the timed region:
// a repetition times the root's fork and join (arena.execute / parallel region for the peers)
// and everything spawned beneath it.
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "bench_common.hpp"

#ifdef SETTEE_BENCH_HAS_TBB
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/task_arena.h>
#include <oneapi/tbb/task_group.h>
#include <oneapi/tbb/version.h>
#endif
#ifdef SETTEE_BENCH_HAS_OMP
#include <omp.h>
#endif

namespace settee::bench {
namespace {

using scheduler::Executor;
using scheduler::Task;
using scheduler::TaskGroup;

constexpr unsigned kSkynetWidth = 10;

// ---- closed forms and counts ----------------------------------------------------------------

std::uint64_t fib_value(unsigned n) {
    std::uint64_t a = 0, b = 1;
    for (unsigned i = 0; i < n; ++i) {
        const std::uint64_t c = a + b;
        a = b;
        b = c;
    }
    return a;
}

std::uint64_t pow10(unsigned d) {
    std::uint64_t p = 1;
    for (unsigned i = 0; i < d; ++i) p *= kSkynetWidth;
    return p;
}

std::uint64_t skynet_spawns(unsigned depth) {
    std::uint64_t s = 0;
    for (unsigned d = 1; d <= depth; ++d) s += pow10(d);
    return s;
}

// ---- serial --------------------------------------------------------------------------------

std::uint64_t fib_serial(unsigned n) {
    if (n < 2) return n;
    return fib_serial(n - 1) + fib_serial(n - 2);
}

std::uint64_t skynet_serial(std::uint64_t num, std::uint64_t size) {
    if (size == 1) return num;
    const std::uint64_t child = size / kSkynetWidth;
    std::uint64_t sum = 0;
    for (unsigned i = 0; i < kSkynetWidth; ++i) sum += skynet_serial(num + i * child, child);
    return sum;
}

// ---- settee -------------------------------------------------------------------------------

std::uint64_t fib_settee(Executor& ex, unsigned n) {
    if (n < 2) return n;
    std::uint64_t a = 0;
    Task t{ex, [&a, &ex, n] { a = fib_settee(ex, n - 1); }};
    t.fork();
    const std::uint64_t b = fib_settee(ex, n - 2);
    t.join();
    return a + b;
}

std::uint64_t skynet_settee(Executor& ex, std::uint64_t num, std::uint64_t size);

// Spawns children i..width-1 of one node, each frame on this stack, and joins them newest
// first: ten Task frames without a heap allocation.
std::uint64_t skynet_settee_children(Executor& ex, std::uint64_t num, std::uint64_t child, unsigned i) {
    std::uint64_t mine = 0;
    Task t{ex, [&mine, &ex, num, child, i] { mine = skynet_settee(ex, num + i * child, child); }};
    t.fork();
    const std::uint64_t rest = i + 1 < kSkynetWidth ? skynet_settee_children(ex, num, child, i + 1) : 0;
    t.join();
    return mine + rest;
}

std::uint64_t skynet_settee(Executor& ex, std::uint64_t num, std::uint64_t size) {
    if (size == 1) return num;
    return skynet_settee_children(ex, num, size / kSkynetWidth, 0);
}

// n-queens state: the queens placed so far as column and diagonal masks.
struct Board {
    unsigned n, row;
    std::uint32_t cols, diag1, diag2;
    [[nodiscard]] std::uint32_t free() const noexcept {
        return ~(cols | diag1 | diag2) & ((std::uint32_t{1} << n) - 1);
    }
    [[nodiscard]] Board place(std::uint32_t bit) const noexcept {
        return {n, row + 1, cols | bit, (diag1 | bit) << 1, (diag2 | bit) >> 1};
    }
};

// Solutions of n-queens (OEIS A000170), n = 0..16: the check for the nqueens workload.
constexpr std::uint64_t kQueensSolutions[] = {1, 1, 0, 0, 2, 10, 4, 40, 92, 352, 724, 2680, 14200,
                                              73712, 365596, 2279184, 14772512};

std::uint64_t nqueens_serial(const Board& b) {
    if (b.row == b.n) return 1;
    std::uint64_t sum = 0;
    for (std::uint32_t avail = b.free(); avail != 0; avail &= avail - 1)
        sum += nqueens_serial(b.place(avail & (~avail + 1)));
    return sum;
}

// Spawns made by the nqueens workload: one per child of every node.
std::uint64_t nqueens_spawns(const Board& b) {
    if (b.row == b.n) return 0;
    std::uint64_t s = 0;
    for (std::uint32_t avail = b.free(); avail != 0; avail &= avail - 1)
        s += 1 + nqueens_spawns(b.place(avail & (~avail + 1)));
    return s;
}

std::uint64_t nqueens_settee(Executor& ex, const Board& b);

// Spawns one child per bit of `avail`, each frame on this stack, joined newest first.
std::uint64_t nqueens_settee_children(Executor& ex, const Board& b, std::uint32_t avail) {
    const Board child = b.place(avail & (~avail + 1));
    avail &= avail - 1;
    std::uint64_t mine = 0;
    Task t{ex, [&mine, &ex, child] { mine = nqueens_settee(ex, child); }};
    t.fork();
    const std::uint64_t rest = avail != 0 ? nqueens_settee_children(ex, b, avail) : 0;
    t.join();
    return mine + rest;
}

std::uint64_t nqueens_settee(Executor& ex, const Board& b) {
    if (b.row == b.n) return 1;
    const std::uint32_t avail = b.free();
    return avail != 0 ? nqueens_settee_children(ex, b, avail) : 0;
}

struct FlatTask {
    std::uint8_t* flags;
    std::size_t i;
    void operator()() const noexcept { flags[i] = 1; }
};

// ---- oneTBB -------------------------------------------------------------------------------

#ifdef SETTEE_BENCH_HAS_TBB
std::uint64_t fib_tbb(unsigned n) {
    if (n < 2) return n;
    std::uint64_t a = 0;
    tbb::task_group g;
    g.run([&a, n] { a = fib_tbb(n - 1); });
    const std::uint64_t b = fib_tbb(n - 2);
    g.wait();
    return a + b;
}

std::uint64_t nqueens_tbb(const Board& b) {
    if (b.row == b.n) return 1;
    std::uint64_t sums[32];
    unsigned k = 0;
    tbb::task_group g;
    for (std::uint32_t avail = b.free(); avail != 0; avail &= avail - 1, ++k)
        g.run([&sums, k, child = b.place(avail & (~avail + 1))] { sums[k] = nqueens_tbb(child); });
    g.wait();
    std::uint64_t sum = 0;
    for (unsigned i = 0; i < k; ++i) sum += sums[i];
    return sum;
}

std::uint64_t skynet_tbb(std::uint64_t num, std::uint64_t size) {
    if (size == 1) return num;
    const std::uint64_t child = size / kSkynetWidth;
    std::uint64_t sums[kSkynetWidth];
    tbb::task_group g;
    for (unsigned i = 0; i < kSkynetWidth; ++i)
        g.run([&sums, num, child, i] { sums[i] = skynet_tbb(num + i * child, child); });
    g.wait();
    std::uint64_t sum = 0;
    for (std::uint64_t s : sums) sum += s;
    return sum;
}
#endif

// ---- OpenMP -------------------------------------------------------------------------------

#ifdef SETTEE_BENCH_HAS_OMP
std::uint64_t fib_omp(unsigned n) {
    if (n < 2) return n;
    std::uint64_t a = 0;
#pragma omp task shared(a) firstprivate(n)
    a = fib_omp(n - 1);
    const std::uint64_t b = fib_omp(n - 2);
#pragma omp taskwait
    return a + b;
}

std::uint64_t skynet_omp(std::uint64_t num, std::uint64_t size) {
    if (size == 1) return num;
    const std::uint64_t child = size / kSkynetWidth;
    std::uint64_t sums[kSkynetWidth];
    for (unsigned i = 0; i < kSkynetWidth; ++i) {
#pragma omp task shared(sums) firstprivate(num, child, i)
        sums[i] = skynet_omp(num + i * child, child);
    }
#pragma omp taskwait
    std::uint64_t sum = 0;
    for (std::uint64_t s : sums) sum += s;
    return sum;
}

std::uint64_t nqueens_omp(const Board& b) {
    if (b.row == b.n) return 1;
    std::uint64_t sums[32];
    unsigned k = 0;
    for (std::uint32_t avail = b.free(); avail != 0; avail &= avail - 1, ++k) {
        const Board child = b.place(avail & (~avail + 1));
#pragma omp task shared(sums) firstprivate(child, k)
        sums[k] = nqueens_omp(child);
    }
#pragma omp taskwait
    std::uint64_t sum = 0;
    for (unsigned i = 0; i < k; ++i) sum += sums[i];
    return sum;
}

void flat_omp(std::uint8_t* flags, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) {
#pragma omp task firstprivate(flags, i)
        flags[i] = 1;
    }
#pragma omp taskwait
}

/// Runs `f` as the single root of a parallel region of `threads` threads.
template <class F>
std::uint64_t omp_root(unsigned threads, F&& f) {
    std::uint64_t r = 0;
#pragma omp parallel num_threads(threads)
    {
#pragma omp single
        r = f();
    }
    return r;
}
#endif

// ---- driver -------------------------------------------------------------------------------

struct SpawnOptions {
    std::vector<std::string> workloads{"fib", "skynet", "flat", "nqueens"};
    unsigned fib_n = 32;
    unsigned skynet_depth = 6;
    std::size_t flat_n = 1000000;
    unsigned queens = 12;
};

class SpawnBench {
public:
    SpawnBench(BenchContext& ctx, const SpawnOptions& o) : ctx_(ctx), o_(o) {}

    void run() {
        for (const auto& w : o_.workloads) {
            if (w == "fib") run_fib();
            if (w == "skynet") run_skynet();
            if (w == "flat") run_flat();
            if (w == "nqueens") run_nqueens();
        }
    }

private:
    Record record(const std::string& bench, const std::string& runtime, const std::string& strategy,
                  unsigned threads, std::uint64_t tasks, Timing timing) const {
        Record r;
        r.bench = bench;
        r.runtime = runtime;
        r.strategy = strategy;
        r.threads = threads;
        r.tasks = tasks;
        r.timing = std::move(timing);
        return r;
    }

    // Runs `body(exec)` (the workload, from inside the root) for every selected strategy.
    template <class Body>
    void settee_rows(const std::string& bench, unsigned threads, std::uint64_t tasks, std::uint64_t expected,
                     Body&& body) {
        if (!ctx_.wants("settee")) return;
        for (const scheduler::Strategy s : ctx_.strategies()) {
            if (ctx_.skip_serial_strategy(s, threads)) continue;
            ctx_.progress(bench + " settee " + scheduler::to_string(s) + " T=" + std::to_string(threads));
            const auto exec = ctx_.make_executor(s, threads);
            exec->reset_stats();
            Timing t = measure(ctx_.reps(), [&] { return run_root(ctx_, *exec, [&] { return body(*exec); }); });
            std::uint64_t steals = 0;
            for (const auto& ws : exec->worker_stats()) steals += ws.steals;
            Record r = record(bench, "settee", scheduler::to_string(s),
                              s == scheduler::Strategy::serial ? 1 : threads, tasks, std::move(t));
            r.extra["root"] = ctx_.options().root;
            r.extra["steals_per_rep"] = steals / (r.timing.rep_ns.size() + 1);
            ctx_.reporter().report(std::move(r), expected);
        }
    }

    template <class Body>
    void tbb_row([[maybe_unused]] const std::string& bench, [[maybe_unused]] unsigned threads,
                 [[maybe_unused]] std::uint64_t tasks, [[maybe_unused]] std::uint64_t expected,
                 [[maybe_unused]] Body&& body) {
#ifdef SETTEE_BENCH_HAS_TBB
        if (!ctx_.wants("tbb")) return;
        ctx_.progress(bench + " tbb T=" + std::to_string(threads));
        tbb::global_control cap{tbb::global_control::max_allowed_parallelism, threads};
        tbb::task_arena arena{static_cast<int>(threads)};
        Timing t = measure(ctx_.reps(), [&] {
            std::uint64_t r = 0;
            arena.execute([&] { r = body(); });
            return r;
        });
        Record r = record(bench, "tbb", "task_group", threads, tasks, std::move(t));
        r.extra["tbb_version"] = TBB_VERSION_STRING;
        ctx_.reporter().report(std::move(r), expected);
#endif
    }

    template <class Body>
    void omp_row([[maybe_unused]] const std::string& bench, [[maybe_unused]] unsigned threads,
                 [[maybe_unused]] std::uint64_t tasks, [[maybe_unused]] std::uint64_t expected,
                 [[maybe_unused]] Body&& body) {
#ifdef SETTEE_BENCH_HAS_OMP
        if (!ctx_.wants("omp")) return;
        ctx_.progress(bench + " omp T=" + std::to_string(threads));
        omp_set_dynamic(0);  // num_threads(T) means T threads
        Timing t = measure(ctx_.reps(), [&] { return omp_root(threads, body); });
        Record r = record(bench, "omp", "task", threads, tasks, std::move(t));
        r.extra["omp_impl"] = kOmpImpl;
        ctx_.reporter().report(std::move(r), expected);
#endif
    }

    template <class Body>
    void serial_row(const std::string& bench, unsigned threads, std::uint64_t tasks, std::uint64_t expected,
                    Body&& body) {
        if (!ctx_.wants("serial")) return;
        const auto& ts = ctx_.options().threads;
        if (threads != *std::min_element(ts.begin(), ts.end())) return;  // one thread whatever T is
        ctx_.progress(bench + " serial");
        Timing t = measure(ctx_.reps(), body);
        ctx_.reporter().report(record(bench, "serial", "recursive", 1, tasks, std::move(t)), expected);
    }

    void run_fib() {
        const unsigned n = o_.fib_n;
        const std::uint64_t tasks = fib_value(n + 1) - 1, expected = fib_value(n);
        for (unsigned threads : ctx_.options().threads) {
            serial_row("fib", threads, tasks, expected, [n] { return fib_serial(n); });
            settee_rows("fib", threads, tasks, expected, [n](Executor& ex) { return fib_settee(ex, n); });
#ifdef SETTEE_BENCH_HAS_TBB
            tbb_row("fib", threads, tasks, expected, [n] { return fib_tbb(n); });
#endif
#ifdef SETTEE_BENCH_HAS_OMP
            omp_row("fib", threads, tasks, expected, [n] { return fib_omp(n); });
#endif
        }
    }

    void run_skynet() {
        const std::uint64_t leaves = pow10(o_.skynet_depth);
        const std::uint64_t tasks = skynet_spawns(o_.skynet_depth), expected = leaves * (leaves - 1) / 2;
        for (unsigned threads : ctx_.options().threads) {
            serial_row("skynet", threads, tasks, expected, [leaves] { return skynet_serial(0, leaves); });
            settee_rows("skynet", threads, tasks, expected,
                        [leaves](Executor& ex) { return skynet_settee(ex, 0, leaves); });
#ifdef SETTEE_BENCH_HAS_TBB
            tbb_row("skynet", threads, tasks, expected, [leaves] { return skynet_tbb(0, leaves); });
#endif
#ifdef SETTEE_BENCH_HAS_OMP
            omp_row("skynet", threads, tasks, expected, [leaves] { return skynet_omp(0, leaves); });
#endif
        }
    }

    void run_nqueens() {
        const Board root{o_.queens, 0, 0, 0, 0};
        const std::uint64_t tasks = nqueens_spawns(root), expected = kQueensSolutions[o_.queens];
        for (unsigned threads : ctx_.options().threads) {
            serial_row("nqueens", threads, tasks, expected, [root] { return nqueens_serial(root); });
            settee_rows("nqueens", threads, tasks, expected, [root](Executor& ex) { return nqueens_settee(ex, root); });
#ifdef SETTEE_BENCH_HAS_TBB
            tbb_row("nqueens", threads, tasks, expected, [root] { return nqueens_tbb(root); });
#endif
#ifdef SETTEE_BENCH_HAS_OMP
            omp_row("nqueens", threads, tasks, expected, [root] { return nqueens_omp(root); });
#endif
        }
    }

    void run_flat() {
        const std::size_t n = o_.flat_n;
        std::vector<std::uint8_t> flags(n);
        std::uint8_t* const f = flags.data();
        // The flag reset and the count are outside the timed region (measure's prepare/finish).
        const auto prepare = [&] { std::memset(f, 0, n); };
        const auto count = [&] {
            std::uint64_t c = 0;
            for (std::uint8_t x : flags) c += x;
            return c;
        };
        for (unsigned threads : ctx_.options().threads) {
            if (ctx_.wants("serial") && threads == *std::min_element(ctx_.options().threads.begin(),
                                                                     ctx_.options().threads.end())) {
                ctx_.progress("flat serial");
                Timing t = measure(ctx_.reps(), prepare, [&] {
                    for (std::size_t i = 0; i < n; ++i) FlatTask{f, i}();
                    keep(f[0]);
                }, count);
                ctx_.reporter().report(record("flat", "serial", "loop", 1, n, std::move(t)), n);
            }
            if (ctx_.wants("settee")) {
                for (const scheduler::Strategy s : ctx_.strategies()) {
                    if (ctx_.skip_serial_strategy(s, threads)) continue;
                    ctx_.progress("flat settee " + std::string(scheduler::to_string(s)) + " T=" +
                                  std::to_string(threads));
                    const auto exec = ctx_.make_executor(s, threads);
                    // One group per configuration: its frame storage is kept across waits, so
                    // after the warm-up a repetition allocates nothing (the group's design).
                    TaskGroup<FlatTask> group{*exec};
                    exec->reset_stats();
                    Timing t = measure(ctx_.reps(), prepare, [&] {
                        run_root(ctx_, *exec, [&] {
                            for (std::size_t i = 0; i < n; ++i) group.run(FlatTask{f, i});
                            group.wait();
                            return std::uint64_t{0};
                        });
                    }, count);
                    std::uint64_t steals = 0;
                    for (const auto& ws : exec->worker_stats()) steals += ws.steals;
                    Record r = record("flat", "settee", scheduler::to_string(s),
                                      s == scheduler::Strategy::serial ? 1 : threads, n, std::move(t));
                    r.extra["root"] = ctx_.options().root;
                    r.extra["steals_per_rep"] = steals / (r.timing.rep_ns.size() + 1);
                    ctx_.reporter().report(std::move(r), n);
                }
            }
#ifdef SETTEE_BENCH_HAS_TBB
            if (ctx_.wants("tbb")) {
                ctx_.progress("flat tbb T=" + std::to_string(threads));
                tbb::global_control cap{tbb::global_control::max_allowed_parallelism, threads};
                tbb::task_arena arena{static_cast<int>(threads)};
                Timing t = measure(ctx_.reps(), prepare, [&] {
                    arena.execute([&] {
                        tbb::task_group g;
                        for (std::size_t i = 0; i < n; ++i) g.run(FlatTask{f, i});
                        g.wait();
                    });
                }, count);
                Record r = record("flat", "tbb", "task_group", threads, n, std::move(t));
                r.extra["tbb_version"] = TBB_VERSION_STRING;
                ctx_.reporter().report(std::move(r), n);
            }
#endif
#ifdef SETTEE_BENCH_HAS_OMP
            if (ctx_.wants("omp")) {
                ctx_.progress("flat omp T=" + std::to_string(threads));
                omp_set_dynamic(0);
                Timing t = measure(ctx_.reps(), prepare, [&] {
                    omp_root(threads, [&] {
                        flat_omp(f, n);
                        return std::uint64_t{0};
                    });
                }, count);
                Record r = record("flat", "omp", "task", threads, n, std::move(t));
                r.extra["omp_impl"] = kOmpImpl;
                ctx_.reporter().report(std::move(r), n);
            }
#endif
        }
    }

    BenchContext& ctx_;
    const SpawnOptions& o_;
};

}  // namespace

void register_spawn(CLI::App& app, BenchContext& ctx) {
    auto opts = std::make_shared<SpawnOptions>();
    CLI::App* sub = app.add_subcommand("spawn", "Fork-join spawn cost: fib, skynet, flat, nqueens");
    sub->add_option("-w,--workload", opts->workloads, "Workloads, comma-separated: fib, skynet, flat, nqueens")
        ->delimiter(',')
        ->check(CLI::IsMember({"fib", "skynet", "flat", "nqueens"}))
        ->capture_default_str();
    sub->add_option("--fib-n", opts->fib_n, "n of fib(n); spawns = fib(n+1)-1")
        ->check(CLI::Range(2u, 45u))
        ->capture_default_str();
    sub->add_option("--skynet-depth", opts->skynet_depth, "Depth of the 10-way skynet tree (10^depth leaves)")
        ->check(CLI::Range(1u, 9u))
        ->capture_default_str();
    sub->add_option("--flat-n", opts->flat_n, "Number of flat empty tasks")
        ->check(CLI::Range(std::size_t{1}, std::size_t{1} << 32))
        ->capture_default_str();
    sub->add_option("--queens", opts->queens, "Board size of nqueens")
        ->check(CLI::Range(1u, 16u))
        ->capture_default_str();
    ctx.add_command(sub, [&ctx, opts] { SpawnBench{ctx, *opts}.run(); });
}

}  // namespace settee::bench
