// BoxTree (box_tree.hpp): a median split on the centres' widest axis at build, a reverse pass
// over the nodes at refit, a stack walk at query.
#include "settee/sim/collision/box_tree.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace settee::sim {

namespace {

/// The box holding `a` and `b`; unbounded when either has a NaN coordinate, so that a box that
/// near() accepts against anything keeps its ancestors accepting too.
Aabb box_join(const Aabb& a, const Aabb& b) {
    Aabb u;
    for (int k = 0; k < 3; ++k) {
        if (std::isnan(a.min[k]) || std::isnan(a.max[k]) || std::isnan(b.min[k]) || std::isnan(b.max[k])) {
            u.min.setConstant(-std::numeric_limits<double>::infinity());
            u.max.setConstant(std::numeric_limits<double>::infinity());
            return u;
        }
        u.min[k] = std::min(a.min[k], b.min[k]);
        u.max[k] = std::max(a.max[k], b.max[k]);
    }
    return u;
}

/// Twice the centre of `b` on axis k; 0 for a NaN (the sort needs a strict weak order; the
/// topology only affects speed, never which boxes a query finds).
double box_centre2(const Aabb& b, int k) {
    const double c = b.min[k] + b.max[k];
    return std::isnan(c) ? 0.0 : c;
}

}  // namespace

void BoxTree::build(std::span<const Aabb> boxes) {
    nodes_.clear();
    order_.resize(boxes.size());
    for (std::uint32_t j = 0; j < order_.size(); ++j) order_[j] = j;
    if (boxes.empty()) return;
    // A binary tree over n elements in leaves of 1 to leaf_size has fewer than 2n nodes.
    nodes_.reserve(2 * ((boxes.size() + leaf_size - 1) / leaf_size));
    split(boxes, 0, static_cast<std::uint32_t>(boxes.size()));
    refit(boxes);
}

std::uint32_t BoxTree::split(std::span<const Aabb> boxes, std::uint32_t begin, std::uint32_t end) {
    const auto at = static_cast<std::uint32_t>(nodes_.size());
    nodes_.emplace_back();
    if (end - begin <= leaf_size) {
        nodes_[at].first = begin;
        nodes_[at].count = end - begin;
        return at;
    }
    std::array<double, 3> lo{}, hi{};
    lo.fill(std::numeric_limits<double>::infinity());
    hi.fill(-std::numeric_limits<double>::infinity());
    for (std::uint32_t i = begin; i < end; ++i)
        for (int k = 0; k < 3; ++k) {
            const double c = box_centre2(boxes[order_[i]], k);
            lo[k] = std::min(lo[k], c);
            hi[k] = std::max(hi[k], c);
        }
    int axis = 0;
    for (int k = 1; k < 3; ++k)
        if (hi[k] - lo[k] > hi[axis] - lo[axis]) axis = k;
    // The median by centre, ties by index: equal centres (identical boxes) still halve.
    const std::uint32_t mid = begin + (end - begin) / 2;
    std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                     [&](std::uint32_t a, std::uint32_t b) {
                         const double ca = box_centre2(boxes[a], axis), cb = box_centre2(boxes[b], axis);
                         return ca < cb || (ca == cb && a < b);
                     });
    const std::uint32_t left = split(boxes, begin, mid);
    const std::uint32_t right = split(boxes, mid, end);
    nodes_[at].first = left;
    nodes_[at].second = right;
    return at;
}

void BoxTree::refit(std::span<const Aabb> boxes) {
    // Children come after their parent, so a reverse pass sees both children of a node first.
    for (std::size_t n = nodes_.size(); n-- > 0;) {
        Node& node = nodes_[n];
        if (node.count > 0) {
            Aabb b = boxes[order_[node.first]];
            for (std::uint32_t i = 1; i < node.count; ++i) b = box_join(b, boxes[order_[node.first + i]]);
            // box_join() of one box alone: a lone NaN box must be unbounded too.
            node.box = box_join(b, b);
        } else {
            node.box = box_join(nodes_[node.first].box, nodes_[node.second].box);
        }
    }
}

void BoxTree::query(const Aabb& q, double margin, std::span<const Aabb> boxes, std::vector<std::uint32_t>& out) const {
    out.clear();
    if (nodes_.empty()) return;
    // A median split halves the elements at each level: the depth is below 33 for any 32-bit
    // count, and the stack holds at most one pending sibling per level.
    std::array<std::uint32_t, 64> stack{};
    std::size_t top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& node = nodes_[stack[--top]];
        if (!node.box.near(q, margin)) continue;
        if (node.count > 0) {
            for (std::uint32_t i = 0; i < node.count; ++i) {
                const std::uint32_t j = order_[node.first + i];
                if (boxes[j].near(q, margin)) out.push_back(j);
            }
            continue;
        }
        stack[top++] = node.second;
        stack[top++] = node.first;
    }
    // The tree's order is spatial; the narrow phase tests in element order (the response keeps
    // the first of equally close contacts, so the order is part of the result).
    std::sort(out.begin(), out.end());
}

}  // namespace settee::sim
