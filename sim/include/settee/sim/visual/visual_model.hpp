// settee/sim/visual/visual_model.hpp — SOFA's visual nodes: an OglModel / VisualModel holds a
// surface (`src="@loader"` copies `position` and `triangles`), and a VisualMapping feeds its
// points from a simulated state.
//
// When: SOFA updates visual mappings at the end of the animation step, after every solve and
// its final propagation. settee does the same: Simulation emits every VisualMapping's update
// after the whole Animate action, so its tasks read the step's final positions (the runtime
// orders them after the last writers of what they read). A visual model without a mapping keeps
// the points it was loaded with. Nothing is drawn.
#pragma once

#include <string>
#include <vector>

#include "settee/sim/core/field.hpp"
#include "settee/sim/core/object.hpp"
#include "settee/sim/core/placement.hpp"
#include "settee/sim/core/types.hpp"
#include "settee/sim/simulation/step_builder.hpp"

namespace settee::sim {

/// SOFA's OglModel and VisualModel: a surface, moved by its node's VisualMapping if it has one.
/// Its own transform (translation / dx.., rotation / rx.., scale3d / scale / sx..; core/
/// placement.hpp) is applied to its points once, at init, before any mapping reads them: a
/// barycentric mapping then locates the placed points in its input, and a rigid one takes them
/// as local coordinates.
class VisualModel final : public Object {
public:
    Field<std::vector<Vec3>> position{*this, "position", {}, "the surface's points (from src)"};
    Field<std::vector<unsigned>> triangles{*this, "triangles", {}, "3 indices per triangle (from src)"};
    Field<std::string> color{*this, "color", "", "display only"};
    Placement placement{*this};

    /// Before the mappings (their default priority 0), with the states.
    [[nodiscard]] int init_priority() const noexcept override { return -2; }
    void init(Scene& scene) override;
};

/// The visual model a visual mapping's `output` link names (the object, or the visual model of
/// the node it names), for `mapping`, whose node must have no mechanical state (else the mapping
/// would be a mechanical one: its state was declared after it). Throws `mapping`'s SceneError
/// naming the link; `kind` is the mapping's component name, for the message.
VisualModel& visual_output(Scene& scene, const Object& mapping, const std::string& link, const char* kind);

/// Computes a visual model's points from a state once per step (see the top of the file).
class VisualMapping : public Object {
public:
    /// Emits the tasks that write the visual model's points from the input's positions.
    virtual void emit_update_visual(StepBuilder& sb) = 0;
};

}  // namespace settee::sim
