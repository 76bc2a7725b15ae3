// FixedProjectiveConstraint (fixed_projective_constraint.hpp).
#include "settee/sim/constraint/fixed_projective_constraint.hpp"

#include <algorithm>
#include <string>

namespace settee::sim {

void FixedProjectiveConstraint::init(Scene&) {
    state_ = &vec3_state_of(*this);
    fixed_.clear();
    if (*fix_all) {
        for (std::uint32_t i = 0; i < state_->size(); ++i) fixed_.push_back(i);
        return;
    }
    for (unsigned i : *indices) {
        if (i >= state_->size())
            throw error("field 'indices': " + std::to_string(i) + " is not a point of a " +
                        std::to_string(state_->size()) + "-point state");
        fixed_.push_back(i);
    }
    std::sort(fixed_.begin(), fixed_.end());
    fixed_.erase(std::unique(fixed_.begin(), fixed_.end()), fixed_.end());
}

void FixedProjectiveConstraint::emit_project(StepBuilder& sb, int id) {
    if (fixed_.empty()) return;
    const runtime::DataHandle h = sb.deriv(*state_, id);
    sb.graph()
        .emit(StepBuilder::qualified(*this) + ".project",
              [this, h](runtime::TaskContext& ctx) {
                  const auto v = ctx.data<Vec3>(h);
                  for (std::uint32_t i : fixed_) v[i] = Vec3::Zero();
              })
        .read_write(h)
        .category("constraint");
}

}  // namespace settee::sim
