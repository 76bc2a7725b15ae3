// settee/sim/mechanics/mechanical_state.hpp — MechanicalObject: the degrees of freedom of a node
// (positions, velocities, forces) in one of two templates, Vec3d and Rigid3d.
//
// Fields as in SOFA: `position`, `velocity`, `rest_position`, `force`, `externalForce`, and the
// initial transform: `translation` / `dx dy dz`, `rotation` / `rx ry rz` (degrees, X then Y then
// Z, fixed axes), `scale3d` / `scale` / `sx sy sz`. The per-axis attributes override the matching
// component of the vector fields. The transform is applied once, at init, to the positions (and
// a rigid frame's orientation): scale, rotate, translate. The rest shape is the transformed
// shape.
//
// Size at init: the `position` given; else the points of the node's topology (Vec3d); else one
// element at the origin (SOFA's rigid bodies rely on this: a Rigid3 state without position is one
// frame at the identity, as SOFA's reference states show). `velocity`, `force` and
// `externalForce` are padded with zeros to the size of `position` (SOFA's scenes write
// velocity="0 0 0" for any number of points; a warning says so when the given values are not all
// zero); a longer one is an error naming the field.
#pragma once

#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "settee/sim/core/field.hpp"
#include "settee/sim/core/object.hpp"
#include "settee/sim/core/placement.hpp"
#include "settee/sim/core/types.hpp"

namespace settee::sim {

/// Names of a state's vectors. Positions (coordinates) and derivatives (velocities, forces,
/// solver vectors) are separate kinds; a solver asks for its own work vectors from kFirstWork up.
namespace vec {
inline constexpr int position = 0;       ///< coordinate: x
inline constexpr int rest_position = 1;  ///< coordinate: the rest shape
inline constexpr int velocity = 0;       ///< derivative: v
inline constexpr int force = 1;          ///< derivative: f
inline constexpr int acceleration = 2;   ///< derivative: a (explicit solvers)
inline constexpr int dx = 3;             ///< derivative: dx (implicit solvers, mappings)
inline constexpr int df = 4;             ///< derivative: df
inline constexpr int interaction_force = 5;  ///< derivative: forces of the interaction force fields
                                             ///< of solver-less nodes, evaluated before the solvers run
inline constexpr int kFirstWork = 8;     ///< first id free for a solver's own vectors
}  // namespace vec

/// What every mechanical state offers, whatever its template.
class BaseMechanicalState : public Object {
public:
    [[nodiscard]] int init_priority() const noexcept override { return -2; }

    /// Number of elements (points or frames).
    [[nodiscard]] virtual std::size_t size() const noexcept = 0;
    /// "Vec3d" or "Rigid3d".
    [[nodiscard]] virtual std::string_view template_name() const noexcept = 0;
    /// Positions and velocities flattened as in SOFA's state files (7 / 6 numbers per frame).
    virtual void flatten_position(std::vector<double>& out) const = 0;
    virtual void flatten_velocity(std::vector<double>& out) const = 0;
};

/// SOFA's MechanicalObject for DataTypes Vec3Types or Rigid3Types.
template <class DataTypes>
class MechanicalObject final : public BaseMechanicalState {
public:
    using Coord = typename DataTypes::Coord;
    using Deriv = typename DataTypes::Deriv;

    MechanicalObject();

    [[nodiscard]] std::size_t size() const noexcept override { return position->size(); }
    [[nodiscard]] std::string_view template_name() const noexcept override { return DataTypes::name; }
    void flatten_position(std::vector<double>& out) const override;
    void flatten_velocity(std::vector<double>& out) const override;

    void init(Scene& scene) override;

    /// Sets the number of elements: every vector is resized (new elements zero). For mappings,
    /// whose output takes its size from the input.
    void resize(std::size_t n);

    /// Coordinate vector `id` (vec::position, vec::rest_position).
    [[nodiscard]] std::vector<Coord>& coord(int id);
    /// Derivative vector `id` (vec::velocity, vec::force, or any other id: a work vector,
    /// created zero-filled at the state's size on first use; its address is stable).
    [[nodiscard]] std::vector<Deriv>& deriv(int id);
    /// A short name of vector `id` for buffer names ("v", "f", "a", "dx", "w9", ...).
    [[nodiscard]] static std::string deriv_name(int id);

    /// The initial transform, after the per-axis attributes are folded in.
    [[nodiscard]] Vec3 effective_translation() const { return placement.effective_translation(); }
    [[nodiscard]] Vec3 effective_rotation() const { return placement.effective_rotation(); }
    [[nodiscard]] Vec3 effective_scale() const { return placement.effective_scale(); }

    Field<std::vector<Coord>> position{*this, "position", {}};
    Field<std::vector<Deriv>> velocity{*this, "velocity", {}};
    Field<std::vector<Coord>> rest_position{*this, "rest_position", {}};
    Field<std::vector<Deriv>> force{*this, "force", {}};
    Field<std::vector<Deriv>> external_force{*this, "externalForce", {}};
    Field<std::vector<Deriv>> deriv_x{*this, "derivX", {}, "dx vector (kept for SOFA's scenes)"};
    Placement placement{*this};  ///< translation, rotation, scale3d, dx ... sz (core/placement.hpp)
    Field<double> rest_scale{*this, "restScale", 1.0, "scale of the rest shape relative to the initial one"};
    Field<bool> show_object{*this, "showObject", false, "display only"};
    Field<double> show_object_scale{*this, "showObjectScale", 1.0, "display only"};

private:
    std::map<int, std::vector<Deriv>> work_;  // node-based: addresses stay put as ids are added
};

extern template class MechanicalObject<Vec3Types>;
extern template class MechanicalObject<Rigid3Types>;

}  // namespace settee::sim
