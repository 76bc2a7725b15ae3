// bench/bench_common.hpp — the harness every settee-bench subcommand shares.
//
// What a subcommand gets from here:
//   * BenchContext: the parsed common options (--threads, --reps, --strategy, --runtime, --root,
//     --table/--json) and the Reporter. main.cpp owns the one context of the process and passes
//     it by reference to each register_*() function; nothing here is a global.
//   * register_*(app, ctx): each subcommand adds its CLI11 subcommand and its own options, and
//     hands the context the function to run when that subcommand is selected (add_command).
//   * measure(): one untimed warm-up, then `reps` timed repetitions; every repetition's result
//     is kept so the Reporter can check each one, not just the last.
//   * Reporter: one JSON object per line on stdout (machine-readable first), or an aligned table
//     with "vs tbb" ratios and speedup lines when stdout is a terminal or --table is given.
//     report() compares every repetition's result with the serial value and aborts the process
//     with a loud message on a mismatch: a fast wrong answer must never become a number.
//
// Timings are only meaningful as ratios against peers measured in the same invocation (the
// machines are shared and noisy), which is why every subcommand runs settee, oneTBB, OpenMP and
// a serial baseline side by side.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#ifdef SETTEE_BENCH_HAS_TBB
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/task_arena.h>
#endif

#include "settee/scheduler/scheduler.hpp"

namespace settee::bench {

using Json = nlohmann::ordered_json;

/// Name of the OpenMP runtime the bench was linked with (set by bench/CMakeLists.txt), for the
/// `omp_impl` field of OpenMP rows.
#ifdef SETTEE_BENCH_OMP_IMPL
inline constexpr const char* kOmpImpl = SETTEE_BENCH_OMP_IMPL;
#else
inline constexpr const char* kOmpImpl = "none";
#endif

/// Keeps the compiler from discarding a value it can prove unused.
template <class T>
inline void keep(const T& value) noexcept {
    asm volatile("" : : "r,m"(value) : "memory");
}

/// How many timed repetitions to run: `count`, unless `budget_s` > 0 and the warm-up shows that
/// `count` repetitions would take longer than that; then as many as fit, at least one. The
/// `reps` field of the result line says how many ran. Converts from a plain count.
struct Reps {
    unsigned count = 7;
    double budget_s = 0;
    Reps(unsigned c, double budget = 0) : count(c), budget_s(budget) {}  // NOLINT: implicit on purpose
    [[nodiscard]] unsigned after_warmup(double warmup_ns) const noexcept {
        if (budget_s <= 0 || warmup_ns <= 0 || count <= 1) return count;
        const double fit = budget_s * 1e9 / warmup_ns;
        return fit >= count ? count : fit < 1 ? 1u : static_cast<unsigned>(fit);
    }
};

/// Wall time of each timed repetition and the result each repetition produced.
struct Timing {
    std::vector<double> rep_ns;
    std::vector<std::uint64_t> results;
};

/// Runs `run()` once as a warm-up (thread start, first-touch of memory, caches; not reported),
/// then reps.after_warmup(its time) times timed. `run` returns the workload's result (a value
/// or hash checked by the Reporter); the warm-up's result is checked too.
template <class Run>
Timing measure(Reps reps_wanted, Run&& run) {
    Timing t;
    const auto w0 = std::chrono::steady_clock::now();
    t.results.push_back(static_cast<std::uint64_t>(run()));
    const auto w1 = std::chrono::steady_clock::now();
    const unsigned reps = reps_wanted.after_warmup(std::chrono::duration<double, std::nano>(w1 - w0).count());
    t.rep_ns.reserve(reps);
    t.results.reserve(reps + 1);
    for (unsigned r = 0; r < reps; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        const auto result = static_cast<std::uint64_t>(run());
        const auto t1 = std::chrono::steady_clock::now();
        t.rep_ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
        t.results.push_back(result);
    }
    return t;
}

/// As above, but only `run()` is timed: `prepare()` runs before it (resetting buffers) and
/// `finish()` after it, returning the result (checking side effects the workload left).
template <class Prepare, class Run, class Finish>
Timing measure(Reps reps_wanted, Prepare&& prepare, Run&& run, Finish&& finish) {
    Timing t;
    prepare();
    const auto w0 = std::chrono::steady_clock::now();
    run();
    const auto w1 = std::chrono::steady_clock::now();
    t.results.push_back(static_cast<std::uint64_t>(finish()));
    const unsigned reps = reps_wanted.after_warmup(std::chrono::duration<double, std::nano>(w1 - w0).count());
    t.rep_ns.reserve(reps);
    t.results.reserve(reps + 1);
    for (unsigned r = 0; r < reps; ++r) {
        prepare();
        const auto t0 = std::chrono::steady_clock::now();
        run();
        const auto t1 = std::chrono::steady_clock::now();
        t.rep_ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
        t.results.push_back(static_cast<std::uint64_t>(finish()));
    }
    return t;
}

/// One result line. `tasks` divides each repetition's wall time; `extra` holds optional
/// key/values printed after the standard fields (shape, build_ns_per_task, omp_impl, ...).
struct Record {
    std::string bench;
    std::string runtime;   ///< settee, tbb, omp, serial
    std::string strategy;  ///< settee: the executor strategy; peers: the construct used
    unsigned threads = 1;
    std::uint64_t tasks = 0;
    Timing timing;
    Json extra = Json::object();
};

/// One configuration in a comparison (settee with one strategy, oneTBB, OpenMP, serial ...):
/// what to report and how to run one repetition. Resources it needs (an executor, an arena)
/// are owned by the closures (capture a shared_ptr), so they live as long as the Contender.
struct Contender {
    Record record;                          ///< bench, runtime, strategy, threads, tasks, extra
    std::uint64_t expected = 0;             ///< the serial value every repetition must produce
    std::function<void()> prepare;          ///< untimed, before each run; may be empty
    std::function<std::uint64_t()> run;     ///< timed; returns the result unless `finish` is set
    std::function<std::uint64_t()> finish;  ///< untimed, after each run: the result; may be empty
    std::function<void()> before, after;    ///< untimed, right around each run (counters); may be empty
    std::function<void(Record&)> annotate;  ///< after the last repetition: add extras; may be empty
};

class BenchContext;

/// Returns once the process's threads other than the caller have been idle for one 2 ms window
/// (the whole process used under 0.1 ms of CPU in it), or after 500 ms (a peer that never
/// rests, or a machine so loaded that the window never comes out clean). Untimed: call it
/// between repetitions (Contender::after) where a peer's threads keep spinning after their
/// run, as libgomp's do for GOMP_SPINCOUNT (about 15 ms of CPU here) after a parallel region;
/// on two vCPUs that spinning thread takes a CPU from whichever contender runs next.
void settle_process();

/// Warms every contender up once (in order), then runs their timed repetitions round-robin,
/// rotating the starting contender each round, so a burst of load from outside hits all of
/// them alike instead of one configuration's whole series (--sequential: each contender's
/// repetitions back to back instead). Reports every contender at the end, in order.
void run_contenders(BenchContext& ctx, std::vector<Contender>& contenders);

/// Prints results as JSON lines or, in table mode, collects them and prints a table at finish().
/// Owned by BenchContext; single-threaded (call it from the main thread between runs).
class Reporter {
public:
    /// Table mode if `table`, or if not `json` and stdout is a terminal.
    void set_mode(bool table, bool json);
    [[nodiscard]] bool table_mode() const noexcept { return table_; }

