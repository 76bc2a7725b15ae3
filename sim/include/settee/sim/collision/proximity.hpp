// settee/sim/collision/proximity.hpp — the proximity tests of the narrow phase (SOFA's
// MinProximityIntersection), as plain functions on positions: what a contact between two
// collision elements is, and when there is one.
//
// A contact joins a point of the first element to a point of the second, each a weighted sum of
// the element's vertices (a point: itself; a line: two weights; a triangle: three), with the
// unit normal from the first to the second at detection. The response (penalty) keeps the
// weights and the normal and evaluates the contact at the current positions.
//
// The tests, with alarm = alarmDistance + both models' contactDistance (+ a sphere's radius):
//   point-point, sphere-point, sphere-sphere   always (distance < alarm)
//   line-point      the closest point of the segment, clamped to its ends
//   triangle-point, triangle-sphere, line-sphere, line-line
//                   only where the closest point lies strictly inside both elements (barycentric
//                   weights above 1e-6): the ends and edges are the line and point models' job,
//                   as in SOFA (which is why its scenes put Triangle, Line and Point models on one
//                   surface). Triangle-line is not tested, nor triangle-triangle (as SOFA's
//                   MinProximity), except by NewProximity's triangle_triangle() below.
// Normals are unsigned (closest point to point), as SOFA's without useSurfaceNormals: a point
// that went through a triangle is pushed on through.
//
// The element order inside a pair is the order of this list's names (triangle before point,
// line before sphere, ...): ordered_kinds() tells which model of a pair is the first.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "settee/sim/core/types.hpp"

namespace settee::sim {

/// One side of a contact: a point of a model's state as weights of up to three of its points.
struct ContactEnd {
    std::array<std::uint32_t, 3> point{};
    std::array<double, 3> weight{};
    std::uint8_t count = 0;
    double radius = 0;  ///< a sphere's radius (the contact point is its centre)

    /// The contact point at positions `x`.
    [[nodiscard]] Vec3 at(std::span<const Vec3> x) const {
        Vec3 p = Vec3::Zero();
        for (std::uint8_t k = 0; k < count; ++k) p += weight[k] * x[point[k]];
        return p;
    }
};

/// A detected contact: end1 on the pair's first model, end2 on its second, the unit normal from
/// end1 to end2 and their distance at detection (centres for spheres).
struct Contact {
    ContactEnd end1, end2;
    Vec3 normal = Vec3::UnitX();
    double distance = 0;
    std::uint32_t element1 = 0, element2 = 0;
    /// SOFA's contact id: the element of one side (which, depends on the test) that a pair keeps
    /// one contact for, the closest (see ModelPair::responses).
    std::uint32_t id = 0;
};

/// The kinds of collision elements (CollisionModel::Kind has the same order).
enum class ElementKind : std::uint8_t { sphere, point, line, triangle };

/// Which tests run (MinProximityIntersection's use* fields).
struct ProximityOptions {
    double alarm_distance = 1.0;
    double contact_distance = 0.5;
    bool point_point = true, line_point = true, line_line = true, sphere_triangle = true;
    /// NewProximityIntersection's triangle-triangle test (MinProximity has none).
    bool triangle_triangle = false;
};

/// Which of a triangle's vertices and edges it owns (SOFA's TriangleCollisionModel flags): a
/// vertex or an edge belongs to the lowest-numbered triangle that has it, so that the
/// triangle-triangle test meets each of them once.
namespace triangle_flag {
inline constexpr std::uint8_t p1 = 1, p2 = 2, p3 = 4, e23 = 8, e31 = 16, e12 = 32;
}

/// For a pair of kinds: nullopt when no test joins them, else whether they must be swapped so
/// that the first is the test's first element (triangle-point, line-point, sphere-point, ...).
[[nodiscard]] std::optional<bool> ordered_kinds(ElementKind a, ElementKind b, const ProximityOptions& o);

/// One element of a model: its vertices (1, 2 or 3 point indices) and, for a sphere, its radius.
struct CollisionElement {
    std::array<std::uint32_t, 3> v{};
    std::uint8_t count = 1;
    double radius = 0;
};

/// The contact between element `e1` of kind `k1` at positions `x1` and `e2` of kind `k2` at
/// `x2` (k1, k2 in the order ordered_kinds gives), if closer than `alarm` (the alarm distance
/// with both models' contact distances added; radii are added here). Appends to `out`.
bool proximity(ElementKind k1, const CollisionElement& e1, std::span<const Vec3> x1, ElementKind k2, const CollisionElement& e2,
               std::span<const Vec3> x2, double alarm, std::vector<Contact>& out);

/// NewProximityIntersection's triangle-triangle test of triangle i1 (flags f1) of a first model
/// of n1 triangles against triangle i2 (flags f2) of a second: each vertex of one against the
/// other triangle (its closest point, inside, on an owned edge or at an owned corner; SOFA tests
/// the first vertex of the first triangle whether it owns it or not, and so does this), then
/// owned edges against owned edges (closest points inside both). Appends the contacts within
/// `alarm`, with their elements and SOFA's ids (3 i1 + k for the first's vertex k;
/// 3 n1 + 12 i2 + j for the second's vertex j < 3 or for edge pair j). Returns how many.
int triangle_triangle(const CollisionElement& t1, std::uint8_t f1, std::uint32_t i1, std::size_t n1,
                      std::span<const Vec3> x1, const CollisionElement& t2, std::uint8_t f2, std::uint32_t i2,
                      std::span<const Vec3> x2, double alarm, std::vector<Contact>& out);

}  // namespace settee::sim
