// scheduler/src/sync_point.cpp — the perturbation behind SETTEE_SYNC_POINT() (test builds only).
//
// Design note
// -----------
// The scheduler's lock-free protocols (event count, parking, Chase-Lev deque, wait counter) are
// correct only if they are correct under every interleaving, but ordinary runs explore few: the
// window between a sleeper's announcement and its re-check, or between a thief's top_ load and
// its CAS, is a few nanoseconds, and a thread is almost never descheduled inside it. Every
// synchronisation point of those protocols calls SETTEE_SYNC_POINT() (detail/sync_point.hpp);
// in a build configured with SETTEE_PERTURB=ON that calls sync_point() below, which stretches
// the windows at random, so that a test meets in seconds interleavings an ordinary run meets
// rarely (the event count's lost wake-up fixed on 2026-12-17: its sleep/wake test hung in 20 of
// 20 perturbed runs, in 1 of 40 unperturbed ones):
//
//   draw r from this thread's generator; per 4096 calls on average
//     3968  nothing
//       96  std::this_thread::yield()            (another runnable thread may go first; ~1 us)
//       31  spin 2^k `pause`s, k uniform in 0..9  (the thread keeps its CPU; up to ~50 us)
//        1  sleep 1..100 us                      (the thread surely loses its CPU; with the
//                                                 kernel's timer slack ~60-150 us in practice)
//
// The rates are a compromise. A perturbation in ~3% of the calls still lands inside a given
// protocol window once per few thousand operations, which the tests' 10^5-10^7 sync points
// reach many times over; more mostly slows the tests, because on the 2-core machines a yield or
// a spin takes the CPU from the thread that would make progress. Measured on the runtime's
// data-dependent loop test (25 M sync points, machine loaded): 6% of calls with spins up to
// 1024 pauses ran 5.5x slower than no perturbation, these rates 3.6x. Sleeps are the rarest,
// each costing ~100 us of wall time, but they are the one perturbation that surely deschedules
// the thread while the others run, whatever the machine's load.
//
// Seeds. One process seed: SETTEE_PERTURB_SEED if set (decimal), else the clock. It is printed
// once per process, at the first sync point, on stderr:
//   settee: perturbation seed 123456 (rerun with SETTEE_PERTURB_SEED=123456)
// so that ctest's output on failure names it. Each thread seeds its own generator (splitmix64
// over the process seed and a per-process thread counter, then xorshift64*) at its first sync
// point. The same seed gives the same thread the same stream of decisions; it does not give the
// same interleaving (which thread gets which counter value, and the OS scheduler, still vary), so
// a seed that failed makes the failure more likely on a rerun, not certain.
//
// Global state. The project forbids global mutable state, so that two schedulers can live in one
// process. This file is the exception, on purpose: the process seed and the thread counter are
// per process (the perturbation is a property of the test run, not of a scheduler), and this file
// is compiled only into the SETTEE_PERTURB build, never into a library anyone ships.
//
// Hazards: sync_point() must not touch the object whose protocol it perturbs (WaitCounter::done()
// may be followed by the counter's destruction); it touches only its own thread_local state and
// the two process-wide variables below. A fiber that migrates between threads draws from the
// generator of whichever thread runs it; that is fine (still seeded), only less reproducible.
#include "settee/scheduler/detail/sync_point.hpp"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "parking.hpp"  // cpu_relax()

#if !(defined(SETTEE_PERTURB) && SETTEE_PERTURB)
#error "sync_point.cpp belongs to the SETTEE_PERTURB build only"
#endif

namespace settee::scheduler::detail {

namespace {

std::uint64_t splitmix64(std::uint64_t& x) noexcept {
    std::uint64_t z = (x += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

std::uint64_t read_process_seed() noexcept {
    std::uint64_t seed = 0;
    if (const char* v = std::getenv("SETTEE_PERTURB_SEED"); v != nullptr && *v != '\0') {
        seed = std::strtoull(v, nullptr, 10);
    } else {
        // Six decimal digits are enough to tell runs apart and easy to copy.
        seed = static_cast<std::uint64_t>(
                   std::chrono::steady_clock::now().time_since_epoch().count() ^
                   std::chrono::system_clock::now().time_since_epoch().count()) %
               1000000;
    }
    std::fprintf(stderr, "settee: perturbation seed %llu (rerun with SETTEE_PERTURB_SEED=%llu)\n",
                 static_cast<unsigned long long>(seed), static_cast<unsigned long long>(seed));
    return seed;
}

std::uint64_t process_seed() noexcept {
    static const std::uint64_t seed = read_process_seed();  // thread-safe once; immutable after
    return seed;
}

// Numbers the threads in the order of their first sync point.
std::atomic<std::uint64_t> g_next_thread{0};

struct ThreadState {
    std::uint64_t x = 0;  // xorshift64* state; 0 = not seeded yet (a seeded state is never 0)
};
thread_local ThreadState t_state;

std::uint64_t next_random() noexcept {
    std::uint64_t x = t_state.x;
    if (x == 0) [[unlikely]] {
        // relaxed: only distinct values matter, no data is published through the counter.
        std::uint64_t mix = process_seed() ^ (g_next_thread.fetch_add(1, std::memory_order_relaxed)
                                              * 0xd1b54a32d192ed03ull);
        x = splitmix64(mix);
        if (x == 0) x = 1;
    }
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    t_state.x = x;
    return x * 0x2545f4914f6cdd1dull;
}

}  // namespace

void sync_point() noexcept {
    const std::uint64_t r = next_random();
    // xorshift64*'s high bits are its best: the top 12 choose, 32 below them size.
    const std::uint64_t bucket = r >> 52;
    const std::uint64_t amount = (r >> 20) & 0xffffffffu;
    if (bucket < 3968) return;
    if (bucket < 4064) {
        std::this_thread::yield();
    } else if (bucket < 4095) {
        const std::uint64_t spins = std::uint64_t{1} << (amount % 10);
        for (std::uint64_t i = 0; i < spins; ++i) cpu_relax();
    } else {
        std::this_thread::sleep_for(std::chrono::microseconds(1 + amount % 100));
    }
}

}  // namespace settee::scheduler::detail
