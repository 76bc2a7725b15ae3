// runtime/src/graph_data.hpp — what a Graph records while tasks are emitted, besides the task
// columns (detail/task_table.hpp), and the buffer table it shares with its sub-graphs.
//
// Accesses are appended as they are annotated and ordered by task at compile time; explicit
// edges are kept as pairs.
//
// Buffer tables and handle tags. A BufferTable holds the names and sizes of the buffers
// declared between two compiles of one root Graph; its sub-graphs (Graph::subgraph) share it,
// so a buffer has one id inside a loop body and outside. compile() of the root gives the table
// to the CompiledGraph and starts a new one (generation + 1). Every handle carries its table's
// tag = seed + generation (mod 2^32), and an annotation accepts only handles of its own tag:
//   - a handle kept across a compile of the same graph differs from the current tag by the
//     number of compiles since (never zero before 2^32 compiles): always caught, and told
//     apart from a foreign handle (its distance to the seed is an earlier generation);
//   - a handle of another graph: the seed is hashed from the address of the graph's state and
//     the clock at construction, so two graphs' tags coincide with probability about 2^-32 per
//     pair. That is a debugging aid's miss rate, bought without any global counter or registry
//     (house style: no global mutable state) and without growing the handle past 24 bytes (the
//     tag sits in padding). A guaranteed check would need a process-wide id source.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <typeinfo>
#include <utility>
#include <vector>

#include "dependency_inference.hpp"
#include "settee/runtime/data_handle.hpp"
#include "settee/runtime/detail/task_table.hpp"

namespace settee::runtime::detail {

/// One annotation as recorded by the builder.
struct BuildAccess {
    std::uint32_t task = 0;
    std::uint32_t buffer = 0;
    std::uint64_t begin = 0;
    std::uint64_t end = 0;
    Access access = Access::read;
    AccumulateOrder order = AccumulateOrder::deterministic;
};

struct BufferInfo {
    std::string name;
    std::uint64_t size = 0;
    const std::type_info* type = nullptr;  ///< element type of a typed buffer (Graph::buffer<T>)
};

/// The buffers of one root graph between two compiles, shared with its sub-graphs and with the
/// CompiledGraphs made from them (names for DOT and errors).
struct BufferTable {
    std::uint32_t seed = 0;
    std::uint32_t generation = 1;  ///< compiles of the root before this table, plus one
    std::vector<BufferInfo> buffers;
    /// The table of the previous generation, to name a handle kept across one compile (only
    /// one generation back: the chain is cut at each compile).
    std::shared_ptr<const BufferTable> previous;

    [[nodiscard]] std::uint32_t tag() const noexcept { return seed + generation; }
};

/// How one graph uses one buffer (sizes the inference's tables); per graph, not per table.
/// Carries the buffer's size too, so that an annotation touches only this, not the table.
struct BufferUse {
    std::uint64_t size = 0;
    std::size_t accesses = 0;   ///< annotations of this buffer
    bool elements_only = true;  ///< every one of them is a single element
};

/// A sub-graph body whose hand-written summary is checked at compile time (emit_loop or emit
/// with a CompiledGraph& of this graph's table).
struct CheckedBody {
    std::uint32_t task = 0;
    const void* body = nullptr;  ///< the CompiledData of the body
};

/// The builder's state besides the task columns and closures (which Graph holds inline).
struct GraphData {
    std::string name;
    std::shared_ptr<BufferTable> table;
    std::uint32_t tag = 0;   ///< table->tag(), cached for TaskBuilder::access
    bool owns_table = true;  ///< a root graph (compile starts a new table); false: a sub-graph
    /// A root graph: per buffer id of the table, its own buffers from buffer(), the others'
    /// (its sub-graphs') added on first use. A sub-graph: only the buffers it uses, uses[k] for
    /// buffer use_ids[k], found through use_slots (open addressing; sparse_use). A sub-graph
    /// touches a few buffers of its root's table; a table-sized column per sub-graph compile
    /// (and a table-sized inference behind it) made a step of n objects, each with its own
    /// loop body, cost n^2 at every rebuild.
    std::vector<BufferUse> uses;
    std::vector<std::uint32_t> use_ids;
    std::vector<std::uint32_t> use_slots;

    /// The use of buffer `id` in a sub-graph, added (with the buffer's `size`) on first use.
    BufferUse& sparse_use(std::uint32_t id, std::uint64_t size) {
        if (2 * (uses.size() + 1) > use_slots.size()) {
            std::vector<std::uint32_t> slots(use_slots.empty() ? 16 : 2 * use_slots.size(), kNoUse);
            for (std::uint32_t k = 0; k < use_ids.size(); ++k) slots[probe(slots, use_ids[k])] = k;
            use_slots = std::move(slots);
        }
        const std::size_t s = probe(use_slots, id);
        if (use_slots[s] != kNoUse) return uses[use_slots[s]];
        use_slots[s] = static_cast<std::uint32_t>(uses.size());
        use_ids.push_back(id);
        uses.push_back({size});
        return uses.back();
    }
    /// The index into `uses` of buffer `id` (the id itself in a root graph); `id` must be used.
    [[nodiscard]] std::uint32_t use_of(std::uint32_t id) const noexcept {
        return owns_table ? id : use_slots[probe(use_slots, id)];
    }
    /// The buffer id of uses[k].
    [[nodiscard]] std::uint32_t buffer_of_use(std::uint32_t k) const noexcept { return owns_table ? k : use_ids[k]; }
    std::vector<BuildAccess> accesses;
    bool accesses_sorted = true;  ///< appended in non-decreasing task order so far
    std::vector<std::pair<std::uint32_t, std::uint32_t>> explicit_edges;
    std::vector<CheckedBody> checked_bodies;
    /// Bodies run by reference (emit/emit_loop with a CompiledGraph&), with their task.
    std::vector<CheckedBody> referenced_bodies;
    /// Tasks that run a sub-graph (emit with a graph, emit_loop), in emission order: the static
    /// plan treats them apart (plans.cpp, "Nested runs"), whatever category they carry.
    std::vector<std::uint32_t> containers;
    /// The previous compile's inference, kept for its memory (DependencyInference::reset).
    std::unique_ptr<DependencyInference> inference;

private:
    static constexpr std::uint32_t kNoUse = 0xffffffffu;
    /// The slot of `id` in `slots` (its own, or the empty one where it would go).
    [[nodiscard]] std::size_t probe(const std::vector<std::uint32_t>& slots, std::uint32_t id) const noexcept {
        const std::size_t mask = slots.size() - 1;
        std::size_t s = (static_cast<std::size_t>(id) * 0x9e3779b1u) & mask;
        while (slots[s] != kNoUse && use_ids[slots[s]] != id) s = (s + 1) & mask;
        return s;
    }
};

/// A seed for a new graph's table (see the file comment).
std::uint32_t make_table_seed(const void* address) noexcept;

}  // namespace settee::runtime::detail
