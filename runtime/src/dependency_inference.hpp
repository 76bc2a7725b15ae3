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
// State. Per buffer, an ordered set of disjoint segments covering the ranges touched so far.
// Each segment holds three persistent singly linked lists (heads into one node pool, so a
// segment split copies three integers, and lists are shared between the two halves; a list of
// one task is held in the head itself, so writers and first readers allocate no node):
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
// The segment set. A B+-tree per buffer, its nodes from two pools shared by all buffers (vector
// slots with free lists: no allocation per access once the pools have grown):
//
//   inner  [k0 | k1 | k2]        key = smallest segment begin of the child (k0 unused in search)
//          /      |     \     (k1, k2 separate the children)
//   leaf [s s s]<->[s s]<->[s s s s]   up to kLeaf segments, sorted; leaves doubly linked
//
// Every edit is positional (a cursor = leaf + index): set a segment, insert before a cursor,
// erase at a cursor. Keys are only for the descent; when a leaf's first segment changes, the
// new begin is written up the parent chain while the node is its parent's first child. A full
// leaf splits in half (or, when appending at the very end, starts a new leaf, so ascending
// streams fill leaves completely); a full inner node splits likewise. An emptied node is
// unlinked from its parent and returned to its pool; a root with one child is replaced by the
// child. Underfull nodes are not merged: depth stays within log of the largest size the tree
// ever had, which is what the compile of one graph needs.
//
// Small trees. Most buffers of a simulation step (one object's vector, in a few blocks) never
// hold more segments than one leaf. While a tree is a single leaf, an access edits the leaf's
// array directly: the overlapped run is found by scanning, the pieces are built in a member
// buffer, and the tail is moved once; no cursors, no lookup candidates, no parent keys. The rules and
// the order in which pieces see them are those of the general case, so the edges are the same.
// When the result would not fit in the leaf, the general case below runs instead and splits it.
//
// Access. A lookup first tries a few candidate leaves, each checked against its own bounds
// (a stale candidate only costs the check): the buffer's hint for the position's block (a
// table sized by plan_buffer, updated by every lookup: repeated and nearby positions hit it
// whatever the order), its finger (the leaf of the last lookup) and its last leaf (appending
// streams); only then does it descend. An access whose range is exactly one segment edits it
// in place; one whose range is untouched so far becomes one new segment (or extends a
// neighbour of identical state). Otherwise the run of overlapped segments, plus one neighbour
// on each side, is rebuilt as pieces split at begin and end (gaps become untouched pieces),
// the rule is applied to the pieces inside, adjacent pieces with identical state are merged
// (list nodes created for one access are shared across its pieces, so equal states have equal
// heads), and the run is written back: overwritten in place, then the surplus inserted or
// erased.
//
// Cost. A lookup is O(log S) for S segments in the buffer (O(1) when a candidate leaf holds
// the position). A segment overwritten in place costs O(1); one inserted or erased costs one
// leaf edit (at most kLeaf moves) and, once per kLeaf/2 insertions or so, a split or unlink up
// the tree. An access adds at most two segments plus one per gap it fills, so a stream of A
// accesses costs O((A + overlapped segments) log S): nothing linear in S per access.
// work() counts segments and tree slots visited or moved, so tests check the bound without
// timing. The overlapped term is inherent: a read of a range fragmented into k versions must
// look at each.
// Edges into T are deduplicated by scanning T's few edges so far, then with a stamp per
// predecessor once T has more than a handful. Reading the frontier of a large relaxed group
// costs its size, per reader: those edges are all needed.
//
// Element buffers. A buffer whose every access is one element (per-object state, the
// benchmark's "task t writes x[t]") needs no segments at all: each element is its own
// independent segment for ever, so plan_buffer gives it an array of states indexed by position
// (when the buffer is at most 8 times its access count, which bounds the memory) and an access
// costs the rule alone. An access of more elements there still works, one element at a time.
//
// Relaxed groups also feed a union-find over tasks: members of one group, and transitively of
// groups sharing a member, form one exclusion class (a token at run time; an emission-order
// chain for strategies that do not use tokens).
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "settee/runtime/data_handle.hpp"

namespace settee::runtime::detail {

class DependencyInference {
public:
    using Edge = std::pair<std::uint32_t, std::uint32_t>;  // (pred, succ)

    /// `accesses_hint`: expected number of accesses (sizes the pools up front; 0 if unknown).
    DependencyInference(std::uint32_t tasks, std::uint32_t buffers, std::size_t accesses_hint = 0);

    /// Starts over as a new DependencyInference(tasks, buffers, accesses_hint) would, but keeps
    /// the memory of the per-buffer table and the pools (leaves, inner nodes, list nodes), so
    /// that a recompile of a graph of the same size touches no fresh page.
    void reset(std::uint32_t tasks, std::uint32_t buffers, std::size_t accesses_hint = 0);

