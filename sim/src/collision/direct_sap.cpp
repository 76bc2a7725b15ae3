// SweepAndPrune (direct_sap.hpp): sort by lower end on the axis of greatest spread, sweep, then
// the exact box test on what the sweep keeps.
#include "settee/sim/collision/direct_sap.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace settee::sim {

namespace {

bool finite(const Aabb& b) {
    for (int k = 0; k < 3; ++k)
        if (!std::isfinite(b.min[k]) || !std::isfinite(b.max[k])) return false;
    return true;
}

}  // namespace

void SweepAndPrune::find_pairs(std::span<const Aabb> boxes, double margin, std::vector<Pair>& out) {
    out.clear();
    order_.clear();
    loose_.clear();
    for (std::uint32_t i = 0; i < boxes.size(); ++i) (finite(boxes[i]) ? order_ : loose_).push_back(i);

    // The axis along which the centres spread most: the sweep keeps fewest pairs there. Empty
    // boxes (min > max, models without elements) take part with a centre at 0, which only
    // costs candidates, never pairs. Ties go to the lower axis.
    std::array<double, 3> mean{0, 0, 0}, var{0, 0, 0};
    for (const std::uint32_t i : order_)
        for (int k = 0; k < 3; ++k) mean[k] += 0.5 * (boxes[i].min[k] + boxes[i].max[k]);
    const double n = order_.empty() ? 1.0 : static_cast<double>(order_.size());
    for (int k = 0; k < 3; ++k) mean[k] /= n;
    for (const std::uint32_t i : order_)
        for (int k = 0; k < 3; ++k) {
            const double d = 0.5 * (boxes[i].min[k] + boxes[i].max[k]) - mean[k];
            var[k] += d * d;
        }
    axis_ = 0;
    for (int k = 1; k < 3; ++k)
        if (var[k] > var[axis_]) axis_ = k;
    const int a = axis_;

    std::sort(order_.begin(), order_.end(), [&](std::uint32_t x, std::uint32_t y) {
        return boxes[x].min[a] < boxes[y].min[a] || (boxes[x].min[a] == boxes[y].min[a] && x < y);
    });
    // For p before q in that order, lower(q) >= lower(p); once lower(q) - margin > upper(p) the
    // same holds for every later q (subtraction rounds monotonically), and near() fails on this
    // axis for all of them.
    for (std::size_t p = 0; p < order_.size(); ++p) {
        const Aabb& bp = boxes[order_[p]];
        for (std::size_t q = p + 1; q < order_.size(); ++q) {
            const Aabb& bq = boxes[order_[q]];
            if (bq.min[a] - margin > bp.max[a]) break;
            if (bp.near(bq, margin)) out.emplace_back(std::min(order_[p], order_[q]), std::max(order_[p], order_[q]));
        }
    }
    // Boxes with NaN or infinite ends: whatever near() says of them, as the double loop would.
    for (std::size_t l = 0; l < loose_.size(); ++l)
        for (std::uint32_t j = 0; j < boxes.size(); ++j) {
            const std::uint32_t i = loose_[l];
            if (j == i || (!finite(boxes[j]) && j < i)) continue;  // a loose pair once
            if (boxes[i].near(boxes[j], margin)) out.emplace_back(std::min(i, j), std::max(i, j));
        }
    std::sort(out.begin(), out.end());
}

}  // namespace settee::sim
