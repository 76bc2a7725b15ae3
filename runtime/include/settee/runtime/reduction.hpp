// settee/runtime/reduction.hpp — many tasks adding into one range at the same time, with a
// result that is bitwise the same for every worker count and strategy.
//
// Why. `accumulate(h)` (AccumulateOrder::deterministic) orders accumulates into overlapping
// ranges in emission order, so eight blocks of one FEM force field adding into one force vector
// run one after another. A Reduction lets them run at once:
//
//   contributor c ──writes──> slot c of a scratch buffer (zeroed by c itself, then filled)
//   combine b ──reads every slot's part of block b──> target block b += slot0, += slot1, ...
//
// Contributors never conflict (each owns its slot), combining tasks never conflict (disjoint
// blocks), and every element of the target receives ((target + s0) + s1) + ... in contributor
// order, s_c being contributor c's own sum started from zero. That order depends only on the
// emission order of the contributors, not on who ran what: the result is deterministic. It is
// not the bits of adding the same terms straight into the target one contributor after another
// (each s_c is rounded on its own), and changing the number of contributors changes the bits.
//
// Cost: one slot per contributor (its declared range, the whole target by default), zeroed by
// its contributor on every run, and read once more by the combining tasks. Worth it when the
// contributions are expensive next to an extra pass over the slot, as for force fields.
//
// The combining tasks `accumulate` into the target, so the Reduction as a whole is ordered
// against other readers, writers and accumulators of the target like one accumulating task
// emitted at finish().
//
//   Reduction<double> r(g, "fem", force_handle, force.data(), {.blocks = 4});
//   for (int b = 0; b < 8; ++b)
//       r.contribute("fem.block", [&, b](std::span<double> slot) { add_block_forces(b, slot); })
//           .read(positions);
//   r.finish();                  // emits the four combining tasks; then compile the graph
//
// Storage. Given a pointer, the combining tasks add into it on every run. Given none, the target
// must be a typed buffer (Graph::buffer<T>) and the combining tasks find its storage when they
// run (TaskContext::data<T>), so a reallocated vector needs CompiledGraph::bind(), not a
// re-emit:
//
//   DataHandle f = g.buffer<double>("force", n);
//   Reduction<double> r(g, "fem", f, {.blocks = 4});
//   ...
//   CompiledGraph c = g.compile();
//   c.bind(f, force);            // again whenever `force` reallocates
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "settee/runtime/graph.hpp"

namespace settee::runtime {

struct ReductionOptions {
    /// Combining tasks: the target is split into this many nearly equal blocks (at most its
    /// size), each summed by one task.
    std::uint64_t blocks = 1;
};

/// A deterministic parallel accumulation into `target` (see the file comment). T needs `+=`
/// and copy assignment; `zero` is its additive identity (pass it for types whose T{} is not
/// zero, such as Eigen vectors). The scratch memory is owned by the emitted tasks' closures,
/// so it lives as long as the compiled graph. Call finish() after the last contribute().
template <class T>
class Reduction {
public:
    /// `data` points at the target's first element: element i of the handle is data[i].
    Reduction(Graph& graph, std::string_view name, DataHandle target, T* data, ReductionOptions options = {},
              T zero = T{})
        : graph_(&graph), name_(name), target_(target), data_(data), options_(options),
          state_(std::make_shared<State>()) {
        if (!target.valid()) throw std::invalid_argument("Reduction '" + name_ + "': invalid target handle");
        if (data == nullptr) throw std::invalid_argument("Reduction '" + name_ + "': null target data");
        if (options.blocks == 0) throw std::invalid_argument("Reduction '" + name_ + "': blocks must be at least 1");
        state_->zero = std::move(zero);
    }
    /// No pointer: the combining tasks add into the storage bound to `target`'s typed buffer
    /// (see "Storage" above).
    Reduction(Graph& graph, std::string_view name, DataHandle target, ReductionOptions options = {}, T zero = T{})
        : graph_(&graph), name_(name), target_(target), data_(nullptr), options_(options),
          state_(std::make_shared<State>()) {
        if (!target.valid()) throw std::invalid_argument("Reduction '" + name_ + "': invalid target handle");
        if (options.blocks == 0) throw std::invalid_argument("Reduction '" + name_ + "': blocks must be at least 1");
        state_->zero = std::move(zero);
    }

    /// A contributor adding into all of the target. fn is callable as fn(std::span<T> slot) or
    /// fn(TaskContext&, std::span<T> slot); slot[i] is target element i, zero on entry. Returns
    /// the task's builder to add the contributor's other accesses (what it reads).
    template <class F>
    TaskBuilder contribute(std::string_view name, F&& fn) {
        return contribute(name, DataHandle(target_.buffer(), target_.begin(), target_.end()), std::forward<F>(fn));
    }

