// settee/runtime/task_id.hpp — the index of a task in its graph.
#pragma once

#include <cstdint>
#include <limits>

namespace settee::runtime {

/// Index of a task in emission order: the first emitted task of a graph is 0. Valid in the Graph
/// that emitted it and in the CompiledGraph compiled from it.
struct TaskId {
    std::uint32_t value = std::numeric_limits<std::uint32_t>::max();

    friend bool operator==(TaskId, TaskId) = default;
    friend auto operator<=>(TaskId, TaskId) = default;
};

}  // namespace settee::runtime
