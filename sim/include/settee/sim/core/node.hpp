// settee/sim/core/node.hpp — a node of the scene graph: a name, a parent, child nodes and the
// objects it holds. Nothing else: all data lives in the objects (the talk's rule), and every
// computation is an action visiting nodes.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "settee/sim/io/scene_error.hpp"

namespace settee::sim {

class Object;

/// A scene-graph node. Owned by its Scene; holds pointers only.
class Node {
public:
    Node(std::string name, Node* parent, io::SourceLocation where)
        : name_(std::move(name)), parent_(parent), where_(std::move(where)), path_(make_path()) {}
    Node(const Node&) = delete;
    Node& operator=(const Node&) = delete;

    [[nodiscard]] const std::string& name() const noexcept { return name_; }
    [[nodiscard]] Node* parent() const noexcept { return parent_; }
    [[nodiscard]] std::span<Node* const> children() const noexcept { return children_; }
    [[nodiscard]] std::span<Object* const> objects() const noexcept { return objects_; }
    [[nodiscard]] const io::SourceLocation& where() const noexcept { return where_; }
    /// 0 for the root.
    [[nodiscard]] int depth() const noexcept { return parent_ ? parent_->depth() + 1 : 0; }
    /// "/Chain/FEM" (the root is "/"). Made once: a node's name and parent never change, and
    /// task and buffer names are built from paths at every emission of a step graph.
    [[nodiscard]] const std::string& path() const noexcept { return path_; }

    /// The child node `name`, or nullptr.
    [[nodiscard]] Node* child(std::string_view name) const noexcept;
    /// The object `name` held by this node (not its children), or nullptr.
    [[nodiscard]] Object* object(std::string_view name) const noexcept;
    /// The first object of this node of type T, or nullptr.
    template <class T>
    [[nodiscard]] T* find() const noexcept {
        for (Object* o : objects_)
            if (auto* t = dynamic_cast<T*>(o)) return t;
        return nullptr;
    }
    /// The first object of type T in this node or, failing that, the nearest ancestor (SOFA's
    /// "context": a solver or a state seen from below), or nullptr.
    template <class T>
    [[nodiscard]] T* find_in_context() const noexcept {
        for (const Node* n = this; n; n = n->parent_)
            if (T* t = n->find<T>()) return t;
        return nullptr;
    }

private:
    friend class Scene;

    std::string name_;
    Node* parent_;
    io::SourceLocation where_;
    std::vector<Node*> children_;
    std::vector<Object*> objects_;
    std::string path_;

    [[nodiscard]] std::string make_path() const;
};

}  // namespace settee::sim
