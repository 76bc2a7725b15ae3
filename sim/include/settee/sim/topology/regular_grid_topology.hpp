// settee/sim/topology/regular_grid_topology.hpp — RegularGridTopology: nx x ny x nz points evenly
// spaced over the box [min, max], and the edges, quads and hexahedra between them (the FFD grid).
//
// Fields (SOFA's): `n` (2 2 2) or `nx` `ny` `nz` (each overrides its component of n); `min`
// (0 0 0) and `max` (1 1 1), or `xmin` `ymin` `zmin` `xmax` `ymax` `zmax` (each overrides its
// component). Spacing per axis: (max - min) / (n - 1), 0 where n = 1. An axis of one point
// puts it, as SOFA does, in the middle of [min, max] along x or y and at zmin along z.
//
// SOFA's numbering:
//   point (x, y, z)       index x + nx (y + ny z), at origin + (x dx, y dy, z dz)
//   cell (x, y, z)        index x + (nx-1) (y + (ny-1) z); its hexahedron is the points
//                         (x,y,z) (x+1,y,z) (x+1,y+1,z) (x,y+1,z), then the same at z+1
//   edges                 along x (z, y, x ascending), then along y, then along z
//   quads                 in the xy planes, then xz, then yz, every face of every cell once
//                              3 ---- 2        xy: (x,y,z) (x+1,y,z) (x+1,y+1,z) (x,y+1,z)
//                              |      |        xz: (x,y,z) (x,y,z+1) (x+1,y,z+1) (x+1,y,z)
//                              0 ---- 1        yz: (x,y,z) (x,y+1,z) (x,y+1,z+1) (x,y,z+1)
// A grid with some n = 1 is flat: no hexahedra (and no quads when two are 1). No triangles or
// tetrahedra. A MechanicalObject in the same node without `position` takes the grid's points.
//
// Errors (naming the object): n < 1, more than 2^24 points (a cap that keeps a mistyped n from
// allocating gigabytes; SOFA has none), min > max on an axis, min = max on
// an axis with n > 1 (coincident points).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "settee/sim/core/field.hpp"
#include "settee/sim/topology/topology.hpp"

namespace settee::sim {

/// SOFA's RegularGridTopology. Computed at init, before the node's state (init_priority -3),
/// read-only afterwards.
class RegularGridTopology final : public Topology {
public:
    Field<std::vector<unsigned>> n_field{*this, "n", {2, 2, 2}, "points per axis (3 numbers)"};
    Field<int> nx{*this, "nx", 2}, ny{*this, "ny", 2}, nz{*this, "nz", 2};
    Field<Vec3> min_field{*this, "min", Vec3(0, 0, 0), "the box's lowest corner"};
    Field<Vec3> max_field{*this, "max", Vec3(1, 1, 1), "the box's highest corner"};
    Field<double> xmin{*this, "xmin", 0.0}, ymin{*this, "ymin", 0.0}, zmin{*this, "zmin", 0.0};
    Field<double> xmax{*this, "xmax", 1.0}, ymax{*this, "ymax", 1.0}, zmax{*this, "zmax", 1.0};

    [[nodiscard]] int init_priority() const noexcept override { return -3; }
    void init(Scene& scene) override;

    [[nodiscard]] std::span<const Vec3> points() const override { return points_; }
    [[nodiscard]] std::span<const Edge> edges() const override { return edges_; }
    [[nodiscard]] std::span<const Triangle> triangles() const override { return {}; }
    [[nodiscard]] std::span<const Quad> quads() const override { return quads_; }
    [[nodiscard]] std::span<const Tetrahedron> tetrahedra() const override { return {}; }
    [[nodiscard]] std::span<const Hexahedron> hexahedra() const override { return hexahedra_; }

    /// Points per axis (after init).
    [[nodiscard]] const std::array<int, 3>& size() const noexcept { return n_; }
    /// The first grid point (the box's lowest corner, but the middle along an x or y axis of
    /// one point) and the spacing per axis (after init).
    [[nodiscard]] const Vec3& origin() const noexcept { return min_; }
    [[nodiscard]] const Vec3& spacing() const noexcept { return spacing_; }
    /// SOFA's point index of grid point (x, y, z).
    [[nodiscard]] std::uint32_t point_index(int x, int y, int z) const noexcept {
        return static_cast<std::uint32_t>(x + n_[0] * (y + n_[1] * z));
    }
    /// SOFA's index of cell (x, y, z) (0 <= x < nx - 1, ...), the index of its hexahedron.
    [[nodiscard]] std::uint32_t cell_index(int x, int y, int z) const noexcept {
        return static_cast<std::uint32_t>(x + (n_[0] - 1) * (y + (n_[1] - 1) * z));
    }

private:
    std::array<int, 3> n_{2, 2, 2};
    Vec3 min_ = Vec3::Zero(), spacing_ = Vec3::Zero();
    std::vector<Vec3> points_;
    std::vector<Edge> edges_;
    std::vector<Quad> quads_;
    std::vector<Hexahedron> hexahedra_;
};

}  // namespace settee::sim
