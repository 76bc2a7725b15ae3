// settee/sim/mass/uniform_mass.hpp — UniformMass (Vec3d): every point has the same mass.
//
// `totalMass` or `vertexMass`; totalMass wins when both are set (vertexMass = totalMass / N);
// neither set is an error, as a silent default mass would hide a typo. addForce adds gravity,
// f_i += m g; acc_from_f is a_i = f_i / m. Both per block of points.
#pragma once

#include "settee/sim/core/field.hpp"
#include "settee/sim/mechanics/behavior.hpp"

namespace settee::sim {

class UniformMass final : public Mass {
public:
    Field<double> total_mass{*this, "totalMass", 0.0, "mass of the whole object"};
    Field<double> vertex_mass{*this, "vertexMass", 0.0, "mass of each point"};

    void init(Scene& scene) override;
    void emit_add_force(StepBuilder& sb) override;
    void emit_acc_from_f(StepBuilder& sb, int force, int acc) override;
    void emit_add_mdx(StepBuilder& sb, int dx, int df, StepFactor m_factor) override;

    [[nodiscard]] const BaseMechanicalState& mass_state() const override { return *state_; }

    /// The mass of one point (valid after init).
    [[nodiscard]] double point_mass() const noexcept { return point_mass_; }

private:
    MechanicalObject<Vec3Types>* state_ = nullptr;
    double point_mass_ = 0;
};

}  // namespace settee::sim