    /// Optional, before the first access of `buffer`: its size, how many accesses it will get
    /// and whether each of them is one element. Sizes a table of lookup hints (positions ->
    /// leaf) for buffers accessed often, or, for element-only buffers not much larger than
    /// their access count, replaces the tree by one state per element.
    void plan_buffer(std::uint32_t buffer, std::uint64_t size, std::size_t accesses, bool elements_only);
    /// Optional, after the plan_buffer() calls and before the first access: room for `trees`
    /// one-leaf trees (the buffers about to be accessed) plus the leaves plan_buffer() asked
    /// for, reserved at once, so that the leaf pool (about 1 KiB a leaf) is not grown by
    /// doubling during the inference.
    void reserve_trees(std::size_t trees) {
        leaves_.reserve(std::max(leaves_.size(), leaves_used_ + planned_leaves_ + trees));
    }

    /// Starts task t's accesses. Tasks come in strictly increasing order.
    void begin_task(std::uint32_t t) noexcept {
        current_ = t;
        task_edges_ = edges_.size();
        stamped_ = false;
    }
    /// One access of the current task.
    void access(std::uint32_t buffer, std::uint64_t begin, std::uint64_t end, Access a, AccumulateOrder o);

    /// Edges so far: grouped by succ in increasing order, no duplicates within a succ.
    [[nodiscard]] std::vector<Edge>& edges() noexcept { return edges_; }
    /// Whether any relaxed group got a second member.
    [[nodiscard]] bool has_exclusion() const noexcept { return !parent_.empty(); }
    /// Representative of t's exclusion class (t itself when alone). Only if has_exclusion().
    [[nodiscard]] std::uint32_t find(std::uint32_t t) noexcept;

    /// Segments and tree nodes visited or moved so far (for tests of the cost bound).
    [[nodiscard]] std::uint64_t work() const noexcept { return work_count_; }
    /// Segments currently held for `buffer`, in order, as (begin, end) (for tests).
    [[nodiscard]] std::vector<std::pair<std::uint64_t, std::uint64_t>> segments(std::uint32_t buffer) const;

private:
    enum class Kind : std::uint8_t { read, write, relaxed };

    static constexpr std::int32_t kLeaf = 32;
    static constexpr std::int32_t kInner = 64;

    /// The state of one element of a buffer kept per element (same fields as Segment).
    struct ElementState {
        std::int32_t frontier = -1;
        std::int32_t readers = -1;
        std::int32_t acc_base = -1;
        bool open = false;
    };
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
    struct Leaf {
        Segment seg[kLeaf];
        std::int32_t n = 0;
        std::int32_t prev = -1;
        std::int32_t next = -1;
        std::int32_t parent = -1;  ///< inner node, -1 for the root
        std::int32_t owner = -1;   ///< buffer of the tree holding it, -1 when free
    };
    struct Inner {
        std::uint64_t key[kInner];
        std::int32_t child[kInner];
        std::int32_t n = 0;
        std::int32_t parent = -1;
        bool leaf_children = true;
    };
    struct Tree {
        std::int32_t root = -1;
        bool root_is_leaf = true;
        std::int32_t last = -1;    ///< last leaf
        std::int32_t finger = -1;  ///< leaf of the last lookup
        std::int32_t id = 0;       ///< the buffer
        unsigned shift = 0;        ///< hint[x >> shift]: a leaf a lookup of that block last found
        std::vector<std::int32_t> hint;
        std::vector<ElementState> elements;  ///< non-empty: per-element mode, no tree
    };
    /// A position: segment idx of leaf; idx == n only in the last leaf (the end).
    struct Cursor {
        std::int32_t leaf = -1;
        std::int32_t idx = 0;
    };
    /// List heads: kNil is the empty list, >= 0 a node of nodes_, and below kNil a list of one
    /// task held inline (-2 - task): most lists (every writer, a first reader) need no node, and
    /// reading them touches no node. kNoHead is never a head.
    static constexpr std::int32_t kNil = -1;
    static constexpr std::int32_t kNoHead = std::numeric_limits<std::int32_t>::min();
    static constexpr std::int32_t solo(std::uint32_t task) noexcept {
        return -2 - static_cast<std::int32_t>(task);
    }
    static constexpr std::uint32_t solo_task(std::int32_t head) noexcept {
        return static_cast<std::uint32_t>(-2 - head);
    }
    [[nodiscard]] std::uint32_t head_task(std::int32_t head) const noexcept {
        return head < kNil ? solo_task(head) : nodes_[static_cast<std::size_t>(head)].task;
    }
    struct ListNode {
        std::uint32_t task;
        std::int32_t next;
    };
    /// Memo of the list cons'ed for the current access: pieces with the same old head share
    /// the new node, which keeps equal states equal.
    struct ConsMemo {
        std::int32_t old_head = kNoHead;
        std::int32_t new_head = -1;
    };

