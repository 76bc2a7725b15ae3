// runtime/src/graph_data.hpp — what a Graph records while tasks are emitted, besides the task
// columns (detail/task_table.hpp).
//
// Accesses are appended as they are annotated and ordered by task at compile time; explicit
// edges are kept as pairs.
#pragma once

#include <cstdint>
#include <string>
#include <typeinfo>
#include <utility>
#include <vector>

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
    std::size_t accesses = 0;   ///< annotations of this buffer (sizes the inference's tables)
    bool elements_only = true;  ///< every one of them is a single element
    const std::type_info* type = nullptr;  ///< element type of a typed buffer (Graph::buffer<T>)
};

/// The builder's state besides the task columns and closures (which Graph holds inline).
struct GraphData {
    std::string name;
    std::vector<BuildAccess> accesses;
    bool accesses_sorted = true;  ///< appended in non-decreasing task order so far
    std::vector<std::pair<std::uint32_t, std::uint32_t>> explicit_edges;
    std::vector<BufferInfo> buffers;
};

}  // namespace settee::runtime::detail
