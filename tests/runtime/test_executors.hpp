// tests/runtime/test_executors.hpp — the executor configurations every runtime test runs on.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "../build_flags.hpp"
#include "settee/scheduler/scheduler.hpp"

namespace settee::runtime::test {

/// The perturbation build and ThreadSanitizer (about 10x slower, 32 threads on 2 cores), and
/// for some tests AddressSanitizer: the expensive tests run on fewer executors there
/// (tests/build_flags.hpp).
using ::settee::build_flags::kAsan;
using ::settee::build_flags::kPerturb;
using ::settee::build_flags::kTsan;

struct ExecutorConfig {
    scheduler::ExecutorKind kind;
    unsigned threads;
    /// Off: Executor::suspend() helps (runs other jobs on the waiting thread) instead of
    /// switching fibers, a different path through nested runs and loops.
    bool fibers = true;

    [[nodiscard]] std::string describe() const {
        return std::string(scheduler::to_string(kind)) + "/" + std::to_string(threads) + (fibers ? "" : "/no-fibers");
    }
    [[nodiscard]] std::unique_ptr<scheduler::Executor> make() const {
        scheduler::Options o;
        o.kind = kind;
        o.threads = threads;
        o.fibers = fibers;
        return scheduler::make_executor(o);
    }
};

/// Every executor kind with 1, 2, 4, 8 and 32 threads (serial: once), plus a pool without
/// fibers. 32 oversubscribes the two-core machines on purpose.
inline std::vector<ExecutorConfig> all_executor_configs() {
    std::vector<ExecutorConfig> out;
    for (const auto s : {scheduler::ExecutorKind::work_stealing, scheduler::ExecutorKind::work_stealing_locality,
                         scheduler::ExecutorKind::central_queue})
        for (const unsigned t : {1u, 2u, 4u, 8u, 32u}) out.push_back({s, t});
    out.push_back({scheduler::ExecutorKind::serial, 1});
    out.push_back({scheduler::ExecutorKind::work_stealing, 4, false});
    return out;
}

/// A smaller set for the expensive tests: each executor kind once, plus the oversubscribed pool.
inline std::vector<ExecutorConfig> few_executor_configs() {
    return {{scheduler::ExecutorKind::work_stealing, 2},          {scheduler::ExecutorKind::work_stealing, 32},
            {scheduler::ExecutorKind::work_stealing_locality, 4}, {scheduler::ExecutorKind::central_queue, 4},
            {scheduler::ExecutorKind::serial, 1},                 {scheduler::ExecutorKind::work_stealing, 4, false}};
}

/// Busy work of about n additions, which the optimiser keeps (a task with some cost).
inline void spin(int n) {
    volatile int x = 0;
    for (int i = 0; i < n; ++i) x = x + i;
}

}  // namespace settee::runtime::test
