// scheduler/src/outside_seats.hpp — slot indices for threads outside an executor's pool that
// run its jobs (Executor::current_worker_slot), for the executors where several can at once.
//
// Design note
// -----------
// Problem. Executor::current_worker_slot() must give every thread that runs a job of the executor an
// index no other thread running one of its jobs holds at the same moment. Pool workers have
// theirs (the worker index). The central queue lets any number of outside threads help in
// wait(), and the serial executor runs jobs inline on whichever thread submits, so those
// threads need indices too, taken from a fixed set so that worker_slots() is a constant.
//
// Protocol. kSeats seats in one 64-bit mask. A thread about to run jobs from outside (its
// outermost wait() of this executor, its outermost inline submit) claims the lowest free seat
// with a CAS and keeps it in a thread-local record while it is inside; a nested wait or submit
// of the same executor on the same thread finds the record and keeps the seat; leaving the
// outermost one clears the bit. The record saves and restores the previous one, so a thread
// inside two executors (a job of one waiting on the other) holds a seat of each, innermost
// current. Exactly one thread holds a set bit: the CAS that set it succeeded for one claimant
// only, and only that thread clears it.
//
// Orderings: the seat bit guards no data of its own (scratch indexed by the slot is ordered by
// the jobs' own synchronisation), but a task that leaves scratch behind must be seen by the next
// holder of the seat: claim is acquire, release is release, so a seat handed from one thread to
// the next carries the first one's writes.
//
// Hazards. All seats taken (more than kSeats outside threads inside at once): the caller waits,
// yielding, for a seat or, in wait(), for its counter (a central-queue waiter then helps with
// nothing; the workers or seated waiters run the jobs). A job that switches fibers inside a wait
// (another executor's suspend) and continues on another thread leaves the record on the first
// thread: its slot is then wrong until it leaves, as the central queue's levels are.
#pragma once

#include <atomic>
#include <bit>
#include <cstdint>
#include <thread>

namespace settee::scheduler::detail {

class OutsideSeats {
public:
    static constexpr unsigned kSeats = 64;

    /// Claims a free seat; false when all are taken.
    bool try_claim(unsigned& seat) noexcept {
        // relaxed: only a first guess for the CAS.
        std::uint64_t m = taken_.load(std::memory_order_relaxed);
        while (m != ~std::uint64_t{0}) {
            const auto s = static_cast<unsigned>(std::countr_zero(~m));
            // acquire: pairs with the release in release(), handing the previous holder's
            // writes over with the seat.
            if (taken_.compare_exchange_weak(m, m | (std::uint64_t{1} << s), std::memory_order_acquire,
                                             std::memory_order_relaxed)) {
                seat = s;
                return true;
            }
        }
        return false;
    }

    /// Claims a seat, yielding until one is free.
    unsigned claim() noexcept {
        unsigned seat = 0;
        while (!try_claim(seat)) std::this_thread::yield();
        return seat;
    }

    void release(unsigned seat) noexcept {
        // release: pairs with the acquire CAS of the seat's next holder in try_claim().
        taken_.fetch_and(~(std::uint64_t{1} << seat), std::memory_order_release);
    }

private:
    std::atomic<std::uint64_t> taken_{0};
};

/// The seat a thread holds, per thread (only the innermost executor's).
struct SeatRecord {
    const void* owner = nullptr;  ///< the executor, null: none
    unsigned seat = 0;
};

}  // namespace settee::scheduler::detail
