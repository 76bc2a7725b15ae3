// settee/sim/forcefield/mesh_spring_force_field.hpp — MeshSpringForceField: one spring per
// distinct pair of points that share an element of the node's topology.
//
// Elements and their pairs: lines (the edge), triangles (3 edges), quads (4 edges and 2
// diagonals: all 6 pairs), tetrahedra (all 6 pairs), hexahedra (all 28 pairs). Stiffness and
// damping per element kind: `linesStiffness`, `trianglesStiffness`, `quadsStiffness`,
// `tetrahedraStiffness` (old `tetrasStiffness`), `cubesStiffness` and the `...Damping` fields
// (default 0); `stiffness` / `damping` set every kind that is not set itself. A pair shared by
// several kinds takes the first kind in that order. Per spring: ks = stiffness / L0,
// kd = damping / L0, L0 from the rest shape. Forces, stiffness and tasks are SpringForceField's
// (spring_tasks.hpp).
#pragma once

#include <vector>

#include "settee/sim/core/field.hpp"
#include "settee/sim/forcefield/spring_force_field.hpp"
#include "settee/sim/mechanics/behavior.hpp"

namespace settee::sim {

class MeshSpringForceField final : public ForceField {
public:
    MeshSpringForceField();

    Field<double> stiffness{*this, "stiffness", 0.0};
    Field<double> damping{*this, "damping", 0.0};
    Field<double> lines_stiffness{*this, "linesStiffness", 0.0}, lines_damping{*this, "linesDamping", 0.0};
    Field<double> triangles_stiffness{*this, "trianglesStiffness", 0.0}, triangles_damping{*this, "trianglesDamping", 0.0};
    Field<double> quads_stiffness{*this, "quadsStiffness", 0.0}, quads_damping{*this, "quadsDamping", 0.0};
    Field<double> tetrahedra_stiffness{*this, "tetrahedraStiffness", 0.0},
        tetrahedra_damping{*this, "tetrahedraDamping", 0.0};
    Field<double> cubes_stiffness{*this, "cubesStiffness", 0.0}, cubes_damping{*this, "cubesDamping", 0.0};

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
