// runtime/src/dependency_inference.cpp — see dependency_inference.hpp for the design note.
#include "dependency_inference.hpp"

#include <algorithm>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace settee::runtime::detail {

DependencyInference::DependencyInference(std::uint32_t tasks, std::uint32_t buffers, std::size_t accesses_hint)
    : trees_(buffers), tasks_(tasks) {
    // One-task lists are encoded as -2 - task, which must stay above kNoHead.
    if (tasks > static_cast<std::uint32_t>(std::numeric_limits<std::int32_t>::max()) - 2)
        throw std::length_error("dependency inference: too many tasks");
    for (std::uint32_t b = 0; b < buffers; ++b) trees_[b].id = static_cast<std::int32_t>(b);
    // Reserving only maps address space: pages are touched as the pools fill.
    nodes_.reserve(accesses_hint);
    edges_.reserve(accesses_hint);
}

void DependencyInference::reset(std::uint32_t tasks, std::uint32_t buffers, std::size_t accesses_hint) {
    std::vector<Tree> trees = std::move(trees_);
    std::vector<Leaf> leaves = std::move(leaves_);
    std::vector<Inner> inners = std::move(inners_);
    std::vector<ListNode> nodes = std::move(nodes_);
    std::vector<Edge> edges = std::move(edges_);
    // Everything else as new; the constructor's reservations are made with the kept capacity.
    *this = DependencyInference(tasks, 0, 0);
    trees.clear();
    trees.resize(buffers);
    for (std::uint32_t b = 0; b < buffers; ++b) trees[b].id = static_cast<std::int32_t>(b);
    trees_ = std::move(trees);
    // The nodes stay constructed: new_leaf() and new_inner() hand them out again from index 0
    // and reset only their headers (a leaf is 32 segments, about 1 KiB, which a fresh
    // construction would write for every buffer of every compile).
    leaves_ = std::move(leaves);
    inners_ = std::move(inners);
    nodes.clear();
    nodes.reserve(accesses_hint);
    nodes_ = std::move(nodes);
    edges.clear();
    edges.reserve(accesses_hint);
    edges_ = std::move(edges);
}

void DependencyInference::plan_buffer(std::uint32_t buffer, std::uint64_t size, std::size_t accesses,
                                      bool elements_only) {
    // Below a few leaves' worth the tree is as cheap as either table.
    if (accesses < 2 * kLeaf) return;
    Tree& t = trees_[buffer];
    if (elements_only && size <= 8 * static_cast<std::uint64_t>(accesses)) {
        t.elements.resize(static_cast<std::size_t>(size));
        return;
    }
    // Leaves for about half-full leaves of one new segment per access (planned before any
    // access, so growing the empty pool only costs an allocation).
    planned_leaves_ += accesses / (kLeaf / 2);  // reserved with the trees (reserve_trees)
    // At most about two entries per access: the table stays proportional to the annotations.
    unsigned shift = 0;
    while ((size >> shift) > 2 * accesses) ++shift;
    t.shift = shift;
    t.hint.assign(static_cast<std::size_t>(((size - 1) >> shift) + 1), -1);
}

// ---- the segment tree ------------------------------------------------------------------------

std::int32_t DependencyInference::new_leaf(std::int32_t owner) {
    std::int32_t k;
    if (!free_leaves_.empty()) {
        k = free_leaves_.back();
        free_leaves_.pop_back();
    } else {
        if (leaves_used_ == leaves_.size()) leaves_.emplace_back();
        k = static_cast<std::int32_t>(leaves_used_++);
    }
    Leaf& l = leaves_[static_cast<std::size_t>(k)];
    l.n = 0;
    l.prev = l.next = l.parent = -1;
    l.owner = owner;
    return k;
}