    // Tree primitives (dependency_inference.cpp).
    Cursor lookup(Tree& t, std::uint64_t x);
    [[nodiscard]] bool at_end(Cursor c) const noexcept {
        return c.leaf < 0 || c.idx == leaves_[static_cast<std::size_t>(c.leaf)].n;
    }
    Segment& seg(Cursor c) noexcept { return leaves_[static_cast<std::size_t>(c.leaf)].seg[c.idx]; }
    Cursor next(Cursor c) const noexcept;
    /// Moves c to the segment before it; false (c unchanged) when there is none.
    bool prev(Cursor& c) const noexcept;
    void set(Cursor c, const Segment& s);
    Cursor insert(Tree& t, Cursor c, const Segment& s);
    Cursor erase(Tree& t, Cursor c);
    std::int32_t new_leaf(std::int32_t owner);
    std::int32_t new_inner();
    void fix_key(std::int32_t node, bool is_leaf, std::uint64_t key);
    void insert_child(Tree& t, std::int32_t parent, std::int32_t after, std::int32_t child, std::uint64_t key);
    void remove_child(Tree& t, std::int32_t parent, std::int32_t child);
    std::int32_t& parent_of(std::int32_t node, bool is_leaf) noexcept {
        return is_leaf ? leaves_[static_cast<std::size_t>(node)].parent
                       : inners_[static_cast<std::size_t>(node)].parent;
    }

    template <class State>
    void apply(State& s, Kind kind, ConsMemo& readers_memo, ConsMemo& frontier_memo);
    /// access() on a tree that is one leaf, edited as an array; false (nothing done) when the
    /// result would not fit in the leaf.
    bool access_in_leaf(Tree& t, std::uint64_t begin, std::uint64_t end, Kind kind, ConsMemo& readers_memo,
                        ConsMemo& frontier_memo);
    void depend_on_list(std::int32_t head);
    /// Adds p -> current once. The current task's first few edges are deduplicated by scanning
    /// them (they are in cache; a stamp per predecessor is a random access into a task-sized
    /// array); past kScan edges the stamps take over, set for the edges so far.
    void depend_on(std::uint32_t p) {
        if (p == current_) return;
        static constexpr std::size_t kScan = 8;
        if (!stamped_) {
            const std::size_t count = edges_.size() - task_edges_;
            if (count < kScan) {
                for (std::size_t k = task_edges_; k < edges_.size(); ++k)
                    if (edges_[k].first == p) return;
                edges_.emplace_back(p, current_);
                return;
            }
            // Allocated by the first task that needs it (most graphs never do).
            if (stamp_.empty()) stamp_.assign(tasks_, std::numeric_limits<std::uint32_t>::max());
            for (std::size_t k = task_edges_; k < edges_.size(); ++k) stamp_[edges_[k].first] = current_;
            stamped_ = true;
        }
        if (stamp_[p] != current_) {
            stamp_[p] = current_;
            edges_.emplace_back(p, current_);
        }
    }
    std::int32_t cons(std::uint32_t task, std::int32_t next) {
        if (next == kNil) return solo(task);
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
    std::int32_t single() const noexcept { return solo(current_); }
    void unite(std::uint32_t a, std::uint32_t b);

    std::vector<Tree> trees_;
    std::vector<Leaf> leaves_;
    std::vector<Inner> inners_;
    std::vector<std::int32_t> free_leaves_;
    std::vector<std::int32_t> free_inners_;
    std::size_t leaves_used_ = 0;  ///< leaves_[0, leaves_used_) are handed out (in a tree or free)
    std::size_t planned_leaves_ = 0;  ///< what plan_buffer() asked for since the last reset
    std::size_t inners_used_ = 0;  ///< likewise for inners_
    std::vector<ListNode> nodes_;
    std::uint32_t tasks_ = 0;
    std::vector<std::uint32_t> stamp_;
    std::vector<std::uint32_t> parent_;
    std::vector<Edge> edges_;
    std::vector<Segment> work_;
    std::array<Segment, kLeaf> leaf_work_;  ///< access_in_leaf's pieces
    std::vector<std::uint8_t> inside_;
    std::uint64_t work_count_ = 0;
    std::uint32_t current_ = 0;
    std::size_t task_edges_ = 0;  ///< first edge of the current task in edges_
    bool stamped_ = false;        ///< the current task's edges are deduplicated by stamp_
};

}  // namespace settee::runtime::detail
