// VisualModel (visual_model.hpp).
#include "settee/sim/visual/visual_model.hpp"

namespace settee::sim {

void VisualModel::init(Scene& scene) {
    Object::init(scene);
    for (Vec3& p : position.value()) p = placement.apply(p);
}

}  // namespace settee::sim
