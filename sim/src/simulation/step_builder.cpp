// StepBuilder (step_builder.hpp).
#include "settee/sim/simulation/step_builder.hpp"

#include "settee/sim/core/node.hpp"

namespace settee::sim {

std::string StepBuilder::qualified(const Object& o) {
    if (!o.node()) return o.name();
    const std::string p = o.node()->path();
    return (p == "/" ? p : p + "/") + o.name();
}

void StepBuilder::bind(runtime::CompiledGraph& compiled) const {
    for (const Entry& e : entries_->list) e.bind(compiled, e.handle);
}

}  // namespace settee::sim
