// RegularGridMapper (regular_grid_mapper.hpp).
#include "settee/sim/mapping/regular_grid_mapper.hpp"

#include <algorithm>
#include <cmath>

#include "settee/sim/topology/regular_grid_topology.hpp"

namespace settee::sim {

RegularGridMapper::RegularGridMapper(const RegularGridTopology& grid, std::span<const Vec3> points) {
    const std::array<int, 3>& n = grid.size();
    // The corners of hexahedron vertex k sit at offset (bit 0, bit 1, bit 2) of kCorner[k] from
    // the cell's lowest point (regular_grid_topology.hpp's vertex order).
    static constexpr std::array<int, 8> kCorner{0b000, 0b001, 0b011, 0b010, 0b100, 0b101, 0b111, 0b110};
    bool flat[3];
    for (int a = 0; a < 3; ++a) flat[a] = n[a] == 1;
    entries_.resize(points.size());
    std::vector<std::uint32_t> first(points.size() + 1, 0);
    std::vector<Term> terms;
    terms.reserve(8 * points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
        Entry& e = entries_[i];
        std::array<int, 3> c{};
        for (int a = 0; a < 3; ++a) {
            if (flat[a]) {
                // One point on this axis (spacing 0): the cell has no extent along it, and a
                // point off the grid's plane or line is taken onto it.
                c[a] = 0;
                e.local[a] = 0;
                continue;
            }
            const double u = (points[i][a] - grid.origin()[a]) / grid.spacing()[a];
            c[a] = static_cast<int>(std::clamp(std::floor(u), 0.0, static_cast<double>(n[a] - 2)));
            e.local[a] = u - c[a];
        }
        e.cell = static_cast<std::uint32_t>(c[0] + std::max(n[0] - 1, 1) * (c[1] + std::max(n[1] - 1, 1) * c[2]));
        for (int k = 0; k < 8; ++k) {
            int at[3];
            double w = 1;
            for (int a = 0; a < 3; ++a) {
                const bool up = (kCorner[static_cast<std::size_t>(k)] >> a) & 1;
                at[a] = c[a] + (up && !flat[a] ? 1 : 0);
                w *= up ? e.local[a] : 1 - e.local[a];
            }
            e.index[static_cast<std::size_t>(k)] = grid.point_index(at[0], at[1], at[2]);
            e.weight[static_cast<std::size_t>(k)] = w;
            // A corner across a flat axis is the same point with weight 0: no term for it, so a
            // child of a flat grid has 4 (one flat axis), 2 or 1 terms.
            bool across_flat = false;
            for (int a = 0; a < 3; ++a) across_flat |= flat[a] && ((kCorner[static_cast<std::size_t>(k)] >> a) & 1);
            if (!across_flat) terms.push_back({e.index[static_cast<std::size_t>(k)], w});
        }
        first[i + 1] = static_cast<std::uint32_t>(terms.size());
    }
    set(grid.points().size(), std::move(first), std::move(terms));
}

}  // namespace settee::sim