std::int32_t DependencyInference::new_inner() {
    if (!free_inners_.empty()) {
        const std::int32_t k = free_inners_.back();
        free_inners_.pop_back();
        Inner& in = inners_[static_cast<std::size_t>(k)];
        in.n = 0;
        in.parent = -1;
        return k;
    }
    if (inners_used_ == inners_.size()) inners_.emplace_back();
    Inner& in = inners_[inners_used_];
    in.n = 0;
    in.parent = -1;
    in.leaf_children = true;
    return static_cast<std::int32_t>(inners_used_++);
}

namespace {

/// Cuts overlapped segment `s` at [begin, end) into pieces for `push(piece, inside)`: its part
/// before `begin` (outside), the untouched gap from `pos` up to it (inside), its part within
/// (inside) and its part after `end` (outside); `pos` moves to the end of the part within.
/// Shared by the one-leaf and the general path, so both cut (and then apply) identically.
template <class Seg, class Push>
void cut_piece(Seg s, std::uint64_t begin, std::uint64_t end, std::uint64_t& pos, Push& push) {
    if (s.begin < begin) {
        Seg left = s;
        left.end = begin;
        push(left, false);
        s.begin = begin;
    }
    if (s.begin > pos) {
        Seg gap;
        gap.begin = pos;
        gap.end = s.begin;
        push(gap, true);
    }
    if (s.end > end) {
        Seg right = s;
        right.begin = end;
        s.end = end;
        push(s, true);
        push(right, false);
    } else {
        push(s, true);
    }
    pos = s.end;
}

/// The gap after the last overlapped segment, up to `end` (there is no right remainder then).
template <class Seg, class Push>
void close_pieces(std::uint64_t pos, std::uint64_t end, Push& push) {
    if (pos < end) {
        Seg gap;
        gap.begin = pos;
        gap.end = end;
        push(gap, true);
    }
}

/// Merges adjacent pieces of identical state in place; returns how many remain (m > 0).
template <class Seg>
std::size_t merge_pieces(Seg* piece, std::size_t m) {
    std::size_t out = 0;
    for (std::size_t p = 1; p < m; ++p) {
        if (piece[out].end == piece[p].begin && piece[out].same_state(piece[p]))
            piece[out].end = piece[p].end;
        else
            piece[++out] = piece[p];
    }
    return out + 1;
}
template <class Node>
std::int32_t child_index(const Node& in, std::int32_t child) {
    std::int32_t c = 0;
    while (in.child[c] != child) ++c;
    return c;
}
}  // namespace

DependencyInference::Cursor DependencyInference::lookup(Tree& t, std::uint64_t x) {
    if (t.root < 0) return {};
    std::int32_t* const hint = t.hint.empty() ? nullptr : &t.hint[static_cast<std::size_t>(x >> t.shift)];
    const auto in_leaf = [&](std::int32_t k) {
        const Leaf& l = leaves_[static_cast<std::size_t>(k)];
        // Branch-free binary search for the first segment ending after x (n <= kLeaf).
        const Segment* base = l.seg;
        for (std::int32_t len = l.n; len > 1;) {
            const std::int32_t half = len / 2;
            base = base[half - 1].end <= x ? base + half : base;
            len -= half;
        }
        auto idx = static_cast<std::int32_t>(base - l.seg);
        idx += (idx < l.n && base->end <= x) ? 1 : 0;
        ++work_count_;
        t.finger = k;
        if (hint) *hint = k;
        if (idx == l.n && l.next >= 0) return Cursor{l.next, 0};
        return Cursor{k, idx};
    };
    // A leaf of this tree answers when x is within it, or just past it and before the next
    // leaf's first segment ends (segments of earlier leaves all end at or before this leaf's
    // first begin).
    for (const std::int32_t f : {hint ? *hint : -1, t.finger, t.last}) {
        if (f < 0) continue;
        const Leaf& l = leaves_[static_cast<std::size_t>(f)];
        if (l.owner != t.id || l.seg[0].begin > x) continue;
        if (x < l.seg[l.n - 1].end) return in_leaf(f);
        if (l.next < 0) {
            t.finger = f;
            return {f, l.n};
        }
        if (leaves_[static_cast<std::size_t>(l.next)].seg[0].end > x) {
            t.finger = l.next;
            return {l.next, 0};
        }
    }
    std::int32_t node = t.root;
    bool leaf = t.root_is_leaf;
    while (!leaf) {
        const Inner& in = inners_[static_cast<std::size_t>(node)];
        // The last child whose smallest begin is <= x (the first child when none is): the
        // number of keys 1..n-1 that are <= x, branch-free.
        const std::uint64_t* base = in.key + 1;
        std::int32_t len = in.n - 1;
        while (len > 1) {
            const std::int32_t half = len / 2;
            base = base[half - 1] <= x ? base + half : base;
            len -= half;
        }
        auto c = static_cast<std::int32_t>(base - (in.key + 1));
        c += (len == 1 && *base <= x) ? 1 : 0;
        ++work_count_;
        leaf = in.leaf_children;
        node = in.child[c];
    }
    return in_leaf(node);
}

