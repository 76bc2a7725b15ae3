// Object, FieldBase registration, Node and Scene (object.hpp, field.hpp, node.hpp, scene.hpp).
#include "settee/sim/core/object.hpp"

#include <algorithm>
#include <stdexcept>

#include "settee/sim/core/node.hpp"
#include "settee/sim/core/scene.hpp"

namespace settee::sim {

// ---- FieldBase ---------------------------------------------------------------------------------

FieldBase::FieldBase(Object& owner, std::string name, std::string help) : name_(std::move(name)), help_(std::move(help)) {
    owner.fields_.push_back(this);
}

void FieldBase::set_from_text(std::string_view text) {
    parse(text);
    set_ = true;
}

bool FieldBase::copy_from(const FieldBase& other) {
    if (!assign(other)) return false;
    set_ = true;
    return true;
}

// ---- Object ----------------------------------------------------------------------------------

std::string Object::label() const {
    std::string out = "<" + class_name_;
    if (!name_.empty()) out += " name=\"" + name_ + "\"";
    return out + ">";
}

io::SceneError Object::error(const std::string& message) const { return io::SceneError(where_, label(), message); }

FieldBase* Object::find_field(std::string_view name) const noexcept {
    for (FieldBase* f : fields_) {
        if (f->name() == name) return f;
        for (const std::string& a : f->aliases())
            if (a == name) return f;
    }
    return nullptr;
}

void Object::parsed(Scene&) {}
void Object::init(Scene&) {}

// ---- Node --------------------------------------------------------------------------------------

std::string Node::make_path() const {
    if (!parent_) return "/";
    const std::string& up = parent_->path();
    return (up == "/" ? up : up + "/") + name_;
}

Node* Node::child(std::string_view name) const noexcept {
    for (Node* c : children_)
        if (c->name() == name) return c;
    return nullptr;
}

Object* Node::object(std::string_view name) const noexcept {
    for (Object* o : objects_)
        if (o->name() == name) return o;
    return nullptr;
}

// ---- Scene -------------------------------------------------------------------------------------

Scene::Scene(std::string root_name, io::SourceLocation where) {
    nodes_.push_back(std::make_unique<Node>(std::move(root_name), nullptr, std::move(where)));
    root_ = nodes_.back().get();
}
Scene::Scene(Scene&&) noexcept = default;
Scene& Scene::operator=(Scene&&) noexcept = default;
Scene::~Scene() = default;

Node& Scene::add_node(Node& parent, std::string name, io::SourceLocation where) {
    return add_node(parent, parent.children_.size(), std::move(name), std::move(where));
}

Node& Scene::add_node(Node& parent, std::size_t position, std::string name, io::SourceLocation where) {
    if (position > parent.children_.size())
        throw std::invalid_argument("node " + parent.path() + " has no child position " + std::to_string(position));
    nodes_.push_back(std::make_unique<Node>(std::move(name), &parent, std::move(where)));
    parent.children_.insert(parent.children_.begin() + static_cast<std::ptrdiff_t>(position), nodes_.back().get());
    return *nodes_.back();
}

Object& Scene::add_object(Node& node, std::unique_ptr<Object> object, std::string name, std::string class_name,
                          io::SourceLocation where) {
    return add_object(node, node.objects_.size(), std::move(object), std::move(name), std::move(class_name),
                      std::move(where));
}

Object& Scene::add_object(Node& node, std::size_t position, std::unique_ptr<Object> object, std::string name,
                          std::string class_name, io::SourceLocation where) {
    if (position > node.objects_.size())
        throw std::invalid_argument("node " + node.path() + " has no object position " + std::to_string(position));
    if (name.empty()) {
        // SOFA names unnamed objects after their class, numbered from 1 when taken.
        name = class_name;
        for (int k = 1; node.object(name); ++k) name = class_name + std::to_string(k);
    }
    object->name_ = std::move(name);
    object->class_name_ = std::move(class_name);
    object->where_ = std::move(where);
    object->node_ = &node;
    object->qualified_ = (node.path() == "/" ? node.path() : node.path() + "/") + object->name_;
    node.objects_.insert(node.objects_.begin() + static_cast<std::ptrdiff_t>(position), object.get());
    objects_.push_back(std::move(object));
    return *objects_.back();
}

void Scene::remove_object(Object& object) {
    const auto owned = std::find_if(objects_.begin(), objects_.end(), [&](const auto& o) { return o.get() == &object; });
    if (owned == objects_.end()) throw std::invalid_argument(object.label() + " is not an object of this scene");
    if (Node* n = object.node_) n->objects_.erase(std::find(n->objects_.begin(), n->objects_.end(), &object));
    objects_.erase(owned);
}

void Scene::remove_node(Node& node) {
    if (&node == root_) throw std::invalid_argument("the root node cannot be removed");
    const auto owned = std::find_if(nodes_.begin(), nodes_.end(), [&](const auto& n) { return n.get() == &node; });
    if (owned == nodes_.end()) throw std::invalid_argument("node " + node.path() + " is not a node of this scene");
    // Children first (copies: removal edits the lists), then the objects, last object first so
    // that each erase finds its object at the end of the node's list.
    const std::vector<Node*> kids(node.children_.begin(), node.children_.end());
    for (auto it = kids.rbegin(); it != kids.rend(); ++it) remove_node(**it);
    const std::vector<Object*> objects(node.objects_.begin(), node.objects_.end());
    for (auto it = objects.rbegin(); it != objects.rend(); ++it) remove_object(**it);
    if (Node* parent = node.parent_)
        parent->children_.erase(std::find(parent->children_.begin(), parent->children_.end(), &node));
    nodes_.erase(std::find_if(nodes_.begin(), nodes_.end(), [&](const auto& n) { return n.get() == &node; }));
}

LinkTarget Scene::resolve_link(const Node& from, std::string_view link) const {
    if (link.empty() || link.front() != '@') throw std::invalid_argument("a link starts with '@'");
    link.remove_prefix(1);
    const Node* at = &from;
    if (!link.empty() && link.front() == '/') {
        at = root_;
        link.remove_prefix(1);
    } else if (link.find('/') == std::string_view::npos && link != "." && link != ".." && !link.empty()) {
        // A bare name: this node's objects, then the ancestors'; then a child node.
        for (const Node* n = &from; n; n = n->parent())
            if (Object* o = n->object(link)) return {nullptr, o};
        if (Node* c = from.child(link)) return {c, nullptr};
        return {};
    }
    // A path: every part but the last walks nodes; the last names an object or a node.
    while (!link.empty()) {
        const std::size_t cut = link.find('/');
        const std::string_view part = link.substr(0, cut);
        const bool last = cut == std::string_view::npos || cut + 1 == link.size();
        link.remove_prefix(cut == std::string_view::npos ? link.size() : cut + 1);
        if (part == ".") continue;
        if (part == "..") {
            if (!at->parent()) return {};
            at = at->parent();
            continue;
        }
        if (part.empty()) continue;
        if (last && cut == std::string_view::npos)
            if (Object* o = at->object(part)) return {nullptr, o};
        Node* c = at->child(part);
        if (!c) return {};
        at = c;
    }
    return {const_cast<Node*>(at), nullptr};
}

std::filesystem::path Scene::resolve_file(const Object& asker, std::string_view name) const {
    if (name.empty()) throw asker.error("no file name given");
    if (auto p = data_path.resolve(name, folder)) return *p;
    throw asker.error("file '" + std::string(name) + "' not found; looked in " + data_path.describe(folder));
}

std::vector<Object*> Scene::objects_in_order() const {
    std::vector<Object*> out;
    out.reserve(objects_.size());
    std::vector<const Node*> stack{root_};
    while (!stack.empty()) {
        const Node* n = stack.back();
        stack.pop_back();
        for (Object* o : n->objects()) out.push_back(o);
        const auto kids = n->children();
        for (auto it = kids.rbegin(); it != kids.rend(); ++it) stack.push_back(*it);
    }
    return out;
}

void Scene::init() {
    std::vector<const Node*> stack{root_};
    std::vector<Object*> objects;
    while (!stack.empty()) {
        const Node* n = stack.back();
        stack.pop_back();
        objects.assign(n->objects().begin(), n->objects().end());
        std::stable_sort(objects.begin(), objects.end(),
                         [](const Object* a, const Object* b) { return a->init_priority() < b->init_priority(); });
        for (Object* o : objects) o->init(*this);
        const auto kids = n->children();
        for (auto it = kids.rbegin(); it != kids.rend(); ++it) stack.push_back(*it);
    }
}

}  // namespace settee::sim
