// The default component factory (components.hpp).
#include "settee/sim/components.hpp"

#include <stdexcept>
#include <string>
#include <tuple>

#include "settee/sim/collision/collision_model.hpp"
#include "settee/sim/collision/collision_pipeline.hpp"
#include "settee/sim/constraint/fixed_projective_constraint.hpp"
#include "settee/sim/forcefield/constant_force_field.hpp"
#include "settee/sim/forcefield/mesh_spring_force_field.hpp"
#include "settee/sim/core/node.hpp"
#include "settee/sim/forcefield/plane_force_field.hpp"
#include "settee/sim/forcefield/regular_grid_spring_force_field.hpp"
#include "settee/sim/forcefield/spring_force_field.hpp"
#include "settee/sim/forcefield/tetrahedron_fem_force_field.hpp"
#include "settee/sim/mass/diagonal_mass.hpp"
#include "settee/sim/mass/rigid_uniform_mass.hpp"
#include "settee/sim/mass/uniform_mass.hpp"
#include "settee/sim/solver/cg_linear_solver.hpp"
#include "settee/sim/solver/euler_explicit_solver.hpp"
#include "settee/sim/solver/euler_implicit_solver.hpp"
#include "settee/sim/solver/static_solver.hpp"
#include "settee/sim/loader/mesh_loader.hpp"
#include "settee/sim/mapping/barycentric_mapping.hpp"
#include "settee/sim/mapping/rigid_mapping.hpp"
#include "settee/sim/mapping/subset_mapping.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/topology/mesh_topology.hpp"
#include "settee/sim/topology/regular_grid_topology.hpp"
#include "settee/sim/visual/visual_model.hpp"

