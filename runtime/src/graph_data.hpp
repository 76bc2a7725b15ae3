// runtime/src/graph_data.hpp — what a Graph records while tasks are emitted.
//
// Everything is kept in flat arrays, one entry per task in emission order; the optional columns
// (category, cluster, cost) stay empty until a task sets one, so a graph that never uses them
// pays nothing per emit. Accesses are appended as they are annotated and ordered by task at
// compile time.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "settee/runtime/data_handle.hpp"
#include "settee/runtime/detail/callable_arena.hpp"

namespace settee::runtime::detail {

/// The closure of one task: thunk and payload.
struct TaskFn {
    InvokeFn invoke = nullptr;
    void* payload = nullptr;
};

/// A slice of a names pool.
struct NameRef {
    std::uint32_t offset = 0;
    std::uint32_t length = 0;
};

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
};

/// Columns shared by the builder and the compiled graph.
struct TaskTable {
    std::vector<TaskFn> fns;
    std::string names;                  ///< all task names, concatenated
    std::vector<NameRef> name_refs;
    std::vector<std::string> categories{"task"};
    std::vector<std::uint16_t> category;  ///< index into categories; empty: all "task"
    std::vector<std::uint64_t> cluster;   ///< key; empty: no task has one
    std::vector<std::uint8_t> has_cluster;
    std::vector<double> cost;             ///< empty: all 1

    [[nodiscard]] std::size_t size() const noexcept { return fns.size(); }
};

struct GraphData {
    std::string name;
    CallableArena arena;
    TaskTable tasks;
    std::vector<BuildAccess> accesses;
    bool accesses_sorted = true;  ///< appended in non-decreasing task order so far
    std::vector<std::pair<std::uint32_t, std::uint32_t>> explicit_edges;
    std::vector<BufferInfo> buffers;
};

}  // namespace settee::runtime::detail
