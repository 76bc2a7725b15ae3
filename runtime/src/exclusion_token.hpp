// runtime/src/exclusion_token.hpp — mutual exclusion between ready jobs without blocking.
//
// Design note
// -----------
// Relaxed accumulates of one exclusion class may run in any order but never two at once. A
// blocking lock would stall a worker; instead the token is handed over. A job that finds the
// token held pushes itself onto the token's waiter stack and returns (its worker goes on with
// other work); the holder, on release, pops one waiter and hands it the token by submitting it.
//
//   state_ == 0                      free
//   state_ == 1                      held, no waiters
//   state_ == (Job* top) | 1         held, waiters top -> top->next -> ...  (Job::next links)
//
// Only the holder pops, so the pop cannot suffer ABA: the top it read can be displaced only by
// a push, which changes state_ and fails the CAS. Jobs are at least 8-byte aligned, so bit 0 is
// free for the held flag. A waiting job is not submitted to any executor, so its Job::next is
// ours to use (job.hpp: "do not touch while the job is submitted").
//
// Memory orderings: acquiring (0 -> 1) is acquire, pairing with the release of the previous
// holder's 1 -> 0 (the protected writes flow from holder to holder). A push is a release CAS
// publishing the waiter's next link to the popping holder's acquire read. A hand-over is
// published to the new holder by Executor::submit.
#pragma once

#include <atomic>
#include <cstdint>

#include "settee/scheduler/job.hpp"

namespace settee::runtime::detail {

class ExclusionToken {
public:
    /// Takes the token (true), or queues `waiter` to be handed the token later (false).
    bool acquire_or_wait(scheduler::Job& waiter) noexcept {
        // relaxed: a first guess for the CAS loop below, which orders what matters.
        std::uintptr_t s = state_.load(std::memory_order_relaxed);
        for (;;) {
            if (s == 0) {
                // acquire: pairs with the release CAS of release() that freed the token.
                if (state_.compare_exchange_weak(s, 1, std::memory_order_acquire, std::memory_order_relaxed))
                    return true;
                continue;
            }
            waiter.next = reinterpret_cast<scheduler::Job*>(s & ~std::uintptr_t{1});
            // release: publishes waiter.next to the acquire load in release().
            if (state_.compare_exchange_weak(s, reinterpret_cast<std::uintptr_t>(&waiter) | 1,
                                             std::memory_order_release, std::memory_order_relaxed))
                return false;
        }
    }

    /// Called by the holder. Returns the waiter that now holds the token (the caller must submit
    /// it), or nullptr when the token became free.
    scheduler::Job* release() noexcept {
        // acquire: pairs with the release CAS of a push, so top->next is visible.
        std::uintptr_t s = state_.load(std::memory_order_acquire);
        for (;;) {
            if (s == 1) {
                // release: the protected writes go to the next acquirer's acquire CAS.
                if (state_.compare_exchange_weak(s, 0, std::memory_order_release, std::memory_order_acquire))
                    return nullptr;
                continue;
            }
            scheduler::Job* top = reinterpret_cast<scheduler::Job*>(s & ~std::uintptr_t{1});
            const std::uintptr_t rest = reinterpret_cast<std::uintptr_t>(top->next) | 1;
            // Success needs no ordering (the token stays held; the hand-over to `top` is
            // published by the caller's Executor::submit), failure needs acquire (a newer push's
            // next link must be visible on the retry). acquire on both: a failure order stronger
            // than the success order is rejected by GCC 12 (-Winvalid-memory-model), and on x86
            // the two cost the same.
            if (state_.compare_exchange_weak(s, rest, std::memory_order_acquire, std::memory_order_acquire))
                return top;
        }
    }

private:
    std::atomic<std::uintptr_t> state_{0};
};

}  // namespace settee::runtime::detail
