// scheduler/src/parking.cpp — the three parking backends behind parking.hpp.
#include "parking.hpp"

#include "settee/scheduler/detail/sync_point.hpp"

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
    SETTEE_SYNC_POINT();
    futex(word, FUTEX_WAIT, expected);  // EAGAIN / EINTR: the caller re-checks and loops
}
void futex_wake_one(std::atomic<std::uint32_t>& word) noexcept {
    SETTEE_SYNC_POINT();
    futex(word, FUTEX_WAKE, 1);
}
void futex_wake_all(std::atomic<std::uint32_t>& word) noexcept {
    SETTEE_SYNC_POINT();
    futex(word, FUTEX_WAKE, INT_MAX);
}

#elif defined(_WIN32)

void futex_wait(std::atomic<std::uint32_t>& word, std::uint32_t expected) noexcept {
    SETTEE_SYNC_POINT();
    // Unbounded: the hangs once blamed on wine were the event count's lost wake-up (fixed
    // 2026-12-17, event_count.hpp), which Linux futexes showed too.
    WaitOnAddress(reinterpret_cast<volatile VOID*>(&word), &expected, sizeof(expected), INFINITE);
}
void futex_wake_one(std::atomic<std::uint32_t>& word) noexcept {
    SETTEE_SYNC_POINT();
    WakeByAddressSingle(reinterpret_cast<PVOID>(&word));
}
void futex_wake_all(std::atomic<std::uint32_t>& word) noexcept {
    SETTEE_SYNC_POINT();
    WakeByAddressAll(reinterpret_cast<PVOID>(&word));
}

#else

void futex_wait(std::atomic<std::uint32_t>& word, std::uint32_t expected) noexcept {
    SETTEE_SYNC_POINT();
    word.wait(expected, std::memory_order_relaxed);
}
void futex_wake_one(std::atomic<std::uint32_t>& word) noexcept { word.notify_one(); }
void futex_wake_all(std::atomic<std::uint32_t>& word) noexcept { word.notify_all(); }

#endif

}  // namespace settee::scheduler::detail
