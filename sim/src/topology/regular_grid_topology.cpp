// RegularGridTopology (regular_grid_topology.hpp).
#include "settee/sim/topology/regular_grid_topology.hpp"

#include <string>

namespace settee::sim {

namespace {
constexpr std::uint64_t kMaxPoints = std::uint64_t{1} << 24;
}  // namespace

void RegularGridTopology::init(Scene&) {
    if (n_field->size() != 3)
        throw error("field 'n': " + std::to_string(n_field->size()) + " numbers, expected 3 (nx ny nz)");
    const Field<int>* axis_n[3] = {&nx, &ny, &nz};
    const Field<double>* axis_min[3] = {&xmin, &ymin, &zmin};
    const Field<double>* axis_max[3] = {&xmax, &ymax, &zmax};
    static constexpr const char* axis_name[3] = {"x", "y", "z"};
    std::uint64_t count = 1;
    for (int k = 0; k < 3; ++k) {
        const long long nk = axis_n[k]->is_set() ? **axis_n[k] : static_cast<long long>((*n_field)[k]);
        if (nk < 1)
            throw error(std::string("n") + axis_name[k] + " = " + std::to_string(nk) + ": a grid needs at least 1 point per axis");
        count *= static_cast<std::uint64_t>(nk);
        if (count > kMaxPoints) throw error("more than " + std::to_string(kMaxPoints) + " points (2^24): too large a grid");
        n_[k] = static_cast<int>(nk);
        const double lo = axis_min[k]->is_set() ? **axis_min[k] : (*min_field)[k];
        const double hi = axis_max[k]->is_set() ? **axis_max[k] : (*max_field)[k];
        if (lo > hi)
            throw error(std::string(axis_name[k]) + "min = " + std::to_string(lo) + " is above " + axis_name[k] +
                        "max = " + std::to_string(hi));
        if (lo == hi && nk > 1)
            throw error(std::string(axis_name[k]) + "min = " + axis_name[k] + "max with n" + axis_name[k] + " = " +
                        std::to_string(nk) + ": coincident points");
        // SOFA's setPos: an x or y axis of one point puts it in the middle of [min, max], a z
        // axis of one point at zmin.
        min_[k] = nk == 1 && k < 2 ? (lo + hi) / 2 : lo;
        spacing_[k] = nk > 1 ? (hi - lo) / static_cast<double>(nk - 1) : 0.0;
    }
    const int nx_ = n_[0], ny_ = n_[1], nz_ = n_[2];
    points_.clear();
    points_.reserve(count);
    for (int z = 0; z < nz_; ++z)
        for (int y = 0; y < ny_; ++y)
            for (int x = 0; x < nx_; ++x)
                points_.push_back(min_ + Vec3(x * spacing_.x(), y * spacing_.y(), z * spacing_.z()));
    const auto p = [this](int x, int y, int z) { return point_index(x, y, z); };
    edges_.clear();
    for (int z = 0; z < nz_; ++z)
        for (int y = 0; y < ny_; ++y)
            for (int x = 0; x + 1 < nx_; ++x) edges_.push_back({p(x, y, z), p(x + 1, y, z)});
    for (int z = 0; z < nz_; ++z)
        for (int y = 0; y + 1 < ny_; ++y)
            for (int x = 0; x < nx_; ++x) edges_.push_back({p(x, y, z), p(x, y + 1, z)});
    for (int z = 0; z + 1 < nz_; ++z)
        for (int y = 0; y < ny_; ++y)
            for (int x = 0; x < nx_; ++x) edges_.push_back({p(x, y, z), p(x, y, z + 1)});
    quads_.clear();
    for (int z = 0; z < nz_; ++z)
        for (int y = 0; y + 1 < ny_; ++y)
            for (int x = 0; x + 1 < nx_; ++x) quads_.push_back({p(x, y, z), p(x + 1, y, z), p(x + 1, y + 1, z), p(x, y + 1, z)});
    for (int z = 0; z + 1 < nz_; ++z)
        for (int y = 0; y < ny_; ++y)
            for (int x = 0; x + 1 < nx_; ++x) quads_.push_back({p(x, y, z), p(x, y, z + 1), p(x + 1, y, z + 1), p(x + 1, y, z)});
    for (int z = 0; z + 1 < nz_; ++z)
        for (int y = 0; y + 1 < ny_; ++y)
            for (int x = 0; x < nx_; ++x) quads_.push_back({p(x, y, z), p(x, y + 1, z), p(x, y + 1, z + 1), p(x, y, z + 1)});
    hexahedra_.clear();
    for (int z = 0; z + 1 < nz_; ++z)
        for (int y = 0; y + 1 < ny_; ++y)
            for (int x = 0; x + 1 < nx_; ++x)
                hexahedra_.push_back({p(x, y, z), p(x + 1, y, z), p(x + 1, y + 1, z), p(x, y + 1, z), p(x, y, z + 1),
                                      p(x + 1, y, z + 1), p(x + 1, y + 1, z + 1), p(x, y + 1, z + 1)});
}

}  // namespace settee::sim
