// scheduler/src/parking.cpp — the three parking backends behind parking.hpp.
#include "parking.hpp"

#if defined(__linux__)
#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <climits>
#elif defined(_WIN32)
#ifndef NOMINMAX
#define NOMINMAX
#endif
#include <windows.h>
#endif

static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t),
              "the futex word must be a plain 32-bit integer");

namespace settee::scheduler::detail {

#if defined(__linux__)

namespace {
long futex(std::atomic<std::uint32_t>& word, int op, std::uint32_t val) noexcept {
    // The kernel reads the word itself; std::atomic<uint32_t> is layout-compatible (asserted).
    return syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word), op | FUTEX_PRIVATE_FLAG,
                   val, nullptr, nullptr, 0);
}
}  // namespace

void futex_wait(std::atomic<std::uint32_t>& word, std::uint32_t expected) noexcept {
    futex(word, FUTEX_WAIT, expected);  // EAGAIN / EINTR: the caller re-checks and loops
}
void futex_wake_one(std::atomic<std::uint32_t>& word) noexcept { futex(word, FUTEX_WAKE, 1); }
void futex_wake_all(std::atomic<std::uint32_t>& word) noexcept {
    futex(word, FUTEX_WAKE, INT_MAX);
}

#elif defined(_WIN32)

// Bounded: under wine (the only Windows we run) the 100000-cycle sleep/wake test hung in three
// runs within 15 minutes on 2026-12-13 (a submitted job never ran; the outside thread polled for
// minutes), then passed every later run; the same protocol over Linux futexes never hung, in
// release or TSan. Until the
// cause is known (wine's WaitOnAddress is suspected, not proven), a sleeper re-checks at least
// every 50 ms: the callers loop on their condition, so a timeout is a spurious wake-up, and a
// lost wake-up costs at most 50 ms instead of a hang. Idle cost: 20 wake-ups/s per sleeper.
constexpr DWORD kWaitTimeoutMs = 50;

void futex_wait(std::atomic<std::uint32_t>& word, std::uint32_t expected) noexcept {
    WaitOnAddress(reinterpret_cast<volatile VOID*>(&word), &expected, sizeof(expected), kWaitTimeoutMs);
}
void futex_wake_one(std::atomic<std::uint32_t>& word) noexcept {
    WakeByAddressSingle(reinterpret_cast<PVOID>(&word));
}
void futex_wake_all(std::atomic<std::uint32_t>& word) noexcept {
    WakeByAddressAll(reinterpret_cast<PVOID>(&word));
}

#else

void futex_wait(std::atomic<std::uint32_t>& word, std::uint32_t expected) noexcept {
    word.wait(expected, std::memory_order_relaxed);
}
void futex_wake_one(std::atomic<std::uint32_t>& word) noexcept { word.notify_one(); }
void futex_wake_all(std::atomic<std::uint32_t>& word) noexcept { word.notify_all(); }

#endif

}  // namespace settee::scheduler::detail
