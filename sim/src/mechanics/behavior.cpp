// behavior.hpp helpers.
#include "settee/sim/mechanics/behavior.hpp"

#include "settee/sim/core/node.hpp"

namespace settee::sim {

void ForceField::emit_add_dforce(StepBuilder&, int, int, StepFactor) {}

bool ForceField::acts_on(const BaseMechanicalState&) const { return true; }

bool ProjectiveConstraint::acts_on(const BaseMechanicalState&) const { return true; }

MechanicalObject<Vec3Types>& vec3_state_of(const Object& o) {
    if (o.node())
        if (auto* s = o.node()->find<MechanicalObject<Vec3Types>>()) return *s;
    if (o.node() && o.node()->find<MechanicalObject<Rigid3Types>>())
        throw o.error("needs a Vec3d mechanical state in its node; Rigid3d is not supported by this component yet");
    throw o.error("needs a mechanical state (MechanicalObject) in its node");
}

MechanicalObject<Rigid3Types>& rigid3_state_of(const Object& o) {
    if (o.node())
        if (auto* s = o.node()->find<MechanicalObject<Rigid3Types>>()) return *s;
    throw o.error("needs a Rigid3d mechanical state in its node");
}

}  // namespace settee::sim
