// settee/sim/forcefield/regular_grid_spring_force_field.hpp — RegularGridSpringForceField: the
// springs of an FFD grid (the RegularGridTopology of its node).
//
// Springs, in this order: lines, one per grid edge (along x, then y, then z, the topology's
// edge order); quads, both diagonals (0,2) and (1,3) of every face of the topology's quads;
// cubes, the 4 main diagonals (0,6) (1,7) (2,4) (3,5) of every hexahedron. A kind whose
// stiffness and damping are both 0 adds no springs.
// Fields (SOFA's): `linesStiffness` `linesDamping` `quadsStiffness` `quadsDamping`
// `cubesStiffness` `cubesDamping`; a kind not set takes `stiffness` (100) and `damping` (5).
// Per spring, as SOFA: L0 is its length in the grid's own geometry (the spacing, a face's or a
// cell's diagonal; a MechanicalObject's scale does not change it), ks = stiffness / L0,
// kd = damping / L0. SOFA's extra `spring` list (StiffSpringForceField's) is not read.
// Forces, stiffness (addDForce, inside the CG) and the per-block tasks are SpringForceField's
// (spring_force_field.hpp, spring_tasks.hpp).
#pragma once

#include <vector>

#include "settee/sim/core/field.hpp"
#include "settee/sim/forcefield/spring_force_field.hpp"
#include "settee/sim/mechanics/behavior.hpp"

namespace settee::sim {

class RegularGridSpringForceField final : public ForceField {
public:
    Field<double> stiffness{*this, "stiffness", 100.0};
    Field<double> damping{*this, "damping", 5.0};
    Field<double> lines_stiffness{*this, "linesStiffness", 100.0}, lines_damping{*this, "linesDamping", 5.0};
    Field<double> quads_stiffness{*this, "quadsStiffness", 100.0}, quads_damping{*this, "quadsDamping", 5.0};
    Field<double> cubes_stiffness{*this, "cubesStiffness", 100.0}, cubes_damping{*this, "cubesDamping", 5.0};

    /// Needs a RegularGridTopology in its node and a Vec3d state of the grid's size there.
    void init(Scene& scene) override;
    void emit_add_force(StepBuilder& sb) override;
    void emit_add_dforce(StepBuilder& sb, int dx, int df, StepFactor k_factor) override;
    [[nodiscard]] bool acts_on(const BaseMechanicalState& s) const override { return tasks_.acts_on(s); }

    [[nodiscard]] const std::vector<SpringForceField::Spring>& springs() const noexcept { return springs_; }
    /// The block-parallel tasks of its springs (and their serial loop).
    [[nodiscard]] const SpringTasks& tasks() const noexcept { return tasks_; }

private:
    MechanicalObject<Vec3Types>* state_ = nullptr;
    std::vector<SpringForceField::Spring> springs_;
    SpringTasks tasks_;
};

}  // namespace settee::sim
