// bench/bench_common.cpp — Reporter (JSON lines / table) and BenchContext (common options).
#include "bench_common.hpp"

#if defined(__unix__)
#include <sched.h>
#include <time.h>
#endif

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <tuple>

#ifdef _WIN32
#include <io.h>
#define SETTEE_BENCH_ISATTY(fd) _isatty(fd)
#else
#include <unistd.h>
#define SETTEE_BENCH_ISATTY(fd) isatty(fd)
#endif

namespace settee::bench {
double median_of(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

namespace {

double round3(double v) { return std::round(v * 1000.0) / 1000.0; }

struct Stats {
    double min = 0, median = 0, max = 0;
};

Stats per_task_stats(const Timing& t, std::uint64_t tasks) {
    std::vector<double> v = t.rep_ns;
    if (v.empty()) return {};
    const double div = tasks == 0 ? 1.0 : static_cast<double>(tasks);
    for (double& x : v) x /= div;
    std::sort(v.begin(), v.end());
    return {v.front(), median_of(v), v.back()};
}

std::string fmt(double v) {
    char buf[32];
    if (v >= 1000.0)
        std::snprintf(buf, sizeof buf, "%.0f", v);
    else if (v >= 10.0)
        std::snprintf(buf, sizeof buf, "%.1f", v);
    else
        std::snprintf(buf, sizeof buf, "%.2f", v);
    return buf;
}

std::string value_text(const Json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

// Rows compare (ratios, speedups) only with rows of the same workload instance: same bench,
// same shape (graph subcommand) and same task count.
using InstanceKey = std::tuple<std::string, std::string, std::uint64_t>;

InstanceKey instance_of(const Json& row) {
    std::string shape = row.contains("shape") ? value_text(row["shape"]) : std::string{};
    return {row["bench"].get<std::string>(), shape, row["tasks"].get<std::uint64_t>()};
}

/// The process's scheduling policy: "fifo" or "rr" under a real-time policy (chrt -f / -r: other
/// processes of the machine then cannot preempt the benchmark's threads), else "normal". Every
/// row says it, as the ratios between thread counts depend on it on a shared machine.
std::string scheduling_policy() {
#if defined(__linux__)
    // chrt -R adds SCHED_RESET_ON_FORK to the policy sched_getscheduler returns.
    switch (sched_getscheduler(0) & ~SCHED_RESET_ON_FORK) {
        case SCHED_FIFO: return "fifo";
        case SCHED_RR: return "rr";
        default: return "normal";
    }
#else
    return "normal";
#endif
}

const std::set<std::string>& standard_fields() {
    static const std::set<std::string> s{"bench", "runtime", "strategy", "threads", "tasks", "reps",
                                         "min_ns_per_task", "median_ns_per_task", "max_ns_per_task",
                                         "result", "shape", "sched"};
    return s;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Reporter

void Reporter::set_mode(bool table, bool json) {
    table_ = table || (!json && SETTEE_BENCH_ISATTY(1));
}

Json Reporter::to_json(const Record& r) {
    const Stats s = per_task_stats(r.timing, r.tasks);
    Json j;
    j["bench"] = r.bench;
    j["runtime"] = r.runtime;
    j["strategy"] = r.strategy;
    j["threads"] = r.threads;
    j["tasks"] = r.tasks;
    j["reps"] = r.timing.rep_ns.size();
    j["min_ns_per_task"] = round3(s.min);
    j["median_ns_per_task"] = round3(s.median);
    j["max_ns_per_task"] = round3(s.max);
    j["result"] = r.timing.results.empty() ? 0 : r.timing.results.back();
    j["sched"] = scheduling_policy();
    for (const auto& [key, value] : r.extra.items()) j[key] = value;
    return j;
}

void Reporter::report(Record record, std::uint64_t expected) {
    for (std::size_t i = 0; i < record.timing.results.size(); ++i) {
        if (record.timing.results[i] == expected) continue;
        std::fflush(stdout);
        std::cerr << "\nsettee-bench: WRONG RESULT — bench=" << record.bench
                  << " runtime=" << record.runtime << " strategy=" << record.strategy
                  << " threads=" << record.threads << " repetition=" << i
                  << (i == 0 ? " (warm-up)" : "") << ": got " << record.timing.results[i]
                  << ", the serial value is " << expected << ". Aborting." << std::endl;
        std::abort();
    }
    Json j = to_json(record);
    if (table_) {
        rows_.push_back(std::move(j));
    } else {
        std::cout << j.dump() << '\n' << std::flush;
    }
}

void Reporter::note(std::string text) {
    if (table_)
        notes_.push_back(std::move(text));
    else
        std::cerr << "note: " << text << '\n';
}

void Reporter::finish() {
    if (!table_) return;
    if (SETTEE_BENCH_ISATTY(2)) std::cerr << "\r\033[K" << std::flush;  // erase the progress line
    if (rows_.empty() && notes_.empty()) return;

    // Reference (oneTBB) median per instance and thread count, for the "vs tbb" column. If
    // several tbb rows match (several constructs), the first reported is the reference.
    std::map<std::pair<InstanceKey, unsigned>, double> tbb;
    for (const Json& r : rows_)
        if (r["runtime"] == "tbb")
            tbb.emplace(std::pair{instance_of(r), r["threads"].get<unsigned>()},
                        r["median_ns_per_task"].get<double>());

    const std::vector<std::string> head{"bench", "shape", "runtime", "strategy", "thr", "tasks",
                                        "median ns", "min ns", "max ns", "vs tbb", "result", "extra"};
    std::vector<std::vector<std::string>> cells;
    bool any_shape = false, any_extra = false;
    for (const Json& r : rows_) {
        std::string extra;
        for (const auto& [key, value] : r.items()) {
            if (standard_fields().count(key)) continue;
            if (!extra.empty()) extra += ' ';
            extra += key + '=' + value_text(value);
        }
        std::string ratio = "";
        const auto it = tbb.find({instance_of(r), r["threads"].get<unsigned>()});
        if (it != tbb.end() && it->second > 0 && r["runtime"] != "tbb")
            ratio = fmt(r["median_ns_per_task"].get<double>() / it->second);
        const std::string shape = std::get<1>(instance_of(r));
        any_shape |= !shape.empty();
        any_extra |= !extra.empty();
        cells.push_back({r["bench"].get<std::string>(), shape, r["runtime"].get<std::string>(),
                         r["strategy"].get<std::string>(), std::to_string(r["threads"].get<unsigned>()),
                         std::to_string(r["tasks"].get<std::uint64_t>()),
                         fmt(r["median_ns_per_task"].get<double>()), fmt(r["min_ns_per_task"].get<double>()),
                         fmt(r["max_ns_per_task"].get<double>()), ratio, value_text(r["result"]), extra});
    }
    std::vector<bool> show(head.size(), true);
    show[1] = any_shape;
    show[9] = !tbb.empty();
    show[11] = any_extra;
    std::vector<std::size_t> width(head.size());
    for (std::size_t c = 0; c < head.size(); ++c) {
        width[c] = head[c].size();
        for (const auto& row : cells) width[c] = std::max(width[c], row[c].size());
    }
    // Text columns left-aligned, numbers right-aligned.
    const auto numeric = [](std::size_t c) { return c >= 4 && c <= 9; };
    const auto print_row = [&](const std::vector<std::string>& row) {
        std::string line;
        for (std::size_t c = 0; c < row.size(); ++c) {
            if (!show[c]) continue;
            const std::string pad(width[c] - row[c].size(), ' ');
            line += numeric(c) ? pad + row[c] : row[c] + pad;
            line += "  ";
        }
        while (!line.empty() && line.back() == ' ') line.pop_back();
        std::cout << line << '\n';
    };
    std::cout << "ns per task (wall time of one repetition / tasks)"
              << (tbb.empty() ? "" : "; vs tbb = median / oneTBB median, same bench and threads") << '\n';
    print_row(head);
    std::string rule;
    for (std::size_t c = 0; c < head.size(); ++c)
        if (show[c]) rule += std::string(width[c], '-') + "  ";
    while (!rule.empty() && rule.back() == ' ') rule.pop_back();
    std::cout << rule << '\n';
    for (const auto& row : cells) print_row(row);

    // Speedup of each configuration measured with 1 thread and with more.
    std::map<std::tuple<InstanceKey, std::string, std::string>, std::map<unsigned, double>> by_threads;
    for (const Json& r : rows_)
        by_threads[{instance_of(r), r["runtime"].get<std::string>(), r["strategy"].get<std::string>()}]
                  [r["threads"].get<unsigned>()] = r["median_ns_per_task"].get<double>();
    bool header = false;
    for (const auto& [key, medians] : by_threads) {
        const auto one = medians.find(1);
        if (one == medians.end() || medians.size() < 2) continue;
        if (!header) {
            std::cout << "\nspeedup (median with 1 thread / median with T threads):\n";
            header = true;
        }
        const auto& [inst, runtime, strategy] = key;
        std::string line = "  " + std::get<0>(inst);
        if (!std::get<1>(inst).empty()) line += "/" + std::get<1>(inst);
        line += " " + runtime + " " + strategy + ":";
        for (const auto& [threads, median] : medians)
            if (threads != 1 && median > 0) line += " " + std::to_string(threads) + " vs 1 = " + fmt(one->second / median);
        std::cout << line << '\n';
    }
    if (!notes_.empty()) std::cout << '\n';
    for (const auto& n : notes_) std::cout << "note: " << n << '\n';
    std::cout << std::flush;
}

// ---------------------------------------------------------------------------------------------
// Contenders

namespace {
double run_once(Contender& c) {
    if (c.prepare) c.prepare();
    if (c.before) c.before();
    const auto t0 = std::chrono::steady_clock::now();
    std::uint64_t result = c.run();
    const auto t1 = std::chrono::steady_clock::now();
    if (c.after) c.after();
    if (c.finish) result = c.finish();
    c.record.timing.results.push_back(result);
    return std::chrono::duration<double, std::nano>(t1 - t0).count();
}

std::string label(const Record& r) {
    return r.bench + " " + r.runtime + " " + r.strategy + " T=" + std::to_string(r.threads);
}
}  // namespace

void settle_process() {
#if defined(__unix__)
    const auto process_cpu_ns = [] {
        timespec ts{};
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
        return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
    };
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::milliseconds(500);
    for (;;) {
        const std::int64_t before = process_cpu_ns();
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        if (process_cpu_ns() - before < 100000 || std::chrono::steady_clock::now() > give_up) return;
    }
#else
    std::this_thread::sleep_for(std::chrono::milliseconds(30));  // no process CPU clock: outlast the spin
#endif
}

void run_contenders(BenchContext& ctx, std::vector<Contender>& contenders) {
    std::vector<unsigned> reps(contenders.size());
    unsigned rounds = 0;
    for (std::size_t i = 0; i < contenders.size(); ++i) {
        Contender& c = contenders[i];
        ctx.progress(label(c.record) + " (warm-up)");
        c.record.timing = {};
        reps[i] = ctx.reps().after_warmup(run_once(c));
        rounds = std::max(rounds, reps[i]);
    }
    const auto rep = [&](std::size_t i) { contenders[i].record.timing.rep_ns.push_back(run_once(contenders[i])); };
    const std::size_t n = contenders.size();
    if (ctx.options().sequential) {
        for (std::size_t i = 0; i < n; ++i) {
            ctx.progress(label(contenders[i].record));
            for (unsigned r = 0; r < reps[i]; ++r) rep(i);
        }
    } else {
        for (unsigned round = 0; round < rounds; ++round) {
            if (n != 0) ctx.progress(contenders[0].record.bench + " round " + std::to_string(round + 1) + "/" +
                                     std::to_string(rounds));
            for (std::size_t k = 0; k < n; ++k) {
                const std::size_t i = (k + round) % n;
                if (round < reps[i]) rep(i);
            }
        }
    }
    for (Contender& c : contenders) {
        if (c.annotate) c.annotate(c.record);
        ctx.reporter().report(std::move(c.record), c.expected);
    }
}

// ---------------------------------------------------------------------------------------------
// BenchContext

BenchContext::BenchContext() {
    const unsigned n = scheduler::default_thread_count();
    options_.threads = n > 1 ? std::vector<unsigned>{1, n} : std::vector<unsigned>{1};
    options_.strategies = {"ws", "ws-locality", "central", "serial"};
    options_.runtimes = {"settee", "tbb", "omp", "serial"};
}

void BenchContext::add_common_options(CLI::App& app) {
    app.add_option("-t,--threads", options_.threads,
                   "Thread counts to run, comma-separated; each counts the calling thread")
        ->delimiter(',')
        ->capture_default_str();
    app.add_option("-r,--reps", options_.reps, "Timed repetitions per configuration (after one warm-up)")
        ->check(CLI::Range(1u, 100000u))
        ->capture_default_str();
    app.add_option("--budget", options_.budget_s,
                   "Seconds one configuration's timed repetitions may take: when the warm-up shows that "
                   "--reps would take longer, fewer run (at least one; the reps field says how many). 0: no cap")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    app.add_option("-s,--strategy", options_.strategies,
                   "settee strategies, comma-separated: ws, ws-locality, central, serial")
        ->delimiter(',')
        ->capture_default_str();
    app.add_option("--runtime", options_.runtimes, "Runtimes to run, comma-separated: settee, tbb, omp, serial")
        ->delimiter(',')
        ->check(CLI::IsMember({"settee", "tbb", "omp", "serial"}))
        ->capture_default_str();
    app.add_option("--fences", options_.fences,
                   "Work-stealing deque fences, comma-separated: sym (the default executor: a fence in every "
                   "pop and steal) and/or asym (fence-free pops, a process-wide barrier per steal)")
        ->delimiter(',')
        ->check(CLI::IsMember({"asym", "sym"}))
        ->capture_default_str();
    app.add_option("--spin-us", options_.spin_us,
                   "How long an idle settee worker spins before it sleeps, in microseconds "
                   "(Options::spin_us; default: the executor's)")
        ->check(CLI::Range(0, 1000000));
    app.add_option("--root", options_.root,
                   "How the settee root runs: task (forked and joined from the main thread) or direct "
                   "(called on the main thread)")
        ->check(CLI::IsMember({"task", "direct"}))
        ->capture_default_str();
    app.add_flag("--sequential", options_.sequential,
                 "Run each configuration's repetitions back to back (default: round-robin across the "
                 "configurations being compared, so outside load hits them alike)");
    app.add_flag("--table", options_.table, "Print an aligned table (default when stdout is a terminal)");
    app.add_flag("--json", options_.json, "Print JSON lines even on a terminal");
    // Common options may also follow the subcommand name.
    app.fallthrough();
}

void BenchContext::add_command(CLI::App* sub, std::function<void()> run) {
    commands_.emplace_back(sub, std::move(run));
}

int BenchContext::run_selected() {
    for (unsigned t : options_.threads)
        if (t == 0) {
            std::cerr << "settee-bench: --threads values must be at least 1\n";
            return 2;
        }
    kinds_.clear();
    try {
        for (const auto& s : options_.strategies) kinds_.push_back(scheduler::parse_executor_kind(s));
    } catch (const std::invalid_argument& e) {
        std::cerr << "settee-bench: " << e.what() << '\n';
        return 2;
    }
    reporter_.set_mode(options_.table, options_.json);
    bool ran = false;
    for (auto& [sub, run] : commands_) {
        if (!sub->parsed()) continue;
        run();
        ran = true;
    }
    reporter_.finish();
    return ran ? 0 : 1;
}

bool BenchContext::wants(std::string_view runtime) const {
    return std::find(options_.runtimes.begin(), options_.runtimes.end(), runtime) != options_.runtimes.end();
}

std::unique_ptr<scheduler::Executor> BenchContext::make_executor(scheduler::ExecutorKind kind, unsigned threads,
                                                                 bool asymmetric_fences) const {
    scheduler::Options o;
    o.kind = kind;
    o.threads = threads;
    o.asymmetric_fences = asymmetric_fences;
    if (options_.spin_us >= 0) o.spin_us = static_cast<unsigned>(options_.spin_us);
    return scheduler::make_executor(o);
}

std::vector<BenchContext::SetteeConfig> BenchContext::settee_configs() const {
    std::vector<SetteeConfig> out;
    for (const scheduler::ExecutorKind s : kinds_) {
        const bool stealing =
            s == scheduler::ExecutorKind::work_stealing || s == scheduler::ExecutorKind::work_stealing_locality;
        if (!stealing) {
            out.push_back({s, false, scheduler::to_string(s)});
            continue;
        }
        for (const std::string& f : options_.fences)
            out.push_back({s, f == "asym", std::string(scheduler::to_string(s)) + (f == "asym" ? "/asym-fences" : "")});
    }
    return out;
}

bool BenchContext::skip_serial_kind(scheduler::ExecutorKind s, unsigned threads) const {
    if (s != scheduler::ExecutorKind::serial) return false;
    return threads != *std::min_element(options_.threads.begin(), options_.threads.end());
}

void BenchContext::progress(std::string_view what) const {
    // Only for a human watching a terminal: "\r" + erase-line keeps it to one line.
    if (reporter_.table_mode() && SETTEE_BENCH_ISATTY(2)) std::cerr << "\r\033[K  running " << what << "..." << std::flush;
}

}  // namespace settee::bench
