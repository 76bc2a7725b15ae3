// settee/sim/components.hpp — the factory of every component settee implements, under SOFA's
// class names and old names, plus the SOFA elements that are accepted and ignored
// (RequiredPlugin, VisualStyle, DefaultAnimationLoop).
//
//   ObjectFactory factory = default_factory();
//   factory.add("MyForceField", ...);   // a user's own component beside ours
#pragma once

#include <string_view>

#include "settee/sim/core/object_factory.hpp"

namespace settee::sim {

/// The two state templates, as a scene names them.
enum class StateTemplate { vec3, rigid3 };

/// "Vec3", "Vec3d" -> vec3; "Rigid3", "Rigid3d", "Rigid" -> rigid3. Anything else throws
/// std::invalid_argument naming the supported templates.
[[nodiscard]] StateTemplate parse_state_template(std::string_view name);

/// The template a component created in `context` follows: its own `template` attribute, else
/// the mechanical state already in its node (or the nearest ancestor's), else Vec3.
[[nodiscard]] StateTemplate template_in_context(const CreationContext& context);

/// A factory with every implemented component registered.
[[nodiscard]] ObjectFactory default_factory();

}  // namespace settee::sim
