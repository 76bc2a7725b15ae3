// settee/sim/core/scene.hpp — a whole scene: owns every node and object, the root's settings
// (dt, gravity), where its files are found, and the warnings its reading produced.
//
// Links between objects are written as in SOFA and resolved here (resolve_link):
//   "@name"        the object `name` in the node, else in the nearest ancestor that has one,
//                  else the child node `name`
//   "@../name"     in the parent node;  "@./name" in this node only;  "@A/B/name" down the tree
//   "@/A/B/name"   from the root
//   "@..", "@../", "@.", "@./", "@A/"  the node itself (a mapping's input/output state)
//
//   Scene scene = io::build_scene(io::read_scene_file(path, roots), factory);
//   for (const io::Diagnostic& w : scene.warnings()) std::cerr << w.to_string() << '\n';
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "settee/sim/core/node.hpp"
#include "settee/sim/core/object.hpp"
#include "settee/sim/io/data_path.hpp"
#include "settee/sim/io/scene_error.hpp"

namespace settee::sim {

/// What a link points at: an object, or a node (a mapping's input="@.." names a node whose
/// state is meant). Exactly one is non-null when resolution succeeds.
struct LinkTarget {
    Node* node = nullptr;
    Object* object = nullptr;
};

/// A scene. Move-only; nodes and objects keep their addresses for the scene's lifetime.
class Scene {
public:
    explicit Scene(std::string root_name = "root", io::SourceLocation where = {});
    Scene(Scene&&) noexcept;
    Scene& operator=(Scene&&) noexcept;
    ~Scene();

    [[nodiscard]] Node& root() noexcept { return *root_; }
    [[nodiscard]] const Node& root() const noexcept { return *root_; }

    /// A new child node of `parent`, last of its children.
    Node& add_node(Node& parent, std::string name, io::SourceLocation where = {});
    /// The same at index `position` of `parent`'s children (at most their count): the contact
    /// manager inserts a contact node where a rebuild of all of them in pair order would put it.
    Node& add_node(Node& parent, std::size_t position, std::string name, io::SourceLocation where = {});
    /// Takes ownership of `object`, names it and appends it to `node`'s objects. An empty name
    /// becomes the class name, made unique in the node as SOFA does ("MechanicalObject1", ...).
    Object& add_object(Node& node, std::unique_ptr<Object> object, std::string name, std::string class_name,
                       io::SourceLocation where = {});
    /// The same at index `position` of `node`'s objects (at most their count).
    Object& add_object(Node& node, std::size_t position, std::unique_ptr<Object> object, std::string name,
                       std::string class_name, io::SourceLocation where = {});

    /// Takes `object` out of its node and destroys it (the contact manager removes the force
    /// field of a contact that ended). Throws std::invalid_argument for an object of another scene.
    void remove_object(Object& object);
    /// Takes `node` out of its parent and destroys it with its subtree and their objects (the
    /// contact manager removes the contact nodes of a pair whose response ended). Throws
    /// std::invalid_argument for the root or a node of another scene.
    void remove_node(Node& node);

    /// Resolves `link` (see the file comment) from `from`; nullopt-like empty target when it
    /// names nothing. Throws std::invalid_argument when it does not start with '@'.
    [[nodiscard]] LinkTarget resolve_link(const Node& from, std::string_view link) const;
    /// resolve_link, as a T: throws `asker`'s SceneError naming the link when it resolves to
    /// nothing or to something that is not a T.
    template <class T>
    [[nodiscard]] T& link(const Object& asker, std::string_view field, std::string_view link_text) const {
        if (link_text.empty() || link_text.front() != '@')
            throw asker.error(std::string(field) + "=\"" + std::string(link_text) + "\": a link starts with '@'");
        const LinkTarget t = resolve_link(*asker.node(), link_text);
        if (t.object)
            if (auto* typed = dynamic_cast<T*>(t.object)) return *typed;
        throw asker.error(std::string(field) + "=\"" + std::string(link_text) + "\": " +
                          (t.object || t.node ? "not an object of the expected kind" : "names nothing in the scene"));
    }

    // ---- settings (root attributes) ---------------------------------------------------------
    double dt = 0.01;
    Eigen::Vector3d gravity{0, -9.81, 0};

    // ---- files --------------------------------------------------------------------------------
    /// Where relative file names of the scene start, and the data roots after it.
    std::filesystem::path folder;
    io::DataPath data_path;
    /// `name` resolved for `asker` (next to the scene, then the data roots); throws its
    /// SceneError with where it looked when the file does not exist.
    [[nodiscard]] std::filesystem::path resolve_file(const Object& asker, std::string_view name) const;

    // ---- diagnostics -----------------------------------------------------------------------------
    [[nodiscard]] const std::vector<io::Diagnostic>& warnings() const noexcept { return warnings_; }
    void warn(io::Diagnostic d) { warnings_.push_back(std::move(d)); }

    /// Every object in scene order: depth first, a node's objects before its children.
    [[nodiscard]] std::vector<Object*> objects_in_order() const;
    /// Calls Object::init on every object: nodes depth first (parents before children), a
    /// node's objects by init_priority, then element order.
    void init();

private:
    std::vector<std::unique_ptr<Node>> nodes_;
    std::vector<std::unique_ptr<Object>> objects_;
    Node* root_;
    std::vector<io::Diagnostic> warnings_;
};

}  // namespace settee::sim