bool DependencyInference::prev(Cursor& c) const noexcept {
    if (c.leaf < 0) return false;
    if (c.idx > 0) {
        --c.idx;
        return true;
    }
    const std::int32_t p = leaves_[static_cast<std::size_t>(c.leaf)].prev;
    if (p < 0) return false;
    c = {p, leaves_[static_cast<std::size_t>(p)].n - 1};
    return true;
}

DependencyInference::Cursor DependencyInference::next(Cursor c) const noexcept {
    const Leaf& l = leaves_[static_cast<std::size_t>(c.leaf)];
    ++c.idx;
    if (c.idx >= l.n && l.next >= 0) return {l.next, 0};
    return c;
}

void DependencyInference::fix_key(std::int32_t node, bool is_leaf, std::uint64_t key) {
    for (std::int32_t p = parent_of(node, is_leaf); p >= 0;) {
        Inner& in = inners_[static_cast<std::size_t>(p)];
        const std::int32_t c = child_index(in, node);
        work_count_ += 1;
        in.key[c] = key;
        if (c != 0) return;
        node = p;
        p = in.parent;
    }
}

void DependencyInference::set(Cursor c, const Segment& s) {
    Segment& d = seg(c);
    const bool new_first = c.idx == 0 && d.begin != s.begin;
    d = s;
    ++work_count_;
    if (new_first) fix_key(c.leaf, true, s.begin);
}

void DependencyInference::insert_child(Tree& t, std::int32_t parent, std::int32_t after, std::int32_t child,
                                       std::uint64_t key) {
    auto put = [&](std::int32_t p, std::int32_t pos) {
        Inner& in = inners_[static_cast<std::size_t>(p)];
        std::copy_backward(in.key + pos, in.key + in.n, in.key + in.n + 1);
        std::copy_backward(in.child + pos, in.child + in.n, in.child + in.n + 1);
        work_count_ += static_cast<std::uint64_t>(in.n - pos) + 1;
        in.key[pos] = key;
        in.child[pos] = child;
        ++in.n;
        parent_of(child, in.leaf_children) = p;
    };
    std::int32_t pos = child_index(inners_[static_cast<std::size_t>(parent)], after) + 1;
    if (inners_[static_cast<std::size_t>(parent)].n < kInner) {
        put(parent, pos);
        return;
    }
    // Split: the upper half (or, when appending at the end, nothing) moves to a new sibling.
    const std::int32_t q = new_inner();
    Inner& a = inners_[static_cast<std::size_t>(parent)];
    Inner& b = inners_[static_cast<std::size_t>(q)];
    const std::int32_t h = pos == kInner ? kInner : kInner / 2;
    b.leaf_children = a.leaf_children;
    b.n = a.n - h;
    std::copy(a.key + h, a.key + a.n, b.key);
    std::copy(a.child + h, a.child + a.n, b.child);
    for (std::int32_t k = 0; k < b.n; ++k) parent_of(b.child[k], b.leaf_children) = q;
    work_count_ += static_cast<std::uint64_t>(b.n);
    a.n = h;
    if (pos >= h)
        put(q, pos - h);
    else
        put(parent, pos);
    const std::uint64_t qkey = inners_[static_cast<std::size_t>(q)].key[0];
    const std::int32_t grand = inners_[static_cast<std::size_t>(parent)].parent;
    if (grand >= 0) {
        insert_child(t, grand, parent, q, qkey);
    } else {
        const std::int32_t r = new_inner();
        Inner& root = inners_[static_cast<std::size_t>(r)];
        root.leaf_children = false;
        root.n = 2;
        root.key[0] = inners_[static_cast<std::size_t>(parent)].key[0];
        root.child[0] = parent;
        root.key[1] = qkey;
        root.child[1] = q;
        inners_[static_cast<std::size_t>(parent)].parent = r;
        inners_[static_cast<std::size_t>(q)].parent = r;
        t.root = r;
        t.root_is_leaf = false;
    }
}

