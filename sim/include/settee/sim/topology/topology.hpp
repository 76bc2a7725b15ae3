// settee/sim/topology/topology.hpp — what a topology gives the components of its node: points
// (when it has positions of its own) and elements, as 0-based point indices.
#pragma once

#include <array>
#include <cstdint>
#include <span>

#include "settee/sim/core/object.hpp"
#include "settee/sim/core/types.hpp"

namespace settee::sim {

using Edge = std::array<std::uint32_t, 2>;
using Triangle = std::array<std::uint32_t, 3>;
using Quad = std::array<std::uint32_t, 4>;
using Tetrahedron = std::array<std::uint32_t, 4>;
using Hexahedron = std::array<std::uint32_t, 8>;

/// The topology of a node (MeshTopology, RegularGridTopology). Read-only once initialised.
class Topology : public Object {
public:
    /// Positions this topology defines (empty when it has none: the state's are used).
    [[nodiscard]] virtual std::span<const Vec3> points() const = 0;
    [[nodiscard]] virtual std::span<const Edge> edges() const = 0;
    [[nodiscard]] virtual std::span<const Triangle> triangles() const = 0;
    [[nodiscard]] virtual std::span<const Quad> quads() const = 0;
    [[nodiscard]] virtual std::span<const Tetrahedron> tetrahedra() const = 0;
    [[nodiscard]] virtual std::span<const Hexahedron> hexahedra() const = 0;
};

}  // namespace settee::sim
