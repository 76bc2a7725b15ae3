// runtime/src/dependency_inference.cpp — see dependency_inference.hpp for the design note.
#include "dependency_inference.hpp"

#include <algorithm>
#include <limits>
#include <numeric>

namespace settee::runtime::detail {

DependencyInference::DependencyInference(std::uint32_t tasks, std::uint32_t buffers)
    : segments_(buffers), stamp_(tasks, std::numeric_limits<std::uint32_t>::max()) {}

void DependencyInference::depend_on_list(std::int32_t head) {
    for (std::int32_t k = head; k >= 0; k = nodes_[static_cast<std::size_t>(k)].next)
        depend_on(nodes_[static_cast<std::size_t>(k)].task);
}

void DependencyInference::apply(Segment& s, Kind kind, ConsMemo& readers_memo, ConsMemo& frontier_memo) {
    switch (kind) {
        case Kind::read:
            depend_on_list(s.frontier);
            if (s.readers < 0 || nodes_[static_cast<std::size_t>(s.readers)].task != current_)
                s.readers = cons_memo(s.readers, readers_memo);
            return;
        case Kind::write:
            depend_on_list(s.readers >= 0 ? s.readers : s.frontier);
            s.frontier = single();
            s.readers = -1;
            s.acc_base = -1;
            s.open = false;
            return;
        case Kind::relaxed:
            if (s.open && s.readers < 0) {
                const std::uint32_t newest = nodes_[static_cast<std::size_t>(s.frontier)].task;
                if (newest == current_) return;  // this task already joined here
                depend_on_list(s.acc_base);
                unite(current_, newest);
                s.frontier = cons_memo(s.frontier, frontier_memo);
            } else {
                const std::int32_t base = s.readers >= 0 ? s.readers : s.frontier;
                depend_on_list(base);
                s.acc_base = base;
                s.frontier = single();
                s.readers = -1;
                s.open = true;
            }
            return;
    }
}

void DependencyInference::access(std::uint32_t buffer, std::uint64_t begin, std::uint64_t end, Access a,
                                 AccumulateOrder o) {
    const Kind kind = a == Access::read                                            ? Kind::read
                      : (a == Access::accumulate && o == AccumulateOrder::relaxed) ? Kind::relaxed
                                                                                   : Kind::write;
    ConsMemo readers_memo, frontier_memo;
    std::vector<Segment>& v = segments_[buffer];

    // Fast path: the whole range is exactly one existing segment (whole-buffer handles).
    auto first = std::partition_point(v.begin(), v.end(), [&](const Segment& s) { return s.end <= begin; });
    if (first != v.end() && first->begin == begin && first->end == end) {
        apply(*first, kind, readers_memo, frontier_memo);
        return;
    }

    // General case: rebuild the overlapped run of segments (plus one neighbour on each side, for
    // merging) as pieces split at begin and end, gaps filled with untouched segments.
    std::size_t i = static_cast<std::size_t>(first - v.begin());
    std::size_t j = i;
    while (j < v.size() && v[j].begin < end) ++j;
    const std::size_t lo = i > 0 ? i - 1 : i;
    const std::size_t hi = j < v.size() ? j + 1 : j;

    work_.clear();
    inside_.clear();
    auto push = [&](const Segment& s, bool inside) {
        work_.push_back(s);
        inside_.push_back(inside ? 1 : 0);
    };
    if (lo < i) push(v[lo], false);
    std::uint64_t pos = begin;
    for (std::size_t k = i; k < j; ++k) {
        Segment s = v[k];
        if (s.begin < begin) {
            Segment left = s;
            left.end = begin;
            push(left, false);
            s.begin = begin;
        }
        if (s.begin > pos) {
            Segment gap;
            gap.begin = pos;
            gap.end = s.begin;
            push(gap, true);
        }
        if (s.end > end) {
            Segment right = s;
            right.begin = end;
            s.end = end;
            push(s, true);
            push(right, false);
        } else {
            push(s, true);
        }
        pos = s.end;
    }
    if (pos < end) {
        // The gap after the last overlapped segment (there is no right remainder then).
        Segment gap;
        gap.begin = pos;
        gap.end = end;
        push(gap, true);
    }
    if (j < hi) push(v[j], false);

    for (std::size_t k = 0; k < work_.size(); ++k)
        if (inside_[k]) apply(work_[k], kind, readers_memo, frontier_memo);

    // Merge adjacent pieces with identical state.
    std::size_t out = 0;
    for (std::size_t k = 1; k < work_.size(); ++k) {
        if (work_[out].end == work_[k].begin && work_[out].same_state(work_[k]))
            work_[out].end = work_[k].end;
        else
            work_[++out] = work_[k];
    }
    work_.resize(out + 1);

    // Splice: v[lo, hi) becomes work_.
    const std::size_t old_len = hi - lo;
    if (work_.size() <= old_len) {
        std::copy(work_.begin(), work_.end(), v.begin() + static_cast<std::ptrdiff_t>(lo));
        v.erase(v.begin() + static_cast<std::ptrdiff_t>(lo + work_.size()),
                v.begin() + static_cast<std::ptrdiff_t>(hi));
    } else {
        std::copy(work_.begin(), work_.begin() + static_cast<std::ptrdiff_t>(old_len),
                  v.begin() + static_cast<std::ptrdiff_t>(lo));
        v.insert(v.begin() + static_cast<std::ptrdiff_t>(hi), work_.begin() + static_cast<std::ptrdiff_t>(old_len),
                 work_.end());
    }
}

void DependencyInference::unite(std::uint32_t a, std::uint32_t b) {
    if (parent_.empty()) {
        parent_.resize(stamp_.size());
        std::iota(parent_.begin(), parent_.end(), 0u);
    }
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b)
        parent_[b] = a;
    else
        parent_[a] = b;
}

std::uint32_t DependencyInference::find(std::uint32_t t) noexcept {
    while (parent_[t] != t) {
        parent_[t] = parent_[parent_[t]];
        t = parent_[t];
    }
    return t;
}

}  // namespace settee::runtime::detail