void DependencyInference::remove_child(Tree& t, std::int32_t parent, std::int32_t child) {
    Inner& in = inners_[static_cast<std::size_t>(parent)];
    const std::int32_t c = child_index(in, child);
    std::copy(in.key + c + 1, in.key + in.n, in.key + c);
    std::copy(in.child + c + 1, in.child + in.n, in.child + c);
    work_count_ += static_cast<std::uint64_t>(in.n - c);
    --in.n;
    if (in.n == 0) {
        if (in.parent < 0)
            t.root = -1;
        else
            remove_child(t, in.parent, parent);
        free_inners_.push_back(parent);
        return;
    }
    if (c == 0) fix_key(parent, false, in.key[0]);
    if (in.parent < 0 && in.n == 1) {
        // A root with one child: the child becomes the root.
        t.root = in.child[0];
        t.root_is_leaf = in.leaf_children;
        parent_of(t.root, t.root_is_leaf) = -1;
        free_inners_.push_back(parent);
    }
}

DependencyInference::Cursor DependencyInference::insert(Tree& t, Cursor c, const Segment& s) {
    if (t.root < 0) {
        const std::int32_t k = new_leaf(t.id);
        Leaf& l = leaves_[static_cast<std::size_t>(k)];
        l.seg[0] = s;
        l.n = 1;
        t.root = t.last = t.finger = k;
        t.root_is_leaf = true;
        ++work_count_;
        return {k, 0};
    }
    std::int32_t target = c.leaf;
    std::int32_t i = c.idx;
    std::int32_t right = -1;
    if (leaves_[static_cast<std::size_t>(target)].n == kLeaf) {
        // Split: the upper half (or, when appending at the very end, nothing) moves to a new
        // right sibling, linked into the parent once it holds its first segment.
        right = new_leaf(t.id);
        Leaf& l = leaves_[static_cast<std::size_t>(c.leaf)];
        Leaf& r = leaves_[static_cast<std::size_t>(right)];
        const std::int32_t h = i == kLeaf ? kLeaf : kLeaf / 2;
        std::copy(l.seg + h, l.seg + l.n, r.seg);
        r.n = l.n - h;
        l.n = h;
        work_count_ += static_cast<std::uint64_t>(r.n);
        r.prev = c.leaf;
        r.next = l.next;
        if (l.next >= 0)
            leaves_[static_cast<std::size_t>(l.next)].prev = right;
        else
            t.last = right;
        l.next = right;
        if (i >= h) {
            target = right;
            i -= h;
        }
    }
    Leaf& l = leaves_[static_cast<std::size_t>(target)];
    std::copy_backward(l.seg + i, l.seg + l.n, l.seg + l.n + 1);
    work_count_ += static_cast<std::uint64_t>(l.n - i) + 1;
    l.seg[i] = s;
    ++l.n;
    if (i == 0) fix_key(target, true, s.begin);  // no-op for a right sibling not linked yet
    if (right >= 0) {
        const std::uint64_t key = leaves_[static_cast<std::size_t>(right)].seg[0].begin;
        const std::int32_t p = leaves_[static_cast<std::size_t>(c.leaf)].parent;
        if (p >= 0) {
            insert_child(t, p, c.leaf, right, key);
        } else {
            const std::int32_t root = new_inner();
            Inner& in = inners_[static_cast<std::size_t>(root)];
            in.leaf_children = true;
            in.n = 2;
            in.key[0] = leaves_[static_cast<std::size_t>(c.leaf)].seg[0].begin;
            in.child[0] = c.leaf;
            in.key[1] = key;
            in.child[1] = right;
            leaves_[static_cast<std::size_t>(c.leaf)].parent = root;
            leaves_[static_cast<std::size_t>(right)].parent = root;
            t.root = root;
            t.root_is_leaf = false;
        }
    }
    return {target, i};
}

