// settee/scheduler/scheduler.hpp — choose and build an executor at run time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "settee/scheduler/executor.hpp"
#include "settee/scheduler/scoped_attach.hpp"
#include "settee/scheduler/task.hpp"
#include "settee/scheduler/wait_counter.hpp"

namespace settee::scheduler {

/// The executors settee ships. All implement the same Executor seam.
enum class ExecutorKind {
    work_stealing,           ///< Chase-Lev deque per worker, random victims (default)
    work_stealing_locality,  ///< as above, victims tried nearest first (shared L2, L3, NUMA node)
    central_queue,           ///< one locked FIFO shared by all workers (baseline)
    serial,                  ///< runs every job inline in submit(); no threads
};

/// Parses "ws", "ws-random", "ws-locality", "central", "serial"; throws std::invalid_argument
/// naming the bad value and the accepted ones.
ExecutorKind parse_executor_kind(std::string_view name);
const char* to_string(ExecutorKind s) noexcept;

/// Construction options. Zero means "pick a default".
struct Options {
    ExecutorKind kind = ExecutorKind::work_stealing;
    /// Threads that run jobs, counting the one slot reserved for an outside thread that waits
    /// (as in oneTBB): `threads - 1` background workers are started. 0: the number of cores
    /// hwloc reports, else std::thread::hardware_concurrency().
    unsigned threads = 0;
    /// Pin each worker to one core (hwloc). Ignored without hwloc.
    bool pin = false;
    /// Run jobs on fibers so Executor::suspend() does not block the worker (Boost.Context on
    /// POSIX, Windows fibers on Windows). Off: suspend() helps like wait().
    bool fibers = true;
    /// Stack size of each fiber.
    std::size_t fiber_stack_bytes = 256 * 1024;
    /// How long an idle worker keeps looking for work before it sleeps, in microseconds. Waking
    /// a sleeper costs tens of microseconds on a VM, so a short spin pays for itself; idle CPU
    /// use stays ~0 because the spin ends.
    unsigned spin_us = 50;
    /// Work stealing: move the deque's store-load fence from the owner's pop to the thieves
    /// (asymmetric fence; Linux membarrier, Windows FlushProcessWriteBuffers). The owner's
    /// push/pop then has no locked instruction, and each steal attempt costs a system call
    /// (~8 us here). Off by default: measured on a quiet 2-vCPU machine, graph replays, scene
    /// steps and an attached stepping thread were faster with the symmetric fences (up to 2.5x,
    /// 2.3x and 4x at 2 threads), fork-join and flat spawn slower (10-25% and up to 1.8x);
    /// README.md, "Scheduler trade-offs", has the numbers. Turn it on for fork-join programs
    /// whose steals are rare next to their spawns. Falls back to the symmetric fences where the
    /// platform has no process-wide barrier.
    bool asymmetric_fences = false;
    /// Seed for victim selection.
    std::uint64_t seed = 0x5e77ee;
};

/// Builds an executor. Destroying it finishes the work already submitted, then joins its
/// threads; it never hangs while that work can complete.
std::unique_ptr<Executor> make_executor(const Options& options = {});

/// Cores as hwloc reports them (or hardware_concurrency without hwloc); at least 1.
unsigned default_thread_count() noexcept;

/// Whether this build has hwloc placement and fibers.
bool has_hwloc() noexcept;
bool has_fibers() noexcept;

}  // namespace settee::scheduler
