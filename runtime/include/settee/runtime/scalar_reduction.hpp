// settee/runtime/scalar_reduction.hpp — dot products, norms, maxima: many block tasks each
// producing a partial value, combined into one value whose bits do not depend on who ran what.
//
// Design note
// -----------
// Problem: a conjugate gradient iteration needs two dot products over 16 blocks, and its loop
// condition reads one of them. Summing partials as they arrive (an atomic add, a lock) gives
// bits that depend on the worker count and the timing; a hand-made partials buffer plus a serial
// combine task per product is boilerplate the loop_test used to carry.
//
// Shape: one task per block writes its partial into its own cache line; one combining task,
// after all of them, folds the partials in a fixed binary tree and writes the result:
//
//   partial 0  partial 1  partial 2  partial 3  partial 4      (blocks = 5)
//        \        /           \          /          |
//         c(p0,p1)             c(p2, c(p3,p4))      |          tree over [lo, hi): split at
//               \                 /                             mid = lo + (hi - lo) / 2, i.e.
//                 c( c(p0,p1), c(p2, c(p3,p4)) )                c(tree[lo,mid), tree[mid,hi))
//
// The tree depends on the number of blocks only, never on the worker count, the strategy or the
// order in which partials finish, so the result is bitwise the same on every executor. (It is
// not the bits of a left-to-right sum: a reference must fold in the same tree.)
//
// Visibility: the partial tasks write `partials()`'s ranges, the combining task reads them all
// and writes `result()`; a later task of the same graph that annotates `.read(r.result())` runs
// after the combine and may call value(). A loop condition (Graph::emit_loop) runs after each
// run of its body has completed, so it may call value() of a reduction in the body.
// finish(target) also stores the result into one element of a typed buffer whose storage is
// bound at run time (CompiledGraph::bind), for results that live in the caller's data.
//
//   ScalarReduction<double> pq(body, "p.q", 16);
//   for (std::uint32_t k = 0; k < 16; ++k)
//       pq.partial("dot", k, [&, k] { return dot(p.block(k), q.block(k)); })
//           .read(ph.block(k, 16)).read(qh.block(k, 16));
//   pq.finish();
//   body.emit("alpha", [&, pq] { alpha = rr / pq.value(); }).read(pq.result());
//
// Small fixed-size vectors: T = std::array<U, N> works with Sum, Max and Min (element-wise). A
// norm is a Sum of squares whose reader takes the square root.
//
// Hazards: value() of a reduction whose combine has not run in the caller's view (no
// annotation, another graph running) is a data race like any unannotated read.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "settee/runtime/graph.hpp"

namespace settee::runtime {

namespace detail {

template <class T>
struct IsStdArray : std::false_type {};
template <class U, std::size_t N>
struct IsStdArray<std::array<U, N>> : std::true_type {};

/// Applies `op` element-wise to std::arrays, directly to anything else.
template <class T, class Op>
T elementwise(const T& a, const T& b, Op op) {
    if constexpr (IsStdArray<T>::value) {
        T out{};
        for (std::size_t i = 0; i < a.size(); ++i) out[i] = elementwise(a[i], b[i], op);
        return out;
    } else {
        return op(a, b);
    }
}

}  // namespace detail

/// a + b (element-wise for std::array).
struct Sum {
    template <class T>
    T operator()(const T& a, const T& b) const {
        return detail::elementwise(a, b, [](const auto& x, const auto& y) { return x + y; });
    }
};
/// The larger (b when a < b, else a; element-wise for std::array).
struct Max {
    template <class T>
    T operator()(const T& a, const T& b) const {
        return detail::elementwise(a, b, [](const auto& x, const auto& y) { return x < y ? y : x; });
    }
};
/// The smaller (b when b < a, else a; element-wise for std::array).
struct Min {
    template <class T>
    T operator()(const T& a, const T& b) const {
        return detail::elementwise(a, b, [](const auto& x, const auto& y) { return y < x ? y : x; });
    }
};

/// A deterministic reduction of `blocks` partial values of T with `Combine` (see the file
/// comment). Emit one partial task per block with partial(), then finish(). Copies share the
/// result, so a copy captured in a loop condition or a later task reads the same value. Build
/// it from the thread that builds its Graph; value() from tasks ordered after the combine.
template <class T, class Combine = Sum>
class ScalarReduction {
public:
    /// `initial` is value() before the first combine has run.
    ScalarReduction(Graph& graph, std::string_view name, std::uint32_t blocks, T initial = T{}, Combine combine = {})
        : graph_(&graph), state_(std::make_shared<State>()) {
        State& s = *state_;
        s.name = name;
        if (blocks == 0) throw std::invalid_argument("ScalarReduction '" + s.name + "': blocks must be at least 1");
        s.blocks = blocks;
        s.cells = std::make_unique<Cell[]>(blocks);
        s.emitted.assign(blocks, false);
        s.result = std::move(initial);
        s.combine = std::move(combine);
        partials_ = graph.buffer(s.name + ".partials", blocks);
        result_ = graph.buffer(s.name, 1);
    }