DependencyInference::Cursor DependencyInference::erase(Tree& t, Cursor c) {
    Leaf& l = leaves_[static_cast<std::size_t>(c.leaf)];
    std::copy(l.seg + c.idx + 1, l.seg + l.n, l.seg + c.idx);
    work_count_ += static_cast<std::uint64_t>(l.n - c.idx);
    --l.n;
    if (l.n == 0) {
        const std::int32_t prev = l.prev, next = l.next;
        if (prev >= 0) leaves_[static_cast<std::size_t>(prev)].next = next;
        if (next >= 0)
            leaves_[static_cast<std::size_t>(next)].prev = prev;
        else
            t.last = prev;
        if (t.finger == c.leaf) t.finger = -1;
        if (l.parent < 0)
            t.root = -1;
        else
            remove_child(t, l.parent, c.leaf);
        l.owner = -1;  // a hint may still name it
        free_leaves_.push_back(c.leaf);
        if (next >= 0) return {next, 0};
        if (prev >= 0) return {prev, leaves_[static_cast<std::size_t>(prev)].n};
        return {};
    }
    if (c.idx == 0) fix_key(c.leaf, true, l.seg[0].begin);
    if (c.idx == l.n && l.next >= 0) return {l.next, 0};
    return c;
}

std::vector<std::pair<std::uint64_t, std::uint64_t>> DependencyInference::segments(std::uint32_t buffer) const {
    std::vector<std::pair<std::uint64_t, std::uint64_t>> out;
    const Tree& t = trees_[buffer];
    for (std::size_t x = 0; x < t.elements.size(); ++x)
        if (t.elements[x].frontier != kNil || t.elements[x].readers != kNil) out.emplace_back(x, x + 1);
    if (t.root < 0) return out;
    std::int32_t node = t.root;
    for (bool leaf = t.root_is_leaf; !leaf;) {
        const Inner& in = inners_[static_cast<std::size_t>(node)];
        leaf = in.leaf_children;
        node = in.child[0];
    }
    for (; node >= 0; node = leaves_[static_cast<std::size_t>(node)].next) {
        const Leaf& l = leaves_[static_cast<std::size_t>(node)];
        for (std::int32_t k = 0; k < l.n; ++k) out.emplace_back(l.seg[k].begin, l.seg[k].end);
    }
    return out;
}

// ---- the rules -------------------------------------------------------------------------------

void DependencyInference::depend_on_list(std::int32_t head) {
    for (std::int32_t k = head; k != kNil;) {
        if (k < kNil) {  // a one-task list, inline
            depend_on(solo_task(k));
            return;
        }
        const ListNode& node = nodes_[static_cast<std::size_t>(k)];
        depend_on(node.task);
        k = node.next;
    }
}

