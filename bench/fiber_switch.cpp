// bench/fiber_switch.cpp — cost of one FiberContext::switch_to between a thread and a fiber.
//
// Not a program and no header: a driver declares and calls
//
//     double settee_bench_fiber_switch_ns(std::size_t switches);
//     double settee_bench_fiber_switch_hook_ns(std::size_t switches);
//
// Each adopts the calling thread, creates one fiber and bounces between the two: `switches`
// one-way switches per run (rounded up to whole round trips, at least one), timed with
// steady_clock after 1000 untimed round trips that fault the stack in. It returns nanoseconds per
// one-way switch, the median of 5 runs. The _hook variant passes a hook on every switch that
// does what the pool's hooks do, a release store publishing the context just saved, so the
// difference between the two is the hook's cost. Call from a thread that is not running on a
// fiber; the thread context is destroyed again before returning. Links against the scheduler's
// fiber backend (fiber_context_boost.cpp or fiber_context_win32.cpp).
#include "fiber_context.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>

double settee_bench_fiber_switch_ns(std::size_t switches);
double settee_bench_fiber_switch_hook_ns(std::size_t switches);

namespace {

using settee::scheduler::detail::FiberContext;

constexpr std::size_t kWarmupRoundTrips = 1000;
constexpr int kRuns = 5;

struct Bouncer {
    FiberContext* thread = nullptr;
    FiberContext* fiber = nullptr;
    std::size_t round_trips = 0;
    FiberContext::Hook hook = nullptr;
    std::atomic<FiberContext*> published{nullptr};
};

void publish(void* p) {
    auto* b = static_cast<Bouncer*>(p);
    // release: the store a pool's hook makes to hand the saved context to its resumer; nothing
    // here acquires it, it is only paid for.
    b->published.store(b->thread, std::memory_order_release);
}

void bouncer_entry(void* p) {
    auto& b = *static_cast<Bouncer*>(p);
    for (std::size_t i = 0; i < b.round_trips; ++i) {
        FiberContext::switch_to(b.fiber, b.thread, b.hook, &b);
    }
    FiberContext::final_switch(b.fiber, b.thread);
}

double run_once(std::size_t switches, bool with_hook) {
    const std::size_t timed = std::max<std::size_t>(1, (switches + 1) / 2);
    Bouncer b;
    b.round_trips = kWarmupRoundTrips + timed;
    b.hook = with_hook ? &publish : nullptr;
    b.thread = FiberContext::adopt_current_thread();
    b.fiber = FiberContext::create(64 * 1024, &bouncer_entry, &b);
    for (std::size_t i = 0; i < kWarmupRoundTrips; ++i) {
        FiberContext::switch_to(b.thread, b.fiber, b.hook, &b);
    }
    const auto start = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < timed; ++i) {
        FiberContext::switch_to(b.thread, b.fiber, b.hook, &b);
    }
    const auto stop = std::chrono::steady_clock::now();
    FiberContext::switch_to(b.thread, b.fiber);  // the fiber leaves its loop and finishes
    FiberContext::destroy(b.fiber);
    FiberContext::destroy(b.thread);
    const double ns = std::chrono::duration<double, std::nano>(stop - start).count();
    return ns / static_cast<double>(2 * timed);
}

double median_of_runs(std::size_t switches, bool with_hook) {
    std::array<double, kRuns> runs{};
    for (double& r : runs) {
        r = run_once(switches, with_hook);
    }
    std::sort(runs.begin(), runs.end());
    return runs[kRuns / 2];
}

}  // namespace

double settee_bench_fiber_switch_ns(std::size_t switches) {
    return median_of_runs(switches, false);
}

double settee_bench_fiber_switch_hook_ns(std::size_t switches) {
    return median_of_runs(switches, true);
}