namespace settee::sim {

StateTemplate parse_state_template(std::string_view name) {
    if (name == "Vec3" || name == "Vec3d") return StateTemplate::vec3;
    if (name == "Rigid3" || name == "Rigid3d" || name == "Rigid") return StateTemplate::rigid3;
    throw std::invalid_argument("template '" + std::string(name) + "' is not supported (Vec3d and Rigid3d are)");
}

StateTemplate template_in_context(const CreationContext& c) {
    if (!c.template_name.empty()) {
        try {
            return parse_state_template(c.template_name);
        } catch (const std::invalid_argument& e) {
            throw c.element.error(e.what());
        }
    }
    if (const auto* s = c.node.find_in_context<BaseMechanicalState>())
        return s->template_name() == Rigid3Types::name ? StateTemplate::rigid3 : StateTemplate::vec3;
    return StateTemplate::vec3;
}

ObjectFactory default_factory() {
    ObjectFactory f;
    f.add("MechanicalObject", [](const CreationContext& c) -> std::unique_ptr<Object> {
        // A state's own template is its attribute (default Vec3), never inherited from a parent.
        StateTemplate t = StateTemplate::vec3;
        if (!c.template_name.empty()) t = template_in_context(c);
        if (t == StateTemplate::rigid3) return std::make_unique<MechanicalObject<Rigid3Types>>();
        return std::make_unique<MechanicalObject<Vec3Types>>();
    });
    f.add("MeshTopology", [](const CreationContext&) { return std::make_unique<MeshTopology>(); });
    f.add("RegularGridTopology", [](const CreationContext&) { return std::make_unique<RegularGridTopology>(); });
    f.add("MeshOBJLoader", [](const CreationContext&) { return std::make_unique<MeshOBJLoader>(); });
    f.alias("MeshObjLoader", "MeshOBJLoader");
    f.add("MeshGmshLoader", [](const CreationContext&) { return std::make_unique<MeshGmshLoader>(); });
    f.add("MeshVTKLoader", [](const CreationContext&) { return std::make_unique<MeshVTKLoader>(); });
    // Components below handle the Vec3d template only for now: a Rigid3d node is an error.
    const auto vec3_only = [](auto make) {
        return [make](const CreationContext& c) -> std::unique_ptr<Object> {
            if (template_in_context(c) != StateTemplate::vec3) return nullptr;
            return make();
        };
    };
    f.add("UniformMass", [](const CreationContext& c) -> std::unique_ptr<Object> {
        if (template_in_context(c) == StateTemplate::rigid3) return std::make_unique<RigidUniformMass>();
        return std::make_unique<UniformMass>();
    });
    f.add("DiagonalMass", vec3_only([] { return std::make_unique<DiagonalMass>(); }));
    f.add("ConstantForceField", vec3_only([] { return std::make_unique<ConstantForceField>(); }));
    f.add("SpringForceField", vec3_only([] { return std::make_unique<SpringForceField>(); }));
    f.alias("StiffSpringForceField", "SpringForceField");
    f.add("MeshSpringForceField", vec3_only([] { return std::make_unique<MeshSpringForceField>(); }));
    f.add("RegularGridSpringForceField", vec3_only([] { return std::make_unique<RegularGridSpringForceField>(); }));
    f.add("TetrahedronFEMForceField", vec3_only([] { return std::make_unique<TetrahedronFEMForceField>(); }));
    f.add("PlaneForceField", vec3_only([] { return std::make_unique<PlaneForceField>(); }));
    // Vec3d points or Rigid3d frames: the constraint follows its node's state.
    f.add("FixedProjectiveConstraint", [](const CreationContext& c) -> std::unique_ptr<Object> {
        (void)template_in_context(c);  // an unknown template is still an error
        return std::make_unique<FixedProjectiveConstraint>();
    });
    f.alias("FixedConstraint", "FixedProjectiveConstraint");
    f.add("IdentityMapping", vec3_only([] { return std::make_unique<IdentityMapping>(); }));
    f.add("SubsetMapping", vec3_only([] { return std::make_unique<SubsetMapping>(); }));
    // Rigid3d -> Vec3d only: a template attribute, when given, is "Rigid3[d],Vec3[d]" (or just
    // the input's "Rigid3[d]"); the states themselves are checked at init.
    f.add("RigidMapping", [](const CreationContext& c) -> std::unique_ptr<Object> {
        const std::string_view t = c.template_name;
        if (!t.empty()) {
            const std::size_t comma = t.find(',');
            try {
                if (parse_state_template(t.substr(0, comma)) != StateTemplate::rigid3) return nullptr;
                if (comma != std::string_view::npos && parse_state_template(t.substr(comma + 1)) != StateTemplate::vec3)
                    return nullptr;
            } catch (const std::invalid_argument& e) {
                throw c.element.error(e.what());
            }
        }
        // Onto the node's mechanical state when it has one already, else onto its visual model.
        if (c.node.find<BaseMechanicalState>()) return std::make_unique<RigidMapping>();
        return std::make_unique<VisualRigidMapping>();
    });
    f.add("EulerExplicitSolver", [](const CreationContext&) { return std::make_unique<EulerExplicitSolver>(); });
    f.alias("EulerSolver", "EulerExplicitSolver");
    f.add("EulerImplicitSolver", [](const CreationContext&) { return std::make_unique<EulerImplicitSolver>(); });
    f.add("StaticSolver", [](const CreationContext&) { return std::make_unique<StaticSolver>(); });
    f.add("CGLinearSolver", [](const CreationContext&) { return std::make_unique<CGLinearSolver>(); });
    f.alias("CGSolver", "CGLinearSolver");
    using Kind = CollisionModel::Kind;
    for (const auto& [name, old, kind] : {std::tuple{"SphereCollisionModel", "SphereModel", Kind::sphere},
                                          std::tuple{"PointCollisionModel", "PointModel", Kind::point},
                                          std::tuple{"LineCollisionModel", "LineModel", Kind::line},
                                          std::tuple{"TriangleCollisionModel", "TriangleModel", Kind::triangle}}) {
        f.add(name, [k = kind](const CreationContext&) { return std::make_unique<CollisionModel>(k); });
        f.alias(old, name);
    }
    // The collision pipeline (collision_pipeline.hpp), under SOFA's names and old aliases.
    f.add("CollisionPipeline", [](const CreationContext&) { return std::make_unique<CollisionPipeline>(); });
    f.alias("DefaultPipeline", "CollisionPipeline");
    f.add("BruteForceBroadPhase", [](const CreationContext&) { return std::make_unique<BroadPhase>(false); });
    f.add("BruteForceDetection", [](const CreationContext&) { return std::make_unique<BroadPhase>(true); });
    f.add("DirectSAP", [](const CreationContext&) { return std::make_unique<BroadPhase>(false, true); });
    f.add("BVHNarrowPhase", [](const CreationContext&) { return std::make_unique<NarrowPhase>(); });
    f.add("MinProximityIntersection", [](const CreationContext&) { return std::make_unique<ProximityIntersection>(); });
    f.add("NewProximityIntersection", [](const CreationContext&) { return std::make_unique<ProximityIntersection>(true); });
    f.add("CollisionResponse", [](const CreationContext&) { return std::make_unique<CollisionResponse>(); });
    f.alias("DefaultContactManager", "CollisionResponse");
    f.add("OglModel", [](const CreationContext&) { return std::make_unique<VisualModel>(); });
    f.alias("VisualModel", "OglModel");
    // Vec3d input only (a template attribute names it first: "Vec3d,Vec3d", "Vec3,ExtVec3f"); onto
    // the node's mechanical state when it has one already, else onto its visual model.
    f.add("BarycentricMapping", [](const CreationContext& c) -> std::unique_ptr<Object> {
        const std::string_view t = c.template_name;
        if (!t.empty()) {
            try {
                if (parse_state_template(t.substr(0, t.find(','))) != StateTemplate::vec3) return nullptr;
            } catch (const std::invalid_argument& e) {
                throw c.element.error(e.what());
            }
        }
        if (c.node.find<BaseMechanicalState>()) return std::make_unique<BarycentricMapping>();
        return std::make_unique<VisualBarycentricMapping>();
    });
    f.ignore("RequiredPlugin", "plugins are built in");
    f.ignore("VisualStyle", "display only");
    f.ignore("DefaultAnimationLoop", "the animation loop is settee's own");
    return f;
}

}  // namespace settee::sim
