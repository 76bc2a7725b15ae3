// scheduler/src/process_barrier.hpp — the heavy half of an asymmetric fence.
//
// process_barrier() makes every thread of this process that is running on a CPU execute a full
// memory barrier before it returns (Linux membarrier(MEMBARRIER_CMD_PRIVATE_EXPEDITED), Windows
// FlushProcessWriteBuffers). Paired with a compiler-only barrier on the other side it replaces
// a seq_cst fence on both sides of a store-load pattern; see chase_lev_deque.hpp. It costs a
// system call and inter-processor interrupts (microseconds), so it belongs on the rare side:
// the thief's steal, never the owner's pop.
#pragma once

#include <atomic>

namespace settee::scheduler::detail {

/// True when process_barrier() works here (registers the process on first call; the answer
/// never changes afterwards). Thread-safe.
bool process_barrier_available() noexcept;

/// Full barrier on every running thread of the process. Only when process_barrier_available().
void process_barrier() noexcept;

/// The pool's deque fences: asymmetric when the platform has a process barrier and the pool
/// asked for it, else the paper's symmetric seq_cst fences. Fixed for a deque's lifetime.
struct PoolFences {
    bool asymmetric = false;
    void owner_fence() const noexcept {
        if (asymmetric)
            std::atomic_signal_fence(std::memory_order_seq_cst);  // compiler only: see above
        else
            std::atomic_thread_fence(std::memory_order_seq_cst);
    }
    void thief_fence() const noexcept {
        if (asymmetric)
            process_barrier();
        else
            std::atomic_thread_fence(std::memory_order_seq_cst);
    }
};

}  // namespace settee::scheduler::detail
