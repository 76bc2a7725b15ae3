// tests/scheduler/test_support.hpp — configurations every concurrency test runs over.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "../build_flags.hpp"
#include "settee/scheduler/scheduler.hpp"

namespace settee::scheduler::test {

using ::settee::build_flags::kPerturb;  // tests/build_flags.hpp
using ::settee::build_flags::kTsan;

/// Sizes shrink under ThreadSanitizer (about 10x slower, and 32 threads on 2 cores) and in the
/// perturbation build (a yield or spin at a sync point hands the core to one of 32 spinning
/// threads: 10-20x slower; scripts/test runs that build three times with different seeds).
inline constexpr std::size_t scaled(std::size_t n) { return kTsan || kPerturb ? n / 8 + 1 : n; }

/// Worker counts: 1, 2, 4, 8 and an oversubscribed 32 (the machine has 2 cores; races show there).
inline const std::vector<unsigned>& thread_counts() {
    static const std::vector<unsigned> counts{1, 2, 4, 8, 32};
    return counts;
}

inline const std::vector<ExecutorKind>& all_executor_kinds() {
    static const std::vector<ExecutorKind> s{ExecutorKind::work_stealing, ExecutorKind::work_stealing_locality,
                                         ExecutorKind::central_queue, ExecutorKind::serial};
    return s;
}

/// Every (strategy, threads) pair; the serial executor only once.
struct Config {
    ExecutorKind kind;
    unsigned threads;
    [[nodiscard]] std::string label() const {
        return std::string(to_string(kind)) + " x" + std::to_string(threads);
    }
    [[nodiscard]] Options options() const {
        Options o;
        o.kind = kind;
        o.threads = threads;
        return o;
    }
};

inline std::vector<Config> all_configs() {
    std::vector<Config> out;
    for (ExecutorKind s : all_executor_kinds())
        for (unsigned t : thread_counts()) {
            if (s == ExecutorKind::serial && t != 1) continue;
            out.push_back({s, t});
        }
    return out;
}

/// A size multiplier for long runs: SETTEE_STRESS_SCALE=100 runs the same test 100x longer.
inline std::size_t stress_scale() {
    const char* v = std::getenv("SETTEE_STRESS_SCALE");
    return v != nullptr ? std::max<std::size_t>(1, std::strtoull(v, nullptr, 10)) : 1;
}

/// Runs `body` as a job on the pool (a root task forked and joined from this outside thread), so
/// what it spawns goes onto a worker's own deque.
template <class F>
void run_on_pool(Executor& exec, F&& body) {
    Task root{exec, [&] { body(); }};
    root.fork();
    root.join();
}

/// fib(n) by plain recursion: the reference for the fork-join fib tests.
inline std::uint64_t fib_serial(unsigned n) { return n < 2 ? n : fib_serial(n - 1) + fib_serial(n - 2); }

/// How many of the counters are not exactly 1 (every task ran exactly once: 0).
inline std::size_t count_bad(const std::vector<std::atomic<std::uint32_t>>& seen) {
    std::size_t bad = 0;
    for (const auto& s : seen) bad += s.load() != 1;
    return bad;
}

}  // namespace settee::scheduler::test
