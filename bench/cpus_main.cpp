// bench/cpus_main.cpp — `settee-bench cpus`: the same single-threaded loops pinned to each CPU
// of the process in turn, then on all of them at once.
//
//   settee-bench cpus [--kib 32] [--ms 20]
//
// Why. Every parallel benchmark here assumes that its workers run at the same speed. On the
// 2-vCPU development VM that does not always hold: on 2026-12-18 one vCPU ran a streaming loop
// 2.5 times slower than the other for minutes at a time, then both were equal again, and later
// the other one was the slow one, while a register-only loop ran at the same speed on both (a
// busy sibling hyperthread on the host would do that; a guess, the guest cannot see the host).
// A 2-thread row measured in such a period says nothing about the runtime: a balanced static
// plan is then as slow as its slower half.
// Run this before and after a benchmark whose thread scaling matters, and compare.
//
// Rows (runtime `machine`, one per CPU and loop; `tasks` = elements or steps per repetition, so
// `*_ns_per_task` is ns per element or per step):
//   stream/cpuK       a[i] = a[i] * c + b[i] over two arrays of --kib KiB each (L1/L2 resident:
//                     throughput-bound, no memory bandwidth involved)
//   chain/cpuK        x = x * c + d, one dependent chain (latency-bound, registers only)
//   stream/all/cpuK   the stream loop on every CPU at once, each thread pinned; the row of CPU K
// Extras: `vs_fastest`, this row's median over the fastest CPU's median for the same loop and
// mode. The result is a checksum of the arrays (the same on every CPU: checked per repetition).
#include "bench_common.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#endif

namespace settee::bench {
namespace {

struct CpusOptions {
    unsigned kib = 32;
    unsigned ms = 20;
};

/// The CPUs this process may run on.
std::vector<int> allowed_cpus() {
    std::vector<int> cpus;
#if defined(__linux__)
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) == 0)
        for (int c = 0; c < CPU_SETSIZE; ++c)
            if (CPU_ISSET(c, &set)) cpus.push_back(c);
#endif
    return cpus;
}

/// Pins the calling thread to `cpu`; throws when the system refuses.
void pin_to(int cpu) {
#if defined(__linux__)
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (pthread_setaffinity_np(pthread_self(), sizeof set, &set) != 0)
        throw std::runtime_error("settee-bench cpus: cannot pin a thread to CPU " + std::to_string(cpu));
#else
    (void)cpu;
    throw std::runtime_error("settee-bench cpus: pinning threads is only implemented on Linux");
#endif
}

std::uint64_t checksum(const std::vector<double>& a) {
    std::uint64_t h = 1469598103934665603ull;
    for (const double v : a) {
        std::uint64_t bits;
        std::memcpy(&bits, &v, sizeof bits);
        h = (h ^ bits) * 1099511628211ull;
    }
    return h;
}

/// `passes` sweeps of a[i] = a[i] * c + b[i], from a fixed start; returns the checksum.
std::uint64_t stream(std::vector<double>& a, const std::vector<double>& b, unsigned passes) {
    std::fill(a.begin(), a.end(), 1.0);
    for (unsigned p = 0; p < passes; ++p) {
        for (std::size_t i = 0; i < a.size(); ++i) a[i] = a[i] * 0.999 + b[i];
        keep(a[p % a.size()]);
    }
    return checksum(a);
}

/// `steps` steps of one dependent multiply-add chain.
std::uint64_t chain(std::uint64_t steps) {
    double x = 1.0;
    for (std::uint64_t i = 0; i < steps; ++i) {
        x = x * 1.0000001 + 1e-9;
        keep(x);
    }
    std::uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    return bits;
}

/// Runs `fn` on a new thread pinned to `cpu` and waits for it; rethrows what it threw.
template <class F>
auto on_cpu(int cpu, F&& fn) {
    decltype(fn()) out{};
    std::exception_ptr error;
    std::thread t([&] {
        try {
            pin_to(cpu);
            out = fn();
        } catch (...) {
            error = std::current_exception();
        }
    });
    t.join();
    if (error) std::rethrow_exception(error);
    return out;
}

class CpusBench {
public:
    CpusBench(BenchContext& ctx, const CpusOptions& o) : ctx_(ctx), o_(o) {}

