// scheduler/src/parking.hpp — block a thread on a 32-bit word: futex on Linux, WaitOnAddress on
// Windows, std::atomic::wait elsewhere. One interface; the sleep/wake protocol built on it is in
// event_count.hpp.
//
// Contract (all three backends): futex_wait(word, expected) returns immediately if word !=
// expected at the moment the kernel checks it, and otherwise sleeps until a wake on `word`
// (spurious returns are allowed; callers loop). No backend times out. The check and the sleep are
// one atomic step with respect to futex_wake_*, which is what makes the event count's argument
// hold.
#pragma once

#include <atomic>
#include <cstdint>

namespace settee::scheduler::detail {

void futex_wait(std::atomic<std::uint32_t>& word, std::uint32_t expected) noexcept;
void futex_wake_one(std::atomic<std::uint32_t>& word) noexcept;
void futex_wake_all(std::atomic<std::uint32_t>& word) noexcept;

/// CPU relaxation hint inside spin loops (x86 `pause`).
inline void cpu_relax() noexcept {
#if defined(__x86_64__) || defined(__i386__) || defined(_M_X64)
    __builtin_ia32_pause();
#elif defined(__aarch64__)
    asm volatile("yield" ::: "memory");
#endif
}

}  // namespace settee::scheduler::detail
