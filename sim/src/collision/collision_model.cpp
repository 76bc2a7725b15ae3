// CollisionModel (collision_model.hpp).
#include "settee/sim/collision/collision_model.hpp"

#include "settee/sim/core/node.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"

namespace settee::sim {

void CollisionModel::init(Scene&) {
    if (!node()->find<BaseMechanicalState>()) throw error("a collision model needs a mechanical state in its node");
    if (kind_ == Kind::sphere && !(*radius > 0)) throw error("field 'radius' must be positive");
}

}  // namespace settee::sim
