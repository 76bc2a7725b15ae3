// settee/sim/collision/collision_model.hpp — SphereCollisionModel, PointCollisionModel,
// LineCollisionModel, TriangleCollisionModel (old names SphereModel, PointModel, LineModel,
// TriangleModel): the collision surface of a node, over the node's mechanical state.
//
// Without a collision pipeline they compute nothing: they are created, keep their fields
// (`radius` 1, `moving`, `simulated`, `contactStiffness` 10, `contactDistance` 0,
// `selfCollision`) and follow their state's positions, so that SOFA scenes with collision
// surfaces load and run. The collision pipeline, when it comes, gives them their work.
#pragma once

#include <string>

#include "settee/sim/core/field.hpp"
#include "settee/sim/core/object.hpp"

namespace settee::sim {

class CollisionModel final : public Object {
public:
    enum class Kind { sphere, point, line, triangle };
    explicit CollisionModel(Kind kind) : kind_(kind) {}

    [[nodiscard]] Kind kind() const noexcept { return kind_; }

    Field<double> radius{*this, "radius", 1.0, "spheres only"};
    Field<bool> moving{*this, "moving", true};
    Field<bool> simulated{*this, "simulated", true};
    Field<double> contact_stiffness{*this, "contactStiffness", 10.0};
    Field<double> contact_distance{*this, "contactDistance", 0.0};
    Field<bool> self_collision{*this, "selfCollision", false};
    Field<std::string> group{*this, "group", "", "collision groups (kept)"};

    void init(Scene& scene) override;

private:
    Kind kind_;
};

}  // namespace settee::sim
