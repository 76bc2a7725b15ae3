// scheduler/src/process_barrier.cpp — membarrier on Linux, FlushProcessWriteBuffers on Windows.
#include "process_barrier.hpp"

#include "settee/scheduler/detail/sync_point.hpp"

#if defined(__linux__)
#include <linux/membarrier.h>
#include <sys/syscall.h>
#include <unistd.h>
#elif defined(_WIN32)
#ifndef NOMINMAX
#define NOMINMAX
#endif
#include <windows.h>
#endif

namespace settee::scheduler::detail {

#if defined(__linux__)

namespace {
long membarrier(int cmd) noexcept { return syscall(SYS_membarrier, cmd, 0, 0); }

bool register_expedited() noexcept {
    const long supported = membarrier(MEMBARRIER_CMD_QUERY);
    if (supported < 0 || (supported & MEMBARRIER_CMD_PRIVATE_EXPEDITED) == 0) return false;
    return membarrier(MEMBARRIER_CMD_REGISTER_PRIVATE_EXPEDITED) == 0;
}
}  // namespace

bool process_barrier_available() noexcept {
    static const bool available = register_expedited();  // once per process; immutable after
    return available;
}

void process_barrier() noexcept {
    SETTEE_SYNC_POINT();
    membarrier(MEMBARRIER_CMD_PRIVATE_EXPEDITED);
}

#elif defined(_WIN32)

bool process_barrier_available() noexcept { return true; }
void process_barrier() noexcept {
    SETTEE_SYNC_POINT();
    FlushProcessWriteBuffers();
}

#else

bool process_barrier_available() noexcept { return false; }
void process_barrier() noexcept {
    SETTEE_SYNC_POINT();
    std::atomic_thread_fence(std::memory_order_seq_cst);
}

#endif

}  // namespace settee::scheduler::detail
