// VisualModel (visual_model.hpp).
#include "settee/sim/visual/visual_model.hpp"

#include "settee/sim/core/node.hpp"
#include "settee/sim/core/scene.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"

namespace settee::sim {

void VisualModel::init(Scene& scene) {
    Object::init(scene);
    for (Vec3& p : position.value()) p = placement.apply(p);
}

VisualModel& visual_output(Scene& scene, const Object& mapping, const std::string& link, const char* kind) {
    if (mapping.node()->find<BaseMechanicalState>())
        throw mapping.error(std::string("the node's mechanical state comes after the mapping: declare its MechanicalObject "
                                        "before the ") +
                            kind);
    if (link.empty() || link.front() != '@')
        throw mapping.error("output=\"" + link + "\": a link starts with '@' (e.g. \"@Visual\")");
    const LinkTarget t = scene.resolve_link(*mapping.node(), link);
    VisualModel* out = t.object ? dynamic_cast<VisualModel*>(t.object) : nullptr;
    if (!out && t.node) out = t.node->find<VisualModel>();
    if (!out) throw mapping.error("output=\"" + link + "\" names no mechanical state or visual model (OglModel)");
    return *out;
}

}  // namespace settee::sim
