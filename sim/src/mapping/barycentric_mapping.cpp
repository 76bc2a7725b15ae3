// BarycentricMapping, VisualBarycentricMapping (barycentric_mapping.hpp).
#include "settee/sim/mapping/barycentric_mapping.hpp"

#include <stdexcept>
#include <string>

#include "settee/sim/core/node.hpp"
#include "settee/sim/core/scene.hpp"
#include "settee/sim/mapping/subset_mapping.hpp"
#include "settee/sim/topology/regular_grid_topology.hpp"
#include "settee/sim/topology/topology.hpp"

namespace settee::sim {

namespace {

/// The input's points located in its context topology (tetrahedra or a regular grid); an error
/// of `asker` when there is none or the location fails.
std::unique_ptr<const LinearPointMap> locate(const Object& asker, const MechanicalObject<Vec3Types>& in,
                                             std::span<const Vec3> points) {
    const Topology* topo = in.node()->find_in_context<Topology>();
    if (!topo)
        throw asker.error("the input " + in.label() +
                          " has no topology in its context (a MeshTopology with tetrahedra or a RegularGridTopology)");
    try {
        if (const auto* grid = dynamic_cast<const RegularGridTopology*>(topo)) {
            if (grid->points().size() != in.size())
                throw asker.error("the input " + in.label() + " has " + std::to_string(in.size()) + " points, its grid " +
                                  grid->label() + " " + std::to_string(grid->points().size()));
            return std::make_unique<RegularGridMapper>(*grid, points);
        }
        if (topo->tetrahedra().empty())
            throw asker.error("the input's topology " + topo->label() +
                              " has no tetrahedra (a MeshTopology with tetrahedra or a RegularGridTopology is needed)");
        return std::make_unique<BarycentricMapper>(*in.position, topo->tetrahedra(), points);
    } catch (const std::invalid_argument& e) {
        throw asker.error(e.what());
    }
}

/// Per block of the `n` output points of `out_handle`: out = J in (one read of the whole input).
void emit_blocks(StepBuilder& sb, const LinearPointMap& m, const std::string& name, std::size_t n,
                 const runtime::DataHandle& in_handle, const runtime::DataHandle& out_handle, const char* category) {
    const std::uint64_t nb = sb.blocks(n);
    for (std::uint64_t b = 0; b < nb; ++b) {
        const runtime::DataHandle ob = out_handle.block(b, nb);
        sb.graph()
            .emit(name,
                  [&m, in_handle, ob](runtime::TaskContext& ctx) {
                      m.apply(ctx.data<const Vec3>(in_handle), ob.begin(), ctx.data<Vec3>(ob));
                  })
            .read(in_handle)
            .write(ob)
            .category(category);
    }
}

}  // namespace

void BarycentricMapping::init(Scene& scene) {
    in_ = &linked_vec3_state(scene, *this, "input", *input_link);
    out_ = &linked_vec3_state(scene, *this, "output", *output_link);
    if (in_ == out_) throw error("input and output are the same state");
    if (out_->size() == 0) throw error("no points to map: the output state " + out_->label() + " is empty");
    mapper_ = locate(*this, *in_, *out_->position);
    // The output follows its input from the start.
    mapper_->apply(*in_->position, 0, out_->position.value());
    mapper_->apply(*in_->velocity, 0, out_->velocity.value());
}

const BarycentricMapper& BarycentricMapping::mapper() const {
    const auto* m = dynamic_cast<const BarycentricMapper*>(mapper_.get());
    if (!m) throw std::logic_error(label() + " does not map from tetrahedra");
    return *m;
}

const RegularGridMapper& BarycentricMapping::grid_mapper() const {
    const auto* m = dynamic_cast<const RegularGridMapper*>(mapper_.get());
    if (!m) throw std::logic_error(label() + " does not map from a regular grid");
    return *m;
}

void BarycentricMapping::emit_apply(StepBuilder& sb) {
    const std::string name = StepBuilder::qualified(*this) + ".apply";
    emit_blocks(sb, *mapper_, name, out_->size(), sb.coord(*in_, vec::position), sb.coord(*out_, vec::position), "mapping");
    emit_blocks(sb, *mapper_, name, out_->size(), sb.deriv(*in_, vec::velocity), sb.deriv(*out_, vec::velocity), "mapping");
}

void BarycentricMapping::emit_apply_j(StepBuilder& sb, int id) {
    emit_blocks(sb, *mapper_, StepBuilder::qualified(*this) + ".applyJ", out_->size(), sb.deriv(*in_, id),
                sb.deriv(*out_, id), "mapping");
}

void BarycentricMapping::emit_apply_jt(StepBuilder& sb, int id) {
    const runtime::DataHandle di = sb.deriv(*in_, id), dout = sb.deriv(*out_, id);
    const std::uint64_t nb = sb.blocks(in_->size());
    const std::string name = StepBuilder::qualified(*this) + ".applyJT";
    for (std::uint64_t b = 0; b < nb; ++b) {
        const runtime::DataHandle ib = di.block(b, nb);
        sb.graph()
            .emit(name,
                  [this, dout, ib](runtime::TaskContext& ctx) {
                      mapper_->add_jt(ctx.data<const Vec3>(dout), ib.begin(), ctx.data<Vec3>(ib));
                  })
            .read(dout)
            .accumulate(ib)
            .category("mapping");
    }
}

void VisualBarycentricMapping::init(Scene& scene) {
    in_ = &linked_vec3_state(scene, *this, "input", *input_link);
    out_ = &visual_output(scene, *this, *output_link, "BarycentricMapping");
    if (out_->position->empty()) throw error("no points to map: the visual model " + out_->label() + " is empty");
    mapper_ = locate(*this, *in_, *out_->position);
    mapper_->apply(*in_->position, 0, out_->position.value());
}

void VisualBarycentricMapping::emit_update_visual(StepBuilder& sb) {
    std::vector<Vec3>& points = out_->position.value();
    emit_blocks(sb, *mapper_, StepBuilder::qualified(*this) + ".updateVisual", points.size(),
                sb.coord(*in_, vec::position), sb.storage(StepBuilder::qualified(*out_) + ".position", points), "visual");
}

}  // namespace settee::sim
