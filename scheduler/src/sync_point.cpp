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
// the window at random, so that a test sees in seconds what CI would otherwise meet once a month:
//
//   draw r from this thread's generator; per 4096 calls on average
//     3855  nothing
//      160  std::this_thread::yield()            (another runnable thread may go first)
//       80  spin 1..1024 `pause`s                (a few ns to ~40 us, the thread keeps its CPU)
//        1  sleep 1..100 us                      (the thread surely loses its CPU; with the
//                                                 kernel's timer slack ~50-150 us in practice)
//
// The rates are a compromise: every call does something with probability ~6% so that several
// perturbations land inside one protocol step, while the tests' 10^5-10^6 sync points per
// second still finish in seconds (a sleep costs ~100 us, so sleeps are rarer than yields).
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
    const std::uint64_t bucket = r & 4095;  // low 12 bits choose, the high bits size
    const std::uint64_t amount = r >> 32;
    if (bucket < 3855) return;
    if (bucket < 4015) {
        std::this_thread::yield();
    } else if (bucket < 4095) {
        const std::uint64_t spins = 1 + amount % 1024;
        for (std::uint64_t i = 0; i < spins; ++i) cpu_relax();
    } else {
        std::this_thread::sleep_for(std::chrono::microseconds(1 + amount % 100));
    }
}

}  // namespace settee::scheduler::detail
