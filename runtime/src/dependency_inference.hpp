// runtime/src/dependency_inference.hpp — edges from access annotations, with sequential
// semantics and near-linear cost.
//
// Design note
// -----------
// Problem. Tasks arrive in emission order, each with accesses (buffer, [begin, end), kind). The
// compiled graph must order every pair of conflicting tasks (overlapping ranges of one buffer,
// at least one side modifying, and not both relaxed accumulates) as emission order does, add no
// ordering between non-conflicting tasks beyond what transitivity implies, and cost about the
// number of annotations, not their square.
//
// State. Per buffer, a sorted vector of disjoint segments covering the ranges touched so far.
// Each segment holds three persistent singly linked lists (heads into one node pool, so a
// segment split copies three integers, and lists are shared between the two halves):
//
//   frontier  the last "write group": one writer, or the members of an open relaxed
//             accumulate group
//   readers   the readers since the frontier was set
//   acc_base  what the open relaxed group's members depend on (the readers or writer before it)
//
//   seg [0,40)        seg [40,100)
//   frontier: W1      frontier: A3 -> A2      (relaxed group {A2, A3})
//   readers:  R5->R4  readers:  (none)
//   acc_base: -       acc_base: R1
//
// Rules for task T on each segment piece it covers (deterministic accumulate is read_write):
//   read         edges from frontier; readers = T : readers
//   write, rw    edges from readers if any, else from frontier (a reader already follows the
//                frontier, so its edge implies the writer's); frontier = [T]; readers = none
//   relaxed acc  if the segment's relaxed group is open (no reader since): edges from acc_base,
//                T joins the group (frontier = T : frontier); else edges as for a write, and T
//                opens a new group with acc_base = what it depended on.
// Every edge added joins two conflicting tasks, and every conflicting pair is ordered through
// these edges, so reachability equals the transitive closure of conflicts (checked against a
// brute-force reference in tests/runtime/inference_test.cpp).
//
// Cost. An access costs a binary search plus the segments it overlaps; adjacent pieces whose
// lists end up identical are merged again (list nodes created for one access are shared across
// its pieces, so equal states have equal heads). Edges into T are deduplicated with a stamp per
// predecessor. Reading the frontier of a large relaxed group costs its size, per reader: those
// edges are all needed.
//
// Relaxed groups also feed a union-find over tasks: members of one group, and transitively of
// groups sharing a member, form one exclusion class (a token at run time; an emission-order
// chain for strategies that do not use tokens).
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "settee/runtime/data_handle.hpp"

namespace settee::runtime::detail {

class DependencyInference {
public:
    using Edge = std::pair<std::uint32_t, std::uint32_t>;  // (pred, succ)

    DependencyInference(std::uint32_t tasks, std::uint32_t buffers);

    /// Starts task t's accesses. Tasks come in strictly increasing order.
    void begin_task(std::uint32_t t) noexcept {
        current_ = t;
        single_ = -1;
    }
    /// One access of the current task.
    void access(std::uint32_t buffer, std::uint64_t begin, std::uint64_t end, Access a, AccumulateOrder o);

    /// Edges so far: grouped by succ in increasing order, no duplicates within a succ.
    [[nodiscard]] std::vector<Edge>& edges() noexcept { return edges_; }
    /// Whether any relaxed group got a second member.
    [[nodiscard]] bool has_exclusion() const noexcept { return !parent_.empty(); }
    /// Representative of t's exclusion class (t itself when alone). Only if has_exclusion().
    [[nodiscard]] std::uint32_t find(std::uint32_t t) noexcept;

private:
    enum class Kind : std::uint8_t { read, write, relaxed };

    struct Segment {
        std::uint64_t begin = 0;
        std::uint64_t end = 0;
        std::int32_t frontier = -1;
        std::int32_t readers = -1;
        std::int32_t acc_base = -1;
        bool open = false;  ///< frontier is a relaxed group still accepting members

        [[nodiscard]] bool same_state(const Segment& o) const noexcept {
            return frontier == o.frontier && readers == o.readers && acc_base == o.acc_base && open == o.open;
        }
    };
    struct ListNode {
        std::uint32_t task;
        std::int32_t next;
    };
    /// Memo of the list cons'ed for the current access: pieces with the same old head share
    /// the new node, which keeps equal states equal.
    struct ConsMemo {
        std::int32_t old_head = -2;
        std::int32_t new_head = -1;
    };

    void apply(Segment& s, Kind kind, ConsMemo& readers_memo, ConsMemo& frontier_memo);
    void depend_on_list(std::int32_t head);
    void depend_on(std::uint32_t p) {
        if (p != current_ && stamp_[p] != current_) {
            stamp_[p] = current_;
            edges_.emplace_back(p, current_);
        }
    }
    std::int32_t cons(std::uint32_t task, std::int32_t next) {
        nodes_.push_back({task, next});
        return static_cast<std::int32_t>(nodes_.size() - 1);
    }
    std::int32_t cons_memo(std::int32_t head, ConsMemo& memo) {
        if (memo.old_head != head) {
            memo.old_head = head;
            memo.new_head = cons(current_, head);
        }
        return memo.new_head;
    }
    std::int32_t single() {
        if (single_ < 0) single_ = cons(current_, -1);
        return single_;
    }
    void unite(std::uint32_t a, std::uint32_t b);

    std::vector<std::vector<Segment>> segments_;
    std::vector<ListNode> nodes_;
    std::vector<std::uint32_t> stamp_;
    std::vector<std::uint32_t> parent_;
    std::vector<Edge> edges_;
    std::vector<Segment> work_;
    std::vector<std::uint8_t> inside_;
    std::uint32_t current_ = 0;
    std::int32_t single_ = -1;
};

}  // namespace settee::runtime::detail