    /// A contributor adding only into `range` (a sub-range of the target, in the buffer's
    /// coordinates): its slot covers just that range, slot[0] being element range.begin().
    template <class F>
    TaskBuilder contribute(std::string_view name, DataHandle range, F&& fn) {
        if (finished_) throw std::logic_error("Reduction '" + name_ + "': contribute() after finish()");
        if (range.buffer() != target_.buffer() || range.begin() < target_.begin() || range.end() > target_.end())
            throw std::out_of_range("Reduction '" + name_ + "': contributor range outside the target");
        if (!scratch_.valid()) scratch_ = graph_->buffer(name_ + ".slots");
        const Slot slot{range.begin() - target_.begin(), range.size(), next_offset_};
        next_offset_ += slot.size;
        slots_.push_back(slot);
        using D = std::decay_t<F>;
        static_assert(std::is_invocable_v<D&, std::span<T>> || std::is_invocable_v<D&, TaskContext&, std::span<T>>,
                      "a contributor is callable as f(std::span<T>) or f(TaskContext&, std::span<T>)");
        return graph_
            ->emit(name,
                   [state = state_, slot, f = D(std::forward<F>(fn))](TaskContext& ctx) mutable {
                       // The storage is sized by finish(), before the graph can run.
                       const std::span<T> s(state->storage.data() + slot.offset, slot.size);
                       std::fill(s.begin(), s.end(), state->zero);
                       if constexpr (std::is_invocable_v<D&, TaskContext&, std::span<T>>)
                           f(ctx, s);
                       else
                           f(s);
                   })
            .write(scratch_.sub(slot.offset, slot.offset + slot.size));
    }

    /// Emits the combining tasks (none when nobody contributed) and sizes the scratch memory.
    /// Idempotent; contribute() afterwards throws.
    void finish() {
        if (finished_) return;
        finished_ = true;
        if (slots_.empty()) return;
        state_->storage.assign(next_offset_, state_->zero);
        const std::uint64_t n = target_.size();
        const std::uint64_t blocks = std::min<std::uint64_t>(options_.blocks, n);
        const DataHandle local(target_.buffer(), 0, n);  // block arithmetic in target coordinates
        for (std::uint64_t b = 0; b < blocks; ++b) {
            const DataHandle blk = local.block(b, blocks);
            // The slots overlapping this block, in contributor order, clipped to it.
            std::vector<Part> parts;
            for (const Slot& s : slots_) {
                const std::uint64_t lo = std::max(blk.begin(), s.begin), hi = std::min(blk.end(), s.begin + s.size);
                if (lo < hi) parts.push_back({lo, hi, s.offset + (lo - s.begin)});
            }
            if (parts.empty()) continue;
            TaskBuilder t = graph_->emit(name_ + ".combine",
                                         [state = state_, data_ptr = data_, target = target_, parts](TaskContext& ctx) {
                                             T* const data = data_ptr != nullptr ? data_ptr : ctx.data<T>(target).data();
                                             const T* const storage = state->storage.data();
                                             for (const Part& p : parts)
                                                 for (std::uint64_t i = p.begin, k = p.slot_at; i < p.end; ++i, ++k)
                                                     data[i] += storage[k];
                                         });
            t.category("reduction");
            t.accumulate(target_.sub(blk.begin(), blk.end()));
            for (const Part& p : parts) t.read(scratch_.sub(p.slot_at, p.slot_at + (p.end - p.begin)));
        }
    }

    /// Contributors so far.
    [[nodiscard]] std::size_t contributors() const noexcept { return slots_.size(); }

private:
    struct State {
        std::vector<T> storage;  ///< all slots, one after another
        T zero;
    };
    struct Slot {
        std::uint64_t begin;   ///< in target coordinates
        std::uint64_t size;
        std::uint64_t offset;  ///< into State::storage
    };
    struct Part {
        std::uint64_t begin, end;  ///< target elements [begin, end)
        std::uint64_t slot_at;     ///< storage index of element `begin`
    };

    Graph* graph_;
    std::string name_;
    DataHandle target_;
    T* data_;
    ReductionOptions options_;
    std::shared_ptr<State> state_;
    DataHandle scratch_;
    std::vector<Slot> slots_;
    std::uint64_t next_offset_ = 0;
    bool finished_ = false;
};

}  // namespace settee::runtime