    void run() {
        const std::vector<int> cpus = allowed_cpus();
        if (cpus.empty()) throw std::runtime_error("settee-bench cpus: cannot read this process's CPU set");
        const std::size_t n = std::max<std::size_t>(1, std::size_t{o_.kib} * 1024 / sizeof(double));
        const std::vector<double> b = [n] {
            std::vector<double> v(n);
            for (std::size_t i = 0; i < n; ++i) v[i] = 1e-3 * static_cast<double>(i % 7);
            return v;
        }();
        // Sizes from a calibration on the calling thread: about --ms per repetition.
        const unsigned passes = calibrate_passes(n, b);
        const std::uint64_t steps = calibrate_steps();
        std::vector<double> scratch(n);
        const std::uint64_t stream_expected = stream(scratch, b, passes);
        const std::uint64_t chain_expected = chain(steps);

        std::vector<Record> rows;
        std::vector<std::uint64_t> expected;
        for (const int cpu : cpus) {
            rows.push_back(record("stream/cpu" + std::to_string(cpu), n * passes));
            rows.back().timing = on_cpu(cpu, [&] {
                std::vector<double> a(n);
                return measure(Reps(ctx_.options().reps), [&] { return stream(a, b, passes); });
            });
            expected.push_back(stream_expected);
            rows.push_back(record("chain/cpu" + std::to_string(cpu), steps));
            rows.back().timing =
                on_cpu(cpu, [&] { return measure(Reps(ctx_.options().reps), [&] { return chain(steps); }); });
            expected.push_back(chain_expected);
        }
        if (cpus.size() > 1) all_at_once(cpus, n, b, passes, stream_expected, rows, expected);

        annotate_vs_fastest(rows);
        for (std::size_t k = 0; k < rows.size(); ++k) ctx_.reporter().report(std::move(rows[k]), expected[k]);
    }

private:
    [[nodiscard]] Record record(const std::string& strategy, std::uint64_t tasks) const {
        Record r;
        r.bench = "cpus";
        r.runtime = "machine";
        r.strategy = strategy;
        r.threads = 1;
        r.tasks = tasks;
        r.extra["kib"] = o_.kib;
        return r;
    }

    [[nodiscard]] unsigned calibrate_passes(std::size_t n, const std::vector<double>& b) const {
        std::vector<double> a(n);
        const auto t0 = std::chrono::steady_clock::now();
        stream(a, b, 64);
        const double ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
        const double per_pass = std::max(1.0, ns / 64);
        return static_cast<unsigned>(std::clamp(o_.ms * 1e6 / per_pass, 1.0, 1e8));
    }
    [[nodiscard]] std::uint64_t calibrate_steps() const {
        const auto t0 = std::chrono::steady_clock::now();
        chain(1u << 20);
        const double ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
        return static_cast<std::uint64_t>(std::clamp(o_.ms * 1e6 / std::max(1e-3, ns / (1u << 20)), 1.0, 1e12));
    }

    /// One pinned thread per CPU, each timing its own stream repetitions, started together.
    void all_at_once(const std::vector<int>& cpus, std::size_t n, const std::vector<double>& b, unsigned passes,
                     std::uint64_t stream_expected, std::vector<Record>& rows, std::vector<std::uint64_t>& expected) {
        std::vector<Timing> timings(cpus.size());
        std::vector<std::exception_ptr> errors(cpus.size());
        std::atomic<unsigned> ready{0};
        std::vector<std::thread> threads;
        for (std::size_t k = 0; k < cpus.size(); ++k)
            threads.emplace_back([&, k] {
                try {
                    pin_to(cpus[k]);
                    std::vector<double> a(n);
                    // Relaxed is enough: the counter only lines the starts up, it publishes nothing.
                    ready.fetch_add(1, std::memory_order_relaxed);
                    while (ready.load(std::memory_order_relaxed) < cpus.size()) std::this_thread::yield();
                    timings[k] = measure(Reps(ctx_.options().reps), [&] { return stream(a, b, passes); });
                } catch (...) {
                    errors[k] = std::current_exception();
                    ready.fetch_add(1, std::memory_order_relaxed);
                }
            });
        for (std::thread& t : threads) t.join();
        for (const std::exception_ptr& e : errors)
            if (e) std::rethrow_exception(e);
        for (std::size_t k = 0; k < cpus.size(); ++k) {
            rows.push_back(record("stream/all/cpu" + std::to_string(cpus[k]), n * passes));
            rows.back().threads = static_cast<unsigned>(cpus.size());
            rows.back().timing = std::move(timings[k]);
            expected.push_back(stream_expected);
        }
    }

    /// vs_fastest per loop and mode (the strategy without its "cpuK" suffix).
    static void annotate_vs_fastest(std::vector<Record>& rows) {
        const auto group = [](const Record& r) { return r.strategy.substr(0, r.strategy.rfind('/')); };
        for (Record& r : rows) {
            double best = 0;
            for (const Record& o : rows)
                if (group(o) == group(r)) {
                    const double m = median_of(o.timing.rep_ns);
                    if (best == 0 || m < best) best = m;
                }
            if (best > 0) r.extra["vs_fastest"] = std::round(median_of(r.timing.rep_ns) / best * 100) / 100;
        }
    }

    BenchContext& ctx_;
    CpusOptions o_;
};

}  // namespace

void register_cpus(CLI::App& app, BenchContext& ctx) {
    auto opts = std::make_shared<CpusOptions>();
    CLI::App* sub = app.add_subcommand(
        "cpus", "The same single-threaded loops pinned to each CPU in turn and on all at once (are the CPUs equal?)");
    sub->add_option("--kib", opts->kib, "Size of each of the stream loop's two arrays, KiB")
        ->check(CLI::Range(1u, 1u << 20))
        ->capture_default_str();
    sub->add_option("--ms", opts->ms, "Length of one repetition, milliseconds")
        ->check(CLI::Range(1u, 10000u))
        ->capture_default_str();
    ctx.add_command(sub, [&ctx, opts] { CpusBench{ctx, *opts}.run(); });
}

}  // namespace settee::bench