    /// Emits the task computing the partial of `block`: fn() or fn(TaskContext&), returning
    /// something convertible to T. Returns its builder, to add what it reads. Each block once.
    template <class F>
    TaskBuilder partial(std::string_view task_name, std::uint32_t block, F&& fn) {
        State& s = *state_;
        if (s.finished) throw std::logic_error("ScalarReduction '" + s.name + "': partial() after finish()");
        if (block >= s.blocks)
            throw std::out_of_range("ScalarReduction '" + s.name + "': block " + std::to_string(block) + " of " +
                                    std::to_string(s.blocks));
        if (s.emitted[block])
            throw std::logic_error("ScalarReduction '" + s.name + "': block " + std::to_string(block) + " emitted twice");
        s.emitted[block] = true;
        using D = std::decay_t<F>;
        static_assert(std::is_invocable_v<D&> || std::is_invocable_v<D&, TaskContext&>,
                      "a partial is callable as f() or f(TaskContext&), returning the block's value");
        return graph_
            ->emit(task_name,
                   [state = state_, block, f = D(std::forward<F>(fn))](TaskContext& ctx) mutable {
                       if constexpr (std::is_invocable_v<D&, TaskContext&>)
                           state->cells[block].value = static_cast<T>(f(ctx));
                       else
                           state->cells[block].value = static_cast<T>(f());
                   })
            .write(partials_.sub(block, block + 1));
    }

    /// Emits the combining task (named after the reduction, category "reduction"); returns its
    /// builder. Throws std::logic_error naming the first block without a partial.
    TaskBuilder finish() { return finish_impl(DataHandle{}); }

    /// As finish(), and the combining task also stores the result into `target`: one element of
    /// a typed buffer of T (Graph::buffer<T>), resolved when the task runs (TaskContext::data),
    /// so the result lands in storage bound at run time. The task writes `target`.
    TaskBuilder finish(const DataHandle& target) {
        if (!target.valid() || target.size() != 1)
            throw std::invalid_argument("ScalarReduction '" + state_->name + "': the target must be one element");
        return finish_impl(target);
    }

    /// The result: written by the combining task; annotate `.read(result())` to read value().
    [[nodiscard]] DataHandle result() const noexcept { return result_; }
    /// The partials, one element per block.
    [[nodiscard]] DataHandle partials() const noexcept { return partials_; }
    /// The last combined value (or `initial`).
    [[nodiscard]] const T& value() const noexcept { return state_->result; }
    [[nodiscard]] std::uint32_t blocks() const noexcept { return state_->blocks; }
    [[nodiscard]] const std::string& name() const noexcept { return state_->name; }

private:
    TaskBuilder finish_impl(const DataHandle& target) {
        State& s = *state_;
        if (s.finished) throw std::logic_error("ScalarReduction '" + s.name + "': finish() twice");
        for (std::uint32_t b = 0; b < s.blocks; ++b)
            if (!s.emitted[b])
                throw std::logic_error("ScalarReduction '" + s.name + "': block " + std::to_string(b) + " has no partial");
        s.finished = true;
        TaskBuilder t = graph_->emit(s.name, [state = state_, target](TaskContext& ctx) {
            State& st = *state;
            st.result = fold(st, 0, st.blocks);
            if (target.valid()) ctx.data<T>(target)[0] = st.result;
        });
        t.category("reduction").read(partials_).write(result_);
        if (target.valid()) t.write(target);
        return t;
    }

    /// One partial per cache line: block tasks write theirs at the same time.
    struct alignas(64) Cell {
        T value{};
    };
    struct State {
        std::string name;
        std::uint32_t blocks = 0;
        std::unique_ptr<Cell[]> cells;
        std::vector<bool> emitted;  ///< build time only
        bool finished = false;
        T result{};
        Combine combine{};
    };

    /// The tree of the file comment over [lo, hi), hi > lo.
    static T fold(State& s, std::uint32_t lo, std::uint32_t hi) {
        if (hi - lo == 1) return s.cells[lo].value;
        const std::uint32_t mid = lo + (hi - lo) / 2;
        return s.combine(fold(s, lo, mid), fold(s, mid, hi));
    }

    Graph* graph_;
    std::shared_ptr<State> state_;
    DataHandle partials_;
    DataHandle result_;
};

}  // namespace settee::runtime
