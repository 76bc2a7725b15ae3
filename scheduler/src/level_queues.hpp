// scheduler/src/level_queues.hpp — the central queue's FIFOs, one per job level, in one node pool.
//
// Design note
// -----------
// The central-queue executor (central_queue_executor.hpp) keeps one FIFO per level: queue q
// holds the jobs of level q + 1 for q < kQueues - 1, the last one every deeper level. Each entry
// keeps its level (Job stays as it is), so the catch-all can be searched for an entry deeper
// than a given level.
//
// All queues draw their nodes from one pool (a vector of nodes, doubly linked by index, free
// nodes on a free list), so memory follows the total number of queued jobs, not each level's
// own high-water mark: the pool grows only when more jobs are queued at once than ever before
// (as the single ring this replaced did), and a replay that queues no more than its warm-up
// allocates nothing, however its jobs spread over levels from run to run. Unlinking any node is
// O(1): take-back of a recent entry and the catch-all search remove from the middle cheaply.
//
//   pool:   [n0][n1][n2][n3][n4] ...          queue q: head -> n3 <-> n0 <-> n4 <- tail
//   free:   n1 -> n2 -> nil                   (prev/next are pool indices)
//
// Not thread-safe: every member is called under the executor's mutex.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cassert>
#include <cstdint>
#include <vector>

#include "settee/scheduler/job.hpp"

namespace settee::scheduler::detail {

class LevelQueues {
public:
    /// Queues; the last catches every level >= kQueues.
    static constexpr std::uint32_t kQueues = 64;

    /// A queued job and its level (>= 1).
    struct Entry {
        Job* job = nullptr;
        std::uint32_t level = 0;
    };

    explicit LevelQueues(std::uint32_t initial_nodes = 256) { grow(std::max<std::uint32_t>(initial_nodes, 1)); }

    /// The queue that holds jobs of `level` (>= 1).
    static std::uint32_t queue_of(std::uint32_t level) noexcept { return std::min(level, kQueues) - 1; }

    /// Bit q set: queue q is not empty.
    [[nodiscard]] std::uint64_t nonempty() const noexcept { return nonempty_; }
    /// >= every level in the catch-all queue; 0 when it is empty. An upper bound, tightened by
    /// a pop_for() that searches the catch-all in vain.
    [[nodiscard]] std::uint32_t deep_max() const noexcept { return deep_max_; }

    /// Appends `job` at `level` (>= 1). Allocates only when more jobs are queued than ever before.
    void push(Job& job, std::uint32_t level) {
        assert(level >= 1);
        if (free_ == kNil) grow(static_cast<std::uint32_t>(nodes_.size()));
        const std::uint32_t i = free_;
        free_ = nodes_[i].next;
        const std::uint32_t q = queue_of(level);
        List& l = lists_[q];
        nodes_[i] = {&job, level, l.tail, kNil};
        (l.tail != kNil ? nodes_[l.tail].next : l.head) = i;
        l.tail = i;
        nonempty_ |= std::uint64_t{1} << q;
        if (q == kQueues - 1) deep_max_ = std::max(deep_max_, level);
    }

    /// May a waiter at `level` take something? Exact below kQueues; from the upper bound above.
    [[nodiscard]] bool may_take(std::uint32_t level) const noexcept {
        if (level < kQueues) return (nonempty_ & (~std::uint64_t{0} << level)) != 0;
        return deep_max_ > level;
    }

    /// Removes and returns the oldest job of the shallowest queue holding jobs deeper than
    /// `level`, or no job.
    Entry pop_for(std::uint32_t level) noexcept {
        if (level < kQueues) {
            // Queue q holds levels q + 1 (the last: >= kQueues > level): q >= level qualify.
            const std::uint64_t allowed = nonempty_ & (~std::uint64_t{0} << level);
            if (allowed == 0) return {};
            const auto q = static_cast<std::uint32_t>(std::countr_zero(allowed));
            return unlink(q, lists_[q].head);
        }
        if (deep_max_ <= level) return {};
        std::uint32_t seen_max = 0;
        for (std::uint32_t i = lists_[kQueues - 1].head; i != kNil; i = nodes_[i].next) {
            if (nodes_[i].level > level) return unlink(kQueues - 1, i);
            seen_max = std::max(seen_max, nodes_[i].level);
        }
        deep_max_ = seen_max;  // searched in vain: tighten the bound
        return {};
    }

    /// Removes and returns the oldest job of the shallowest non-empty queue, or no job.
    Entry pop_shallowest() noexcept {
        if (nonempty_ == 0) return {};
        const auto q = static_cast<std::uint32_t>(std::countr_zero(nonempty_));
        return unlink(q, lists_[q].head);
    }

    /// Removes `job` if it is among the newest `window` entries of the queue of `level`.
    bool take_back(const Job& job, std::uint32_t level, std::size_t window) noexcept {
        const std::uint32_t q = queue_of(level);
        std::size_t looked = 0;
        for (std::uint32_t i = lists_[q].tail; i != kNil && looked < window; i = nodes_[i].prev, ++looked) {
            if (nodes_[i].job != &job) continue;
            unlink(q, i);
            return true;
        }
        return false;
    }

private:
    static constexpr std::uint32_t kNil = ~std::uint32_t{0};

    struct Node {
        Job* job;
        std::uint32_t level;
        std::uint32_t prev, next;  // pool indices; `next` links the free list too
    };
    struct List {
        std::uint32_t head = kNil, tail = kNil;
    };

    void grow(std::uint32_t more) {
        const auto old = static_cast<std::uint32_t>(nodes_.size());
        nodes_.resize(std::size_t{old} + more);
        for (std::uint32_t i = old + more; i-- > old;) {
            nodes_[i].next = free_;
            free_ = i;
        }
    }

    Entry unlink(std::uint32_t q, std::uint32_t i) noexcept {
        List& l = lists_[q];
        Node& n = nodes_[i];
        (n.prev != kNil ? nodes_[n.prev].next : l.head) = n.next;
        (n.next != kNil ? nodes_[n.next].prev : l.tail) = n.prev;
        const Entry e{n.job, n.level};
        n.next = free_;
        free_ = i;
        if (l.head == kNil) {
            nonempty_ &= ~(std::uint64_t{1} << q);
            if (q == kQueues - 1) deep_max_ = 0;
        }
        return e;
    }

    std::vector<Node> nodes_;
    std::uint32_t free_ = kNil;
    std::array<List, kQueues> lists_{};
    std::uint64_t nonempty_ = 0;
    std::uint32_t deep_max_ = 0;
};

}  // namespace settee::scheduler::detail
