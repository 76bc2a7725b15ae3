// StepBuilder (step_builder.hpp).
#include "settee/sim/simulation/step_builder.hpp"

#include "settee/sim/core/node.hpp"

namespace settee::sim {

const std::string& StepBuilder::qualified(const Object& o) { return o.qualified_name(); }

void StepBuilder::bind(runtime::CompiledGraph& compiled) const {
    for (const Entry& e : entries_->list) e.bind(compiled, e.handle);
}

}  // namespace settee::sim
