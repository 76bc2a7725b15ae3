// settee/sim/collision/collision_model.hpp — SphereCollisionModel, PointCollisionModel,
// LineCollisionModel, TriangleCollisionModel (old names SphereModel, PointModel, LineModel,
// TriangleModel): the collision surface of a node, over the node's Vec3d mechanical state
// (usually a mapped one, so that contact forces go up the mapping to the behaviour model).
//
// Elements, fixed at init:
//   sphere, point   one per point of the state (a sphere of `radius`, default 1)
//   line            the topology's edges; without edges, the distinct edges of its triangles and
//                   quads (else of the faces derived below), in order of first appearance (SOFA's
//                   MeshTopology derives the same edges; their order, which only orders sums,
//                   is not checked against it)
//   triangle        the topology's triangles, then each quad as (q0 q1 q2), (q0 q2 q3); without
//                   either, the distinct faces of its tetrahedra or hexahedra
// Fields (SOFA's): `moving` (a model with moving="0" keeps the bounding box of its initial
// positions), `simulated` (forces on a model with simulated="0" are not applied; two such
// models never collide), `contactStiffness` (10), `contactDistance` (0, old name `proximity`),
// `selfCollision` (false; SOFA's meaning below), `group` (models sharing a group number do not
// collide).
//
// Which pairs are tested (SOFA's CollisionModel::canCollideWith and its broad phase): a model
// with itself when it has selfCollision="1" and is simulated; two models of one node (so of one
// state) when both have selfCollision="1" (SOFA asks each model of the pair, and a model of the
// node answers with its own flag), whatever their groups; models of different nodes unless they
// share a group; never two non-simulated models. Inside such a pair (one state), the narrow phase
// skips the element pairs that touch through the mesh (collision_pipeline.hpp, "Narrow phase"),
// from the vertex neighbours kept here: the edges of the node's topology as a line model takes
// them (none without a topology).
//
// Without a collision pipeline in the scene (collision_pipeline.hpp) the models compute nothing.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "settee/sim/collision/proximity.hpp"
#include "settee/sim/core/field.hpp"
#include "settee/sim/core/object.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"

namespace settee::sim {

/// An axis-aligned box; empty (min > max) when it holds nothing.
struct Aabb {
    Vec3 min = Vec3::Constant(1e300), max = Vec3::Constant(-1e300);

    void add(const Vec3& p, double r = 0) {
        min = min.cwiseMin(p - Vec3::Constant(r));
        max = max.cwiseMax(p + Vec3::Constant(r));
    }
    /// True when the boxes, each grown by `margin` / 2, overlap (gap below `margin`).
    [[nodiscard]] bool near(const Aabb& o, double margin) const {
        for (int k = 0; k < 3; ++k)
            if (min[k] - margin > o.max[k] || o.min[k] - margin > max[k]) return false;
        return true;
    }
};

class CollisionModel final : public Object {
public:
    enum class Kind { sphere, point, line, triangle };
    explicit CollisionModel(Kind kind);

    [[nodiscard]] Kind kind() const noexcept { return kind_; }
    [[nodiscard]] ElementKind element_kind() const noexcept { return static_cast<ElementKind>(kind_); }
    /// "sphere", "point", "line", "triangle".
    [[nodiscard]] const char* kind_name() const noexcept;

    Field<double> radius{*this, "radius", 1.0, "spheres only"};
    Field<bool> moving{*this, "moving", true};
    Field<bool> simulated{*this, "simulated", true};
    Field<double> contact_stiffness{*this, "contactStiffness", 10.0};
    Field<double> contact_distance{*this, "contactDistance", 0.0};
    Field<bool> self_collision{*this, "selfCollision", false};
    Field<std::string> group{*this, "group", "", "collision group numbers: models sharing one do not collide"};

    void init(Scene& scene) override;

    /// The state whose positions the elements are made of.
    [[nodiscard]] MechanicalObject<Vec3Types>& state() const noexcept { return *state_; }
    [[nodiscard]] std::span<const CollisionElement> elements() const noexcept { return elements_; }
    /// Per triangle, the vertices and edges it owns (triangle_flag; empty for other kinds).
    [[nodiscard]] std::span<const std::uint8_t> triangle_flags() const noexcept { return flags_; }
    /// The box of its elements at positions `x` (spheres with their radius).
    [[nodiscard]] Aabb bounding_box(std::span<const Vec3> x) const;
    /// Whether a pair with `other` (or with itself) is ever tested: see the file's note.
    [[nodiscard]] bool can_collide_with(const CollisionModel& other) const;
    /// The vertices joined to vertex `i` by an edge of the node's topology, ascending (kept only
    /// with selfCollision="1"; empty otherwise and without a topology).
    [[nodiscard]] std::span<const std::uint32_t> neighbours(std::uint32_t i) const noexcept {
        if (i + 1 >= neighbour_begin_.size()) return {};
        return std::span<const std::uint32_t>(neighbours_).subspan(neighbour_begin_[i], neighbour_begin_[i + 1] - neighbour_begin_[i]);
    }

private:
    Kind kind_;
    MechanicalObject<Vec3Types>* state_ = nullptr;
    std::vector<CollisionElement> elements_;
    std::vector<std::uint8_t> flags_;
    std::vector<std::uint32_t> neighbour_begin_, neighbours_;  // per vertex (CSR), for self pairs
};

}  // namespace settee::sim
