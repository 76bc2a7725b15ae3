// settee/sim/core/object.hpp — the base of every component of a scene (SOFA's BaseObject): a
// name, the class it was created as, where in which file, the node it lives in, and its fields.
//
// All simulation data lives in objects; nodes only point at them (node.hpp). Objects are created
// by an ObjectFactory from a scene element, get their fields set from its attributes, and are
// then initialised in scene order (init(): resolve links, load files, size vectors).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "settee/sim/core/field.hpp"
#include "settee/sim/io/scene_error.hpp"

namespace settee::sim {

class Node;
class Scene;

/// A component. Not copyable or movable (its fields point back at it).
class Object {
public:
    Object() = default;
    virtual ~Object() = default;
    Object(const Object&) = delete;
    Object& operator=(const Object&) = delete;

    [[nodiscard]] const std::string& name() const noexcept { return name_; }
    /// The class name it was created as (the scene element's tag, old names normalised).
    [[nodiscard]] const std::string& class_name() const noexcept { return class_name_; }
    [[nodiscard]] const io::SourceLocation& where() const noexcept { return where_; }
    /// The node holding it (null until added to one).
    [[nodiscard]] Node* node() const noexcept { return node_; }
    /// "/node/path/name" once added to a node (its name until then): unique in a scene, used for
    /// task and buffer names (StepBuilder::qualified).
    [[nodiscard]] const std::string& qualified_name() const noexcept { return node_ ? qualified_ : name_; }
    /// `<Class name="...">` for messages.
    [[nodiscard]] std::string label() const;
    /// A SceneError located at this object's element.
    [[nodiscard]] io::SceneError error(const std::string& message) const;

    /// Every declared field, in declaration order.
    [[nodiscard]] const std::vector<FieldBase*>& fields() const noexcept { return fields_; }
    /// The field called `name` (or with that old name), or nullptr.
    [[nodiscard]] FieldBase* find_field(std::string_view name) const noexcept;

    /// Called right after the object's attributes are applied, before later elements are
    /// created: loaders read their files here, so that `src="@loader"` can copy their fields.
    /// Throws SceneError.
    virtual void parsed(Scene& scene);

    /// Init order inside a node: lower first, element order among equals. States (-2) and
    /// mappings (-1, which size their output) come before the components that use them (0).
    [[nodiscard]] virtual int init_priority() const noexcept { return 0; }

    /// Called once per object after the whole scene is created, parents before children and in
    /// element order within a node: resolve links, read files, check values. Throws SceneError.
    virtual void init(Scene& scene);

private:
    friend class FieldBase;
    friend class Scene;

    std::string name_, class_name_, qualified_;
    io::SourceLocation where_;
    Node* node_ = nullptr;
    std::vector<FieldBase*> fields_;
};

}  // namespace settee::sim
