// settee/sim/collision/box_tree.hpp — BoxTree, the bounding-volume hierarchy of one collision
// model over its element boxes, which the narrow phase queries for the elements near a box.
//
// Why a tree. The narrow phase tests a block of one model's elements against the other model.
// Scanning all of the other model's element boxes per block is linear in its size, and on SOFA's
// torus chain that scan (with the tests it feeds) is a quarter of all instructions. A single
// x-sorted order was tried in place of the scan and was slower: the y and z tests prune most
// candidates. A binary tree of boxes prunes on all three axes at once.
//
// Fixed topology, refit each step. The topology is built once (build()) from the rest boxes:
// the elements of a node are split at the median of their box centres along the axis where the
// centres spread most, down to leaves of at most `leaf_size` elements. Each step refit() only
// recomputes the node boxes bottom-up from the current element boxes, in one pass: nodes are
// stored so that every child comes after its parent. A deformed model keeps a valid tree (each
// node box still holds its elements' boxes), only a looser one; the structure never changes, so
// the step graph does not either, and the query's result never depends on the topology.
//
// The query's contract: query(q, margin, out) gives exactly the j with leaf box j near q
// (Aabb::near with `margin`), in ascending j: the brute-force scan's set and order. Pruning is
// exact because a node's box is the componentwise min / max of its children's, so a box near q
// has every ancestor near q (near() is monotone in both ends of the box, also after rounding).
// A NaN coordinate never rejects in near() (no comparison with NaN is true), and min / max would
// drop it, so a node over a box with one is made unbounded instead.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "settee/sim/collision/collision_model.hpp"

namespace settee::sim {

class BoxTree {
public:
    /// Elements per leaf at most: a leaf's elements are tested one by one, which is cheaper than
    /// another level of node tests below a few boxes.
    static constexpr std::uint32_t leaf_size = 4;

    /// The topology over `boxes` (and their boxes, as refit() would make them). Empty input
    /// gives an empty tree, whose queries find nothing.
    void build(std::span<const Aabb> boxes);
    /// The node boxes from `boxes`, which must be as many as at build().
    void refit(std::span<const Aabb> boxes);
    /// Sets `out` to every j with boxes[j].near(q, margin), ascending, where `boxes` are those
    /// of the last refit() or build().
    void query(const Aabb& q, double margin, std::span<const Aabb> boxes, std::vector<std::uint32_t>& out) const;
    /// False when no box can be near q (the root's box is not); true promises nothing more.
    [[nodiscard]] bool may_meet(const Aabb& q, double margin) const {
        return !nodes_.empty() && nodes_.front().box.near(q, margin);
    }

    [[nodiscard]] std::size_t size() const noexcept { return order_.size(); }
    [[nodiscard]] std::size_t node_count() const noexcept { return nodes_.size(); }

private:
    struct Node {
        Aabb box;
        // A leaf (count > 0): its elements are order_[first, first + count). An inner node
        // (count == 0): its children are nodes_[first] and nodes_[second].
        std::uint32_t first = 0, second = 0, count = 0;
    };
    std::uint32_t split(std::span<const Aabb> boxes, std::uint32_t begin, std::uint32_t end);

    std::vector<Node> nodes_;           // parents before children; nodes_[0] is the root
    std::vector<std::uint32_t> order_;  // element indices, grouped by leaf
    // No scratch here: narrow tasks of several pairs query one model's tree at once, so the
    // query keeps its stack on its own frame and writes only the caller's `out`.
};

}  // namespace settee::sim