template <class State>
void DependencyInference::apply(State& s, Kind kind, ConsMemo& readers_memo, ConsMemo& frontier_memo) {
    switch (kind) {
        case Kind::read:
            depend_on_list(s.frontier);
            if (s.readers == kNil || head_task(s.readers) != current_)
                s.readers = cons_memo(s.readers, readers_memo);
            return;
        case Kind::write:
            depend_on_list(s.readers != kNil ? s.readers : s.frontier);
            s.frontier = single();
            s.readers = -1;
            s.acc_base = -1;
            s.open = false;
            return;
        case Kind::relaxed:
            if (s.open && s.readers == kNil) {
                const std::uint32_t newest = head_task(s.frontier);
                if (newest == current_) return;  // this task already joined here
                depend_on_list(s.acc_base);
                unite(current_, newest);
                s.frontier = cons_memo(s.frontier, frontier_memo);
            } else {
                const std::int32_t base = s.readers != kNil ? s.readers : s.frontier;
                depend_on_list(base);
                s.acc_base = base;
                s.frontier = single();
                s.readers = -1;
                s.open = true;
            }
            return;
    }
}

bool DependencyInference::access_in_leaf(Tree& t, std::uint64_t begin, std::uint64_t end, Kind kind,
                                         ConsMemo& readers_memo, ConsMemo& frontier_memo) {
    Leaf& l = leaves_[static_cast<std::size_t>(t.root)];
    Segment* const seg = l.seg;
    const std::int32_t n = l.n;
    // [i0, i1): the segments overlapping [begin, end).
    std::int32_t i0 = 0;
    while (i0 < n && seg[i0].end <= begin) ++i0;
    std::int32_t i1 = i0;
    std::int32_t gaps = 0;
    std::uint64_t pos = begin;
    for (; i1 < n && seg[i1].begin < end; ++i1) {
        gaps += seg[i1].begin > pos ? 1 : 0;
        pos = seg[i1].end;
    }
    gaps += pos < end ? 1 : 0;
    if (gaps == 0 && i1 == i0 + 1 && seg[i0].begin == begin && seg[i0].end == end) {
        work_count_ += static_cast<std::uint64_t>(i1 + 1);
        apply(seg[i0], kind, readers_memo, frontier_memo);
        return true;
    }
    // The rewritten run [lo, hi): the overlapped segments and one neighbour on each side.
    const std::int32_t lo = i0 > 0 ? i0 - 1 : 0;
    const std::int32_t hi = i1 < n ? i1 + 1 : n;
    const bool split_left = i1 > i0 && seg[i0].begin < begin;
    const bool split_right = i1 > i0 && seg[i1 - 1].end > end;
    const std::int32_t pieces = (hi - lo) + gaps + (split_left ? 1 : 0) + (split_right ? 1 : 0);
    if (n - (hi - lo) + pieces > kLeaf) return false;  // the general path counts its own work
    work_count_ += static_cast<std::uint64_t>(i1 + 1);

    // pieces <= kLeaf from here on. The buffer is a member: a local Segment array would be
    // constructed (written) on every access.
    Segment* const piece = leaf_work_.data();
    bool inside[kLeaf];
    std::int32_t m = 0;
    const auto push = [&](const Segment& s, bool in) {
        piece[m] = s;
        inside[m++] = in;
    };
    if (lo < i0) push(seg[lo], false);
    pos = begin;
    for (std::int32_t k = i0; k < i1; ++k) cut_piece(seg[k], begin, end, pos, push);
    close_pieces<Segment>(pos, end, push);
    if (i1 < hi) push(seg[i1], false);

    for (std::int32_t p = 0; p < m; ++p)
        if (inside[p]) apply(piece[p], kind, readers_memo, frontier_memo);
    const auto out = static_cast<std::int32_t>(merge_pieces(piece, static_cast<std::size_t>(m)));
    // The tail after the run moves once, then the merged pieces are copied in.
    const std::int32_t shift = out - (hi - lo);
    if (shift > 0)
        std::copy_backward(seg + hi, seg + n, seg + n + shift);
    else if (shift < 0)
        std::copy(seg + hi, seg + n, seg + hi + shift);
    std::copy(piece, piece + out, seg + lo);
    l.n = n + shift;
    work_count_ += static_cast<std::uint64_t>(m + (n - hi));
    return true;
}

