// settee/sim/core/types.hpp — the value types of mechanical states: 3-vectors and rigid frames,
// as SOFA's Vec3d and Rigid3d templates.
//
// Rigid3 coordinates are written `x y z qx qy qz qw` (position, then a unit quaternion with w
// last), their derivatives `vx vy vz wx wy wz` (linear, then angular velocity, world frame).
#pragma once

#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace settee::sim {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

/// A rigid frame: the position of its origin and its orientation.
struct RigidCoord {
    Vec3 center = Vec3::Zero();
    Quat orientation = Quat::Identity();

    friend bool operator==(const RigidCoord& a, const RigidCoord& b) {
        return a.center == b.center && a.orientation.coeffs() == b.orientation.coeffs();
    }
};

/// A rigid velocity or force: linear part and angular part (velocity / torque).
struct RigidDeriv {
    Vec3 linear = Vec3::Zero();
    Vec3 angular = Vec3::Zero();

    friend bool operator==(const RigidDeriv&, const RigidDeriv&) = default;
};

/// The two templates of a mechanical state.
struct Vec3Types {
    using Coord = Vec3;
    using Deriv = Vec3;
    static constexpr int coord_size = 3;
    static constexpr int deriv_size = 3;
    static constexpr std::string_view name = "Vec3d";
};
struct Rigid3Types {
    using Coord = RigidCoord;
    using Deriv = RigidDeriv;
    static constexpr int coord_size = 7;
    static constexpr int deriv_size = 6;
    static constexpr std::string_view name = "Rigid3d";
};

/// SOFA's Euler angles in degrees: rotation about X first, then Y, then Z (fixed axes), i.e.
/// q = qz(rz) * qy(ry) * qx(rx).
[[nodiscard]] Quat rotation_from_degrees(const Vec3& xyz_degrees);

// Field parsing for state vectors (see field.hpp): 7 / 6 numbers per element. Quaternions are
// normalised on input (SOFA writes them with 6 digits).
void parse_value(std::string_view text, std::vector<RigidCoord>& out);
void parse_value(std::string_view text, std::vector<RigidDeriv>& out);

}  // namespace settee::sim
