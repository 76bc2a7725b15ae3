// settee/runtime/detail/binding.hpp — the storage bound to one typed buffer of a compiled graph
// (CompiledGraph::bind), as TaskContext::data<T>() reads it.
#pragma once

#include <cstdint>
#include <typeinfo>

namespace settee::runtime::detail {

/// One typed buffer's binding. `type` is set at compile time (the buffer's declared element
/// type); the rest by CompiledGraph::bind(). Read by tasks, written only between runs.
struct Binding {
    const std::type_info* type = nullptr;  ///< declared element type; nullptr: untyped buffer
    void* data = nullptr;                  ///< element 0; nullptr: not bound
    std::uint64_t size = 0;                ///< elements
    bool read_only = false;                ///< bound to const storage
    /// A watched container (bound as a container, not a span): still(container, data, size) is
    /// false once it no longer holds that storage (reallocated, resized, moved from).
    const void* container = nullptr;
    bool (*still)(const void* container, const void* data, std::uint64_t size) noexcept = nullptr;
};

/// The binding table of one run as TaskContext::data<T>() reads it inline: `count` bindings
/// (one per buffer of the table whose tag is `tag`), set at the run's start. An empty view
/// (count 0) sends every lookup to the checked path, which throws with the buffer's name.
struct BindingView {
    const Binding* bindings = nullptr;
    std::uint32_t count = 0;
    std::uint32_t tag = 0;
};

}  // namespace settee::runtime::detail
