// CollisionModel (collision_model.hpp).
#include "settee/sim/collision/collision_model.hpp"

#include <algorithm>
#include <array>
#include <map>
#include <string>

#include "settee/sim/core/node.hpp"
#include "settee/sim/mechanics/behavior.hpp"
#include "settee/sim/topology/topology.hpp"

namespace settee::sim {

namespace {

/// Distinct elements by their sorted vertices, in order of first appearance.
template <std::size_t N>
class Distinct {
public:
    void add(std::array<std::uint32_t, N> e) {
        std::array<std::uint32_t, N> key = e;
        std::sort(key.begin(), key.end());
        if (seen_.emplace(key, out_.size()).second) out_.push_back(e);
    }
    [[nodiscard]] const std::vector<std::array<std::uint32_t, N>>& list() const noexcept { return out_; }

private:
    std::map<std::array<std::uint32_t, N>, std::size_t> seen_;
    std::vector<std::array<std::uint32_t, N>> out_;
};

std::vector<Triangle> surface_triangles(const Topology& t) {
    std::vector<Triangle> out(t.triangles().begin(), t.triangles().end());
    for (const Quad& q : t.quads()) {
        out.push_back({q[0], q[1], q[2]});
        out.push_back({q[0], q[2], q[3]});
    }
    if (!out.empty()) return out;
    Distinct<3> tri;
    for (const Tetrahedron& e : t.tetrahedra()) {
        tri.add({e[0], e[1], e[2]});
        tri.add({e[0], e[1], e[3]});
        tri.add({e[0], e[2], e[3]});
        tri.add({e[1], e[2], e[3]});
    }
    out = tri.list();
    Distinct<4> quad;
    // The six faces of a hexahedron in SOFA's vertex order (bottom 0123, top 4567).
    static constexpr std::array<std::array<int, 4>, 6> kFaces{
        {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}}};
    for (const Hexahedron& h : t.hexahedra())
        for (const auto& f : kFaces) quad.add({h[f[0]], h[f[1]], h[f[2]], h[f[3]]});
    for (const Quad& q : quad.list()) {
        out.push_back({q[0], q[1], q[2]});
        out.push_back({q[0], q[2], q[3]});
    }
    return out;
}

std::vector<Edge> edges_of(const Topology& t) {
    if (!t.edges().empty()) return {t.edges().begin(), t.edges().end()};
    Distinct<2> e;
    for (const Triangle& f : surface_triangles(t))
        for (int j = 0; j < 3; ++j) e.add({f[j], f[(j + 1) % 3]});
    return e.list();
}

std::vector<std::string> tokens(const std::string& s) {
    std::vector<std::string> out;
    for (std::string_view t : split_tokens(s)) out.emplace_back(t);
    return out;
}

}  // namespace

CollisionModel::CollisionModel(Kind kind) : kind_(kind) { contact_distance.alias("proximity"); }

const char* CollisionModel::kind_name() const noexcept {
    switch (kind_) {
        case Kind::sphere: return "sphere";
        case Kind::point: return "point";
        case Kind::line: return "line";
        case Kind::triangle: return "triangle";
    }
    return "?";
}

