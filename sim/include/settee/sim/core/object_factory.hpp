// settee/sim/core/object_factory.hpp — which component classes a scene may name, and how each is
// created. An object, not a global registry: two factories (say, with and without a user's own
// components) can live in one process.
//
//   ObjectFactory f;
//   f.add("UniformMass", [](const CreationContext& c) { return make_uniform_mass(c); });
//   f.alias("FixedConstraint", "FixedProjectiveConstraint");   // an old name
//   f.ignore("VisualStyle", "display only");
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "settee/sim/core/object.hpp"
#include "settee/sim/io/scene_file.hpp"

namespace settee::sim {

class Node;
class Scene;

/// What a creator sees: the element, the node the object will join, the scene so far, and the
/// template asked for (the element's `template` attribute, "" when absent: the creator then
/// follows the node's mechanical state, as SOFA does).
struct CreationContext {
    const io::SceneElement& element;
    Node& node;
    Scene& scene;
    std::string_view template_name;
};

/// Class name -> creator.
class ObjectFactory {
public:
    /// Returns the new object, or nullptr when the template is not supported (the builder then
    /// reports that); may throw SceneError for other reasons.
    using Creator = std::function<std::unique_ptr<Object>(const CreationContext&)>;

    /// Registers `class_name`. A second registration of the same name replaces the first.
    void add(std::string class_name, Creator creator);
    /// `old_name` creates `class_name` (which must be added, before or after).
    void alias(std::string old_name, std::string class_name);
    /// Elements of this class are accepted and skipped (`reason` goes into the scene's notes).
    void ignore(std::string class_name, std::string reason);

    /// The class `name` creates (aliases followed), or "" when unknown. Ignored classes map to
    /// themselves.
    [[nodiscard]] std::string canonical(std::string_view name) const;
    [[nodiscard]] bool is_ignored(std::string_view name) const;
    /// Creates an object of the element's class; throws SceneError naming the element for an
    /// unknown class (with the nearest known names) or an unsupported template.
    [[nodiscard]] std::unique_ptr<Object> create(const CreationContext& context) const;
    /// Every class name, aliases included, sorted.
    [[nodiscard]] std::vector<std::string> class_names() const;

private:
    std::map<std::string, Creator, std::less<>> creators_;
    std::map<std::string, std::string, std::less<>> aliases_;
    std::map<std::string, std::string, std::less<>> ignored_;
};

}  // namespace settee::sim
