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
// and everything spawned beneath it. The configurations of one workload and thread count run
// their repetitions round-robin (run_contenders), so outside load hits them alike.
//
// Every run (warm-up and timed) starts only once no thread of this process uses a CPU
// (settle_process). The peers' threads stay busy after their own run: libgomp's workers spin
// for GOMP_SPINCOUNT (300000 pauses, ~15 ms of CPU here) after a parallel region before they
// sleep. On two vCPUs that spinning thread took one CPU from whichever configuration ran next,
// and in the round-robin that is nearly always the first settee row, which follows omp (the
// last row): skynet on 2 threads measured 15.8 ns/task with ws-random and 11.3 with ws-locality
// with `-s ws-random,ws-locality`, and the loss moved to ws-locality with the order swapped;
// in the demo (fib(27), ~3 ms per run, all of it inside the spin) ws-random's 2-thread speedup
// was 0.96 against ws-locality's 1.93.
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <thread>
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

/// Builds, for each workload and thread count, the contenders of every selected runtime and
/// runs them together (run_contenders), so their ratios come from the same stretch of time.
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
    using Run = std::function<std::uint64_t()>;

    [[nodiscard]] unsigned min_threads() const {
        const auto& ts = ctx_.options().threads;
        return *std::min_element(ts.begin(), ts.end());
    }

    static Contender contender(const std::string& bench, const std::string& runtime, const std::string& strategy,
                               unsigned threads, std::uint64_t tasks, std::uint64_t expected) {
        Contender c;
        c.record.bench = bench;
        c.record.runtime = runtime;
        c.record.strategy = strategy;
        c.record.threads = threads;
        c.record.tasks = tasks;
        c.expected = expected;
        return c;
    }

    // The per-runtime contenders of one workload at one thread count. `settee` gets the executor
    // and returns the root's body; `tbb` and `omp` are the bodies run inside the arena / region.
    // `prepare`/`finish` (may be empty) bracket every repetition outside the timed region.
    struct Bodies {
        std::function<Run(scheduler::Executor&)> settee;
        Run serial, tbb, omp;
        std::string serial_name = "recursive";  ///< the serial row's strategy field
        std::function<void()> prepare;
        std::function<std::uint64_t()> finish;
    };

    void compare(const std::string& bench, unsigned threads, std::uint64_t tasks, std::uint64_t expected,
                 const Bodies& b) {
        std::vector<Contender> cs;
        const auto add = [&](Contender c) {
            // Untimed, before every run: the buffers first, then wait for the previous
            // configuration's threads to go idle (file header).
            c.prepare = [prepare = b.prepare] {
                if (prepare) prepare();
                settle_process();
            };
            c.finish = b.finish;
            cs.push_back(std::move(c));
        };
        if (ctx_.wants("serial") && threads == min_threads()) {
            Contender c = contender(bench, "serial", b.serial_name, 1, tasks, expected);
            c.run = b.serial;
            add(std::move(c));
        }
        if (ctx_.wants("settee")) {
            for (const auto& cfg : ctx_.settee_configs()) {
                const scheduler::ExecutorKind s = cfg.kind;
                if (ctx_.skip_serial_kind(s, threads)) continue;
                std::shared_ptr<scheduler::Executor> exec = ctx_.make_executor(s, threads, cfg.asymmetric_fences);
                exec->reset_stats();
                Contender c = contender(bench, "settee", cfg.name, s == scheduler::ExecutorKind::serial ? 1 : threads,
                                        tasks, expected);
                c.run = [this, exec, body = b.settee(*exec)] { return run_root(ctx_, *exec, body); };
                // Scheduler counters over the runs (warm-up included), taken right around each
                // run so the pauses between repetitions do not count: steals, and how often the
                // background workers went to sleep during a run (slot 0 is the calling thread's).
                struct Counters {
                    std::uint64_t steals = 0, attempts = 0, parks = 0;
                };
                auto total = std::make_shared<Counters>(), mark = std::make_shared<Counters>();
                const auto read = [exec] {
                    Counters k;
                    const auto stats = exec->worker_stats();
                    for (std::size_t w = 0; w < stats.size(); ++w) {
                        k.steals += stats[w].steals;
                        k.attempts += stats[w].steal_attempts;
                        if (w == 0) continue;
                        k.parks += stats[w].parks;
                    }
                    return k;
                };
                c.before = [read, mark] { *mark = read(); };
                c.after = [read, mark, total] {
                    const Counters now = read();
                    total->steals += now.steals - mark->steals;
                    total->attempts += now.attempts - mark->attempts;
                    total->parks += now.parks - mark->parks;
                };
                c.annotate = [this, total, threads](Record& r) {
                    const double runs = static_cast<double>(r.timing.rep_ns.size() + 1);
                    const auto round1 = [](double v) { return std::round(v * 10) / 10; };
                    r.extra["root"] = ctx_.options().root;
                    r.extra["steals_per_rep"] = round1(static_cast<double>(total->steals) / runs);
                    r.extra["steal_attempts_per_rep"] = round1(static_cast<double>(total->attempts) / runs);
                    if (threads > 1) r.extra["worker_parks_per_rep"] = round1(static_cast<double>(total->parks) / runs);
                };
                add(std::move(c));
            }
        }
#ifdef SETTEE_BENCH_HAS_TBB
        if (ctx_.wants("tbb")) {
            auto env = std::make_shared<TbbEnv>(threads);
            Contender c = contender(bench, "tbb", "task_group", threads, tasks, expected);
            c.run = [env, body = b.tbb] {
                std::uint64_t r = 0;
                env->arena.execute([&] { r = body(); });
                return r;
            };
            c.record.extra["tbb_version"] = TBB_VERSION_STRING;
            add(std::move(c));
        }
#endif
#ifdef SETTEE_BENCH_HAS_OMP
        if (ctx_.wants("omp")) {
            omp_set_dynamic(0);  // num_threads(T) means T threads
            Contender c = contender(bench, "omp", "task", threads, tasks, expected);
            c.run = [threads, body = b.omp] { return omp_root(threads, body); };
            c.record.extra["omp_impl"] = kOmpImpl;
            add(std::move(c));
        }
#endif
        run_contenders(ctx_, cs);
    }

    void run_fib() {
        const unsigned n = o_.fib_n;
        Bodies b;
        b.serial = [n] { return fib_serial(n); };
        b.settee = [n](Executor& ex) -> Run { return [&ex, n] { return fib_settee(ex, n); }; };
#ifdef SETTEE_BENCH_HAS_TBB
        b.tbb = [n] { return fib_tbb(n); };
#endif
#ifdef SETTEE_BENCH_HAS_OMP
        b.omp = [n] { return fib_omp(n); };
#endif
        for (unsigned threads : ctx_.options().threads) compare("fib", threads, fib_value(n + 1) - 1, fib_value(n), b);
    }

    void run_skynet() {
        const std::uint64_t leaves = pow10(o_.skynet_depth);
        Bodies b;
        b.serial = [leaves] { return skynet_serial(0, leaves); };
        b.settee = [leaves](Executor& ex) -> Run { return [&ex, leaves] { return skynet_settee(ex, 0, leaves); }; };
#ifdef SETTEE_BENCH_HAS_TBB
        b.tbb = [leaves] { return skynet_tbb(0, leaves); };
#endif
#ifdef SETTEE_BENCH_HAS_OMP
        b.omp = [leaves] { return skynet_omp(0, leaves); };
#endif
        for (unsigned threads : ctx_.options().threads)
            compare("skynet", threads, skynet_spawns(o_.skynet_depth), leaves * (leaves - 1) / 2, b);
    }

    void run_nqueens() {
        const Board root{o_.queens, 0, 0, 0, 0};
        Bodies b;
        b.serial = [root] { return nqueens_serial(root); };
        b.settee = [root](Executor& ex) -> Run { return [&ex, root] { return nqueens_settee(ex, root); }; };
#ifdef SETTEE_BENCH_HAS_TBB
        b.tbb = [root] { return nqueens_tbb(root); };
#endif
#ifdef SETTEE_BENCH_HAS_OMP
        b.omp = [root] { return nqueens_omp(root); };
#endif
        const std::uint64_t tasks = nqueens_spawns(root);
        for (unsigned threads : ctx_.options().threads)
            compare("nqueens", threads, tasks, kQueensSolutions[o_.queens], b);
    }

    void run_flat() {
        const std::size_t n = o_.flat_n;
        auto flags = std::make_shared<std::vector<std::uint8_t>>(n);
        std::uint8_t* const f = flags->data();
        Bodies b;
        // The flag reset and the count are outside the timed region.
        b.prepare = [f, n] { std::memset(f, 0, n); };
        b.finish = [flags] {
            std::uint64_t c = 0;
            for (std::uint8_t x : *flags) c += x;
            return c;
        };
        b.serial_name = "loop";
        b.serial = [f, n] {
            for (std::size_t i = 0; i < n; ++i) FlatTask{f, i}();
            keep(f[0]);
            return std::uint64_t{0};
        };
        // One group per executor: its frame storage is kept across waits, so after the warm-up a
        // repetition allocates nothing (the group's design). The group lives in the closure.
        b.settee = [f, n](Executor& ex) -> Run {
            auto group = std::make_shared<TaskGroup<FlatTask>>(ex);
            return [group, f, n] {
                for (std::size_t i = 0; i < n; ++i) group->run(FlatTask{f, i});
                group->wait();
                return std::uint64_t{0};
            };
        };
#ifdef SETTEE_BENCH_HAS_TBB
        b.tbb = [f, n] {
            tbb::task_group g;
            for (std::size_t i = 0; i < n; ++i) g.run(FlatTask{f, i});
            g.wait();
            return std::uint64_t{0};
        };
#endif
#ifdef SETTEE_BENCH_HAS_OMP
        b.omp = [f, n] {
            flat_omp(f, n);
            return std::uint64_t{0};
        };
#endif
        for (unsigned threads : ctx_.options().threads) compare("flat", threads, n, n, b);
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
