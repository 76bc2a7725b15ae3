// MechanicalObject (mechanical_state.hpp).
#include "settee/sim/mechanics/mechanical_state.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "settee/sim/core/node.hpp"
#include "settee/sim/core/scene.hpp"
#include "settee/sim/topology/topology.hpp"

namespace settee::sim {

namespace {

void append(std::vector<double>& out, const Vec3& v) { out.insert(out.end(), {v.x(), v.y(), v.z()}); }
void append(std::vector<double>& out, const RigidCoord& c) {
    append(out, c.center);
    out.insert(out.end(), {c.orientation.x(), c.orientation.y(), c.orientation.z(), c.orientation.w()});
}
void append(std::vector<double>& out, const RigidDeriv& d) {
    append(out, d.linear);
    append(out, d.angular);
}

Vec3 scaled(const Vec3& p, double k) { return p * k; }
RigidCoord scaled(const RigidCoord& c, double k) { return RigidCoord{c.center * k, c.orientation}; }

/// Sizes `f` to `n` elements. A shorter given vector is padded with zeros, as SOFA resizes its
/// state vectors (its scenes write velocity="0 0 0" for any number of points); a warning says
/// so unless the given values were all zero. A longer one is an error.
template <class T>
void fit(Scene& scene, const Object& owner, const char* name, Field<std::vector<T>>& f, std::size_t n) {
    std::vector<T>& v = f.value();
    if (v.size() > n)
        throw owner.error(std::string("field '") + name + "' has " + std::to_string(v.size()) + " elements, position has " +
                          std::to_string(n));
    if (v.size() == n) return;
    const bool all_zero = std::all_of(v.begin(), v.end(), [](const T& x) { return x == zero_value<T>(); });
    if (!all_zero)
        scene.warn(io::Diagnostic{owner.where(), owner.label(),
                                  std::string("field '") + name + "' has " + std::to_string(v.size()) +
                                      " elements for " + std::to_string(n) + " positions: padded with zeros"});
    v.resize(n, zero_value<T>());
}

}  // namespace

template <class DataTypes>
MechanicalObject<DataTypes>::MechanicalObject() {
    rest_position.alias("restPosition");
}

template <class DataTypes>
void MechanicalObject<DataTypes>::init(Scene& scene) {
    std::vector<Coord>& x = position.value();
    if (x.empty()) {
        const Node* here = this->node();
        const Topology* topo = here ? here->template find<Topology>() : nullptr;
        if constexpr (std::is_same_v<Coord, Vec3>) {
            if (topo && !topo->points().empty()) x.assign(topo->points().begin(), topo->points().end());
        }
        if (x.empty()) x.assign(1, zero_value<Coord>());
    }
    for (Coord& c : x) c = placement.apply(c);
    if (rest_position->empty()) {
        rest_position.value() = x;
        if (*rest_scale != 1.0)
            for (Coord& c : rest_position.value()) c = scaled(c, *rest_scale);
    } else if (rest_position->size() != x.size()) {
        throw error("field 'rest_position' has " + std::to_string(rest_position->size()) + " elements, position has " +
                    std::to_string(x.size()));
    }
    fit(scene, *this, "velocity", velocity, x.size());
    fit(scene, *this, "force", force, x.size());
    fit(scene, *this, "externalForce", external_force, x.size());
    fit(scene, *this, "derivX", deriv_x, x.size());
}

template <class DataTypes>
void MechanicalObject<DataTypes>::resize(std::size_t n) {
    position.value().resize(n, zero_value<Coord>());
    rest_position.value().resize(n, zero_value<Coord>());
    for (auto* f : {&velocity, &force, &external_force, &deriv_x}) f->value().resize(n, zero_value<Deriv>());
    for (auto& [id, v] : work_) v.resize(n, zero_value<Deriv>());
}

template <class DataTypes>
std::vector<typename DataTypes::Coord>& MechanicalObject<DataTypes>::coord(int id) {
    if (id == vec::position) return position.value();
    if (id == vec::rest_position) return rest_position.value();
    throw std::invalid_argument(label() + ": no coordinate vector " + std::to_string(id));
}

template <class DataTypes>
std::vector<typename DataTypes::Deriv>& MechanicalObject<DataTypes>::deriv(int id) {
    if (id == vec::velocity) return velocity.value();
    if (id == vec::force) return force.value();
    auto it = work_.find(id);
    if (it == work_.end()) it = work_.emplace(id, std::vector<Deriv>(size(), zero_value<Deriv>())).first;
    return it->second;
}

template <class DataTypes>
std::string MechanicalObject<DataTypes>::deriv_name(int id) {
    switch (id) {
    case vec::velocity: return "v";
    case vec::force: return "f";
    case vec::acceleration: return "a";
    case vec::dx: return "dx";
    case vec::df: return "df";
    case vec::interaction_force: return "fi";
    default: return "w" + std::to_string(id);
    }
}

template <class DataTypes>
void MechanicalObject<DataTypes>::flatten_position(std::vector<double>& out) const {
    out.clear();
    out.reserve(size() * DataTypes::coord_size);
    for (const Coord& c : *position) append(out, c);
}

template <class DataTypes>
void MechanicalObject<DataTypes>::flatten_velocity(std::vector<double>& out) const {
    out.clear();
    out.reserve(size() * DataTypes::deriv_size);
    for (const Deriv& d : *velocity) append(out, d);
}

template class MechanicalObject<Vec3Types>;
template class MechanicalObject<Rigid3Types>;

}  // namespace settee::sim
