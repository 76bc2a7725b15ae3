// settee/scheduler/detail/sync_point.hpp — hook at every synchronisation point of the scheduler's
// lock-free protocols (event count, parking, deque, wait counter).
//
// In a normal build SETTEE_SYNC_POINT() is nothing. In a build configured with SETTEE_PERTURB=ON
// it calls into the scheduler library, which may yield, spin or sleep there (drawn from a seed),
// so that tests explore interleavings that ordinary timing almost never produces.
#pragma once

#if defined(SETTEE_PERTURB) && SETTEE_PERTURB
namespace settee::scheduler::detail {
void sync_point() noexcept;
}  // namespace settee::scheduler::detail
#define SETTEE_SYNC_POINT() ::settee::scheduler::detail::sync_point()
#else
#define SETTEE_SYNC_POINT() ((void)0)
#endif
