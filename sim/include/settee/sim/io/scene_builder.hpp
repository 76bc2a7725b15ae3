// settee/sim/io/scene_builder.hpp — a SceneDocument turned into a Scene of objects, by an
// ObjectFactory.
//
// What it does, element by element in document order:
// - root `<Node>`: `name`, `dt` (0.01), `gravity` (0 -9.81 0); other root attributes that SOFA
//   knows (`animate`, `time`, ...) are warnings, as any unused attribute.
// - `<Node>`: a child node named by `name`.
// - any other element: the factory creates the component (unknown class: SceneError, ignored
//   class: skipped); `name` names it (unnamed objects get their class name, numbered); every
//   other attribute sets the field of that name or old name, and a value that does not parse is
//   a SceneError naming file, line, element and attribute; an attribute no field has is a
//   warning (SOFA's "unused attribute") and the object keeps its default. `src="@loader"` then
//   copies every field of the loader that this object also has, except `filename` and fields
//   set explicitly; Object::parsed() runs.
// After the last element, Scene::init() runs every object's init() in scene order.
#pragma once

#include "settee/sim/core/object_factory.hpp"
#include "settee/sim/core/scene.hpp"
#include "settee/sim/io/scene_file.hpp"

namespace settee::sim::io {

/// Builds and initialises the scene of `doc`. Throws SceneError.
[[nodiscard]] Scene build_scene(const SceneDocument& doc, const ObjectFactory& factory, const DataPath& data_path = {});

}  // namespace settee::sim::io
