// settee/sim/mapping/regular_grid_mapper.hpp — points embedded in the cells of a regular grid by
// trilinear weights: what BarycentricMapping computes with over a RegularGridTopology (SOFA's
// BarycentricMapperRegularGridTopology).
//
// Location (once, at init), in the grid's own geometry (its origin and spacing, as SOFA: not the
// state's positions, so a state moved by dx or rx carries a surface written around the
// untransformed grid, as SOFA's Objects/TorusFFD.xml relies on): u = (p - origin) / spacing per
// axis, cell c = floor(u) clamped to [0, n - 2], local coordinates f = u - c. A point outside
// the grid takes the nearest cell on each axis, and f outside [0, 1] extends its trilinear map.
// Weights of the cell's hexahedron vertices (regular_grid_topology.hpp's order):
//   0 (1-fx)(1-fy)(1-fz)  1 fx(1-fy)(1-fz)  2 fx fy (1-fz)  3 (1-fx) fy (1-fz)
//   4 (1-fx)(1-fy) fz     5 fx(1-fy) fz     6 fx fy fz      7 (1-fx) fy fz
// A flat grid (some n = 1, which SOFA accepts: n="5 5 1" is a sheet, "5 1 1" a line) has a
// cell of no extent along each axis of one point: there c = 0 and f = 0, so trilinear becomes
// bilinear (one flat axis), linear (two) or the one point (three), and a point off the grid's
// plane or line maps onto it. The corners across a flat axis are the same grid point with weight
// 0; they are kept in the entry (8 corners always) but give no term of the map. SOFA maps a grid
// that is not a volume with its generic mesh mapper instead (the grid's quads, else its edges):
// on an axis-aligned regular grid those elements' bilinear or linear coordinates are the same
// weights for a point inside the grid; for a point outside, SOFA's choice of element may differ
// from the clamped cell here.
// The map is linear in the parent's points (linear_point_map.hpp: apply, add_jt).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "settee/sim/core/types.hpp"
#include "settee/sim/mapping/linear_point_map.hpp"

namespace settee::sim {

class RegularGridTopology;

class RegularGridMapper final : public LinearPointMap {
public:
    /// One child point: its cell, local coordinates, the cell's eight points and weights. The
    /// cell index counts max(n - 1, 1) cells per axis: the hexahedron's index on a 3D grid, the
    /// quad's on a grid with one flat axis, the edge's on a line.
    struct Entry {
        std::uint32_t cell = 0;
        Vec3 local = Vec3::Zero();
        std::array<std::uint32_t, 8> index{};
        std::array<double, 8> weight{};
    };

    /// Locates every point of `points` in the cells of `grid` (initialised), flat or not.
    RegularGridMapper(const RegularGridTopology& grid, std::span<const Vec3> points);

    [[nodiscard]] const std::vector<Entry>& entries() const noexcept { return entries_; }

private:
    std::vector<Entry> entries_;
};

}  // namespace settee::sim