    /// Checks every repetition's result against `expected`; on a mismatch prints both to stderr
    /// and aborts. Then prints the record (JSON mode) or keeps it for the table.
    void report(Record record, std::uint64_t expected);

    /// A note for the human reader: stderr in JSON mode (stdout stays pure JSON lines), printed
    /// under the table in table mode.
    void note(std::string text);

    /// Prints the table (table mode). Called once by main after the subcommand ran.
    void finish();

    /// The JSON object report() prints for `record` (min/median/max per task from its timing).
    [[nodiscard]] static Json to_json(const Record& record);

private:
    bool table_ = false;
    std::vector<Json> rows_;
    std::vector<std::string> notes_;
};

#ifdef SETTEE_BENCH_HAS_TBB
/// oneTBB at T threads: an arena of T slots (one reserved for the calling thread) and a cap on
/// the process's TBB threads, alive for as long as the contender that owns it.
struct TbbEnv {
    explicit TbbEnv(unsigned threads)
        : cap(tbb::global_control::max_allowed_parallelism, threads), arena(static_cast<int>(threads)) {}
    tbb::global_control cap;
    tbb::task_arena arena;
};
#endif

/// The median of `v` (the mean of the two middle values for an even count); 0 when empty.
[[nodiscard]] double median_of(std::vector<double> v);

/// Options every subcommand understands (given before or after the subcommand name).
struct CommonOptions {
    std::vector<unsigned> threads;         ///< worker counts to run; default {1, all cores}
    unsigned reps = 7;                     ///< timed repetitions per configuration
    double budget_s = 10;                  ///< cap on one configuration's timed repetitions; 0: none
    std::vector<std::string> strategies;   ///< settee strategies; default all four
    std::vector<std::string> runtimes;     ///< settee, tbb, omp, serial; default all
    std::vector<std::string> fences{"sym"};  ///< work-stealing deque fences to run: sym, asym
    std::string root = "task";             ///< how the settee root runs: "task" or "direct"
    int spin_us = -1;                      ///< Options::spin_us of every settee executor; -1: its default
    bool sequential = false;               ///< run_contenders: no interleaving
    bool table = false;
    bool json = false;
};

/// The process's benchmark state, passed by reference to every register_*() function.
class BenchContext {
public:
    BenchContext();

