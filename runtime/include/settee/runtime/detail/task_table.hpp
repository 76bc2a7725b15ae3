// settee/runtime/detail/task_table.hpp — per-task columns shared by the builder and the
// compiled graph: closure, name, category, cluster key, cost.
//
// Kept in flat arrays in emission order. The optional columns (category, cluster, cost) stay
// empty until some task sets one, so a graph that never uses them pays nothing per emit, and
// consecutive tasks with the same name share one copy of it. Emitting is inline (it is on the
// path the build cost is measured on).
#pragma once

#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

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

    [[nodiscard]] std::string_view name(std::uint32_t t) const noexcept {
        return std::string_view(names).substr(name_refs[t].offset, name_refs[t].length);
    }

    /// Appends a task; returns its index.
    std::uint32_t add(std::string_view name, InvokeFn invoke, void* payload) {
        const std::size_t id = fns.size();
        if (id >= static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
            throw std::length_error("Graph::emit: too many tasks");
        fns.push_back({invoke, payload});
        if (!name_refs.empty() && name_refs.back().length == name.size() &&
            std::memcmp(names.data() + name_refs.back().offset, name.data(), name.size()) == 0) {
            name_refs.push_back(name_refs.back());
        } else {
            name_refs.push_back({static_cast<std::uint32_t>(names.size()), static_cast<std::uint32_t>(name.size())});
            names.append(name);
        }
        if (!category.empty()) category.push_back(0);
        if (!cluster.empty()) {
            cluster.push_back(0);
            has_cluster.push_back(0);
        }
        if (!cost.empty()) cost.push_back(1.0);
        return static_cast<std::uint32_t>(id);
    }
};

}  // namespace settee::runtime::detail