void CollisionModel::init(Scene&) {
    if (!node()->find<BaseMechanicalState>()) throw error("a collision model needs a mechanical state in its node");
    state_ = &vec3_state_of(*this);
    if (kind_ == Kind::sphere && !(*radius > 0)) throw error("field 'radius' must be positive");
    if (!(*contact_stiffness >= 0)) throw error("field 'contactStiffness' must not be negative");
    if (!(*contact_distance >= 0)) throw error("field 'contactDistance' must not be negative");
    elements_.clear();
    const std::size_t n = state_->size();
    const Topology* topo = node()->find_in_context<Topology>();
    neighbour_begin_.clear();
    neighbours_.clear();
    if (*self_collision && topo) {
        // Vertex neighbours by the edges a line model would take (SOFA's VerticesAroundVertex).
        std::vector<std::vector<std::uint32_t>> around(n);
        for (const Edge& ed : edges_of(*topo)) {
            if (ed[0] >= n || ed[1] >= n || ed[0] == ed[1]) continue;  // a bad index fails below for meshes
            around[ed[0]].push_back(ed[1]);
            around[ed[1]].push_back(ed[0]);
        }
        neighbour_begin_.assign(n + 1, 0);
        for (std::size_t i = 0; i < n; ++i) {
            std::sort(around[i].begin(), around[i].end());
            around[i].erase(std::unique(around[i].begin(), around[i].end()), around[i].end());
            neighbour_begin_[i + 1] = neighbour_begin_[i] + static_cast<std::uint32_t>(around[i].size());
            neighbours_.insert(neighbours_.end(), around[i].begin(), around[i].end());
        }
    }
    if (kind_ == Kind::sphere || kind_ == Kind::point) {
        for (std::uint32_t i = 0; i < n; ++i) {
            CollisionElement e;
            e.v[0] = i;
            e.radius = kind_ == Kind::sphere ? *radius : 0.0;
            elements_.push_back(e);
        }
        return;
    }
    if (!topo) throw error(std::string("a ") + kind_name() + " collision model needs a topology (MeshTopology) in its context");
    const auto check = [&](std::uint32_t i) {
        if (i >= n)
            throw error("the topology's point " + std::to_string(i) + " is not a point of the " + std::to_string(n) +
                        "-point state " + state_->label());
        return i;
    };
    if (kind_ == Kind::line) {
        for (const Edge& ed : edges_of(*topo)) {
            CollisionElement e;
            e.v = {check(ed[0]), check(ed[1]), 0};
            e.count = 2;
            elements_.push_back(e);
        }
    } else {
        for (const Triangle& t : surface_triangles(*topo)) {
            CollisionElement e;
            e.v = {check(t[0]), check(t[1]), check(t[2])};
            e.count = 3;
            elements_.push_back(e);
        }
        // Owners: the lowest-numbered triangle with the vertex, with the edge.
        namespace F = triangle_flag;
        std::vector<std::int64_t> vertex_owner(n, -1);
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> edge_owner;
        flags_.assign(elements_.size(), 0);
        static constexpr std::array<std::uint8_t, 3> kPoint{F::p1, F::p2, F::p3};
        static constexpr std::array<std::uint8_t, 3> kOpposite{F::e23, F::e31, F::e12};  // edge j: opposite vertex j
        for (std::size_t i = 0; i < elements_.size(); ++i) {
            const auto& v = elements_[i].v;
            for (int j = 0; j < 3; ++j) {
                if (vertex_owner[v[j]] < 0) {
                    vertex_owner[v[j]] = static_cast<std::int64_t>(i);
                    flags_[i] |= kPoint[j];
                }
                const std::uint32_t a = v[(j + 1) % 3], b = v[(j + 2) % 3];
                if (edge_owner.emplace(std::pair{std::min(a, b), std::max(a, b)}, i).second) flags_[i] |= kOpposite[j];
            }
        }
    }
}

Aabb CollisionModel::bounding_box(std::span<const Vec3> x) const {
    Aabb b;
    if (kind_ == Kind::sphere) {
        for (const CollisionElement& e : elements_) b.add(x[e.v[0]], e.radius);
        return b;
    }
    if (kind_ == Kind::point) {
        for (const Vec3& p : x) b.add(p);
        return b;
    }
    for (const CollisionElement& e : elements_)
        for (std::uint8_t k = 0; k < e.count; ++k) b.add(x[e.v[k]]);
    return b;
}

bool CollisionModel::can_collide_with(const CollisionModel& other) const {
    // SOFA's broad phase pairs a model with itself when it is simulated and its flag is set.
    if (&other == this) return *self_collision && *simulated;
    if (!*simulated && !*other.simulated) return false;
    // One node: SOFA's canCollideWith answers with the asking model's flag, and the broad phase
    // asks both ways; groups are not looked at.
    if (other.node() == node()) return *self_collision && *other.self_collision;
    const std::vector<std::string> mine = tokens(*group), theirs = tokens(*other.group);
    for (const std::string& g : mine)
        if (std::find(theirs.begin(), theirs.end(), g) != theirs.end()) return false;
    return true;
}

}  // namespace settee::sim