    /// Adds the common options to `app` (main calls this once, before the register_*() calls).
    void add_common_options(CLI::App& app);

    /// Registers the function that runs `sub` when it is the selected subcommand.
    void add_command(CLI::App* sub, std::function<void()> run);

    /// After parsing: validates the common options and runs the selected subcommand(s).
    /// Returns the process exit code.
    int run_selected();

    [[nodiscard]] const CommonOptions& options() const noexcept { return options_; }

    /// --reps with the --budget cap: what to pass to measure().
    [[nodiscard]] Reps reps() const noexcept { return {options_.reps, options_.budget_s}; }
    [[nodiscard]] Reporter& reporter() noexcept { return reporter_; }

    /// Whether --runtime selected `runtime` (settee, tbb, omp, serial).
    [[nodiscard]] bool wants(std::string_view runtime) const;

    /// The settee strategies --strategy selected, parsed.
    [[nodiscard]] const std::vector<scheduler::ExecutorKind>& executor_kinds() const noexcept { return kinds_; }

    /// A settee executor for one configuration (`threads` counts the calling thread's slot).
    /// `asymmetric_fences`: Options::asymmetric_fences (work stealing only).
    [[nodiscard]] std::unique_ptr<scheduler::Executor> make_executor(scheduler::ExecutorKind kind, unsigned threads,
                                                                     bool asymmetric_fences = false) const;

    /// The settee configurations --strategy and --fences select: each strategy once, and the
    /// work-stealing ones once per --fences value. `name` is the row's strategy field: the
    /// strategy's name, with "/asym-fences" appended for asymmetric fences.
    struct SetteeConfig {
        scheduler::ExecutorKind kind;
        bool asymmetric_fences;
        std::string name;
    };
    [[nodiscard]] std::vector<SetteeConfig> settee_configs() const;

    /// Whether the serial strategy is worth running at `threads` (it ignores the count: only once,
    /// at the smallest requested count).
    [[nodiscard]] bool skip_serial_kind(scheduler::ExecutorKind s, unsigned threads) const;

    /// Whether --root direct was given (the settee root called on the main thread, no root task).
    [[nodiscard]] bool root_direct() const noexcept { return options_.root == "direct"; }

    /// Progress line on stderr in table mode (the table only appears at the end).
    void progress(std::string_view what) const;

private:
    CommonOptions options_;
    Reporter reporter_;
    std::vector<scheduler::ExecutorKind> kinds_;
    std::vector<std::pair<CLI::App*, std::function<void()>>> commands_;
};

/// Runs `f` (returning the workload result) as the root of a settee computation from the calling
/// (main, non-pool) thread. Default: wrapped in a Task that is forked and joined, so the root runs
/// as a job (on the thread that joins and helps, or on a worker) and every spawn inside it goes
/// through a worker deque. With --root direct, `f` is simply called on the main thread.
template <class F>
std::uint64_t run_root(const BenchContext& ctx, scheduler::Executor& exec, F&& f) {
    if (ctx.root_direct()) return static_cast<std::uint64_t>(f());
    std::uint64_t result = 0;
    scheduler::Task root{exec, [&] { result = static_cast<std::uint64_t>(f()); }};
    root.fork();
    root.join();
    return result;
}

// ---- subcommands: each file defines one; main.cpp calls them in this order ----
void register_spawn(CLI::App& app, BenchContext& ctx);  // bench/spawn_main.cpp
void register_deque(CLI::App& app, BenchContext& ctx);  // bench/deque_main.cpp
void register_cpus(CLI::App& app, BenchContext& ctx);   // bench/cpus_main.cpp
#ifdef SETTEE_BENCH_HAS_GRAPH
void register_graph(CLI::App& app, BenchContext& ctx);  // bench/graph_main.cpp
#endif
#ifdef SETTEE_BENCH_HAS_FIBER
void register_fiber(CLI::App& app, BenchContext& ctx);  // bench/fiber_main.cpp
#endif

}  // namespace settee::bench
