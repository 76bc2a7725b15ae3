// MeshTopology (mesh_topology.hpp).
#include "settee/sim/topology/mesh_topology.hpp"

#include <string>

namespace settee::sim {

namespace {

template <std::size_t N>
std::vector<std::array<std::uint32_t, N>> group(const Object& owner, const char* field, const std::vector<unsigned>& flat,
                                                std::size_t points, bool check) {
    if (flat.size() % N != 0)
        throw owner.error(std::string("field '") + field + "': " + std::to_string(flat.size()) +
                          " indices are not a multiple of " + std::to_string(N));
    std::vector<std::array<std::uint32_t, N>> out(flat.size() / N);
    for (std::size_t i = 0; i < flat.size(); ++i) {
        if (check && flat[i] >= points)
            throw owner.error(std::string("field '") + field + "': index " + std::to_string(flat[i]) + " out of range (" +
                              std::to_string(points) + " points)");
        out[i / N][i % N] = flat[i];
    }
    return out;
}

}  // namespace

MeshTopology::MeshTopology() {
    tetrahedra_field.alias("tetras");
    hexahedra_field.alias("hexas");
}

void MeshTopology::init(Scene&) {
    const std::size_t n = position->size();
    const bool check = n > 0;
    edges_ = group<2>(*this, "edges", *edges_field, n, check);
    triangles_ = group<3>(*this, "triangles", *triangles_field, n, check);
    quads_ = group<4>(*this, "quads", *quads_field, n, check);
    tetrahedra_ = group<4>(*this, "tetrahedra", *tetrahedra_field, n, check);
    hexahedra_ = group<8>(*this, "hexahedra", *hexahedra_field, n, check);
}

}  // namespace settee::sim
