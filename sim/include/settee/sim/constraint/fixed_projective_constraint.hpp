// settee/sim/constraint/fixed_projective_constraint.hpp — FixedProjectiveConstraint (old name
// FixedConstraint): `indices` (or `fixAll`) of its state do not move: the solvers' vectors
// (acceleration, velocity, dx) are zeroed there. On a Rigid3d state a fixed frame has all six
// components (linear and angular) zeroed.
#pragma once

#include <vector>

#include "settee/sim/core/field.hpp"
#include "settee/sim/mechanics/behavior.hpp"

namespace settee::sim {

class FixedProjectiveConstraint final : public ProjectiveConstraint {
public:
    Field<std::vector<unsigned>> indices{*this, "indices", {}};
    Field<bool> fix_all{*this, "fixAll", false};

    void init(Scene& scene) override;
    void emit_project(StepBuilder& sb, int id) override;
    [[nodiscard]] bool acts_on(const BaseMechanicalState& s) const override {
        return &s == state_ || &s == rigid_state_;
    }

    /// The fixed indices (every point with fixAll), sorted, without duplicates.
    [[nodiscard]] const std::vector<std::uint32_t>& fixed() const noexcept { return fixed_; }

private:
    template <class DataTypes>
    void emit_project_on(StepBuilder& sb, MechanicalObject<DataTypes>& state, int id);

    MechanicalObject<Vec3Types>* state_ = nullptr;         // the node's state: one of the two
    MechanicalObject<Rigid3Types>* rigid_state_ = nullptr;
    std::vector<std::uint32_t> fixed_;
};

}  // namespace settee::sim