void DependencyInference::access(std::uint32_t buffer, std::uint64_t begin, std::uint64_t end, Access a,
                                 AccumulateOrder o) {
    const Kind kind = a == Access::read                                            ? Kind::read
                      : (a == Access::accumulate && o == AccumulateOrder::relaxed) ? Kind::relaxed
                                                                                   : Kind::write;
    ConsMemo readers_memo, frontier_memo;
    Tree& t = trees_[buffer];
    if (!t.elements.empty()) {
        for (std::uint64_t x = begin; x < end; ++x)
            apply(t.elements[static_cast<std::size_t>(x)], kind, readers_memo, frontier_memo);
        work_count_ += end - begin;
        return;
    }

    if (t.root >= 0 && t.root_is_leaf && access_in_leaf(t, begin, end, kind, readers_memo, frontier_memo)) return;

    // Fast path: the whole range is exactly one existing segment (whole-buffer handles, and
    // elements accessed again).
    const Cursor first = lookup(t, begin);
    const bool past = at_end(first);
    if (!past) {
        Segment& s = seg(first);
        if (s.begin == begin && s.end == end) {
            apply(s, kind, readers_memo, frontier_memo);
            return;
        }
    }
    Cursor before = first;
    const bool has_before = prev(before);

    // Fast path: the range is untouched so far (a new element): one new segment, merged into a
    // neighbour when the states agree (the same task writing adjacent ranges).
    if (past || seg(first).begin >= end) {
        Segment s;
        s.begin = begin;
        s.end = end;
        apply(s, kind, readers_memo, frontier_memo);
        ++work_count_;
        const bool join_before = has_before && seg(before).end == begin && seg(before).same_state(s);
        const bool join_after = !past && seg(first).begin == end && seg(first).same_state(s);
        if (join_before && join_after) {
            seg(before).end = seg(first).end;  // an end is not a key
            erase(t, first);
        } else if (join_before) {
            seg(before).end = end;
        } else if (join_after) {
            s.end = seg(first).end;
            set(first, s);
        } else {
            insert(t, first, s);
        }
        return;
    }

    // General case: the overlapped run of segments, plus one neighbour on each side (for
    // merging), becomes pieces split at begin and end, gaps filled with untouched segments.
    work_.clear();
    inside_.clear();
    auto push = [&](const Segment& s, bool inside) {
        work_.push_back(s);
        inside_.push_back(inside ? 1 : 0);
    };
    Cursor start = first;
    std::size_t old_len = 0;
    if (has_before) {
        start = before;
        push(seg(start), false);
        ++old_len;
    }
    std::uint64_t pos = begin;
    Cursor k = first;
    for (; !at_end(k) && seg(k).begin < end; k = next(k)) {
        ++old_len;
        cut_piece(seg(k), begin, end, pos, push);
    }
    close_pieces<Segment>(pos, end, push);
    if (!at_end(k)) {
        push(seg(k), false);
        ++old_len;
    }
    work_count_ += work_.size();

    for (std::size_t p = 0; p < work_.size(); ++p)
        if (inside_[p]) apply(work_[p], kind, readers_memo, frontier_memo);

    work_.resize(merge_pieces(work_.data(), work_.size()));

    // Write back: the old run from `start` is overwritten, then the surplus inserted or erased.
    Cursor w = start;
    const std::size_t common = std::min(old_len, work_.size());
    for (std::size_t p = 0; p < common; ++p) {
        set(w, work_[p]);
        w = next(w);
    }
    for (std::size_t p = common; p < work_.size(); ++p) w = next(insert(t, w, work_[p]));
    for (std::size_t p = work_.size(); p < old_len; ++p) w = erase(t, w);
}

void DependencyInference::unite(std::uint32_t a, std::uint32_t b) {
    if (parent_.empty()) {
        parent_.resize(tasks_);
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
