// settee/runtime/cycle_error.hpp — thrown by Graph::compile() when explicit edges form a cycle.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "settee/runtime/task_id.hpp"

namespace settee::runtime {

/// The graph has a cycle. what() reads "task graph 'g' has a cycle: a -> b -> c -> a"; tasks()
/// lists the tasks on one cycle in edge order (the first is not repeated at the end).
class CycleError : public std::runtime_error {
public:
    CycleError(const std::string& message, std::vector<TaskId> tasks, std::vector<std::string> names)
        : std::runtime_error(message), tasks_(std::move(tasks)), names_(std::move(names)) {}

    [[nodiscard]] const std::vector<TaskId>& tasks() const noexcept { return tasks_; }
    [[nodiscard]] const std::vector<std::string>& names() const noexcept { return names_; }

private:
    std::vector<TaskId> tasks_;
    std::vector<std::string> names_;
};

}  // namespace settee::runtime
