// RigidMapping (rigid_mapping.hpp).
#include "settee/sim/mapping/rigid_mapping.hpp"

#include <string>

#include "settee/sim/core/node.hpp"
#include "settee/sim/core/scene.hpp"
#include "settee/sim/mapping/subset_mapping.hpp"

namespace settee::sim {

namespace {

/// The Rigid3d state `link` names (an object, or the state of a node); an error naming what it
/// found otherwise.
MechanicalObject<Rigid3Types>& linked_rigid_state(Scene& scene, const Object& asker, const char* field,
                                                  const std::string& link) {
    if (link.empty() || link.front() != '@')
        throw asker.error(std::string(field) + "=\"" + link + "\": a link starts with '@' (e.g. \"@../frame\")");
    const LinkTarget t = scene.resolve_link(*asker.node(), link);
    BaseMechanicalState* found = nullptr;
    if (t.object) found = dynamic_cast<BaseMechanicalState*>(t.object);
    if (!found && t.node) found = t.node->find<BaseMechanicalState>();
    if (auto* r = dynamic_cast<MechanicalObject<Rigid3Types>*>(found)) return *r;
    if (found)
        throw asker.error(std::string(field) + "=\"" + link + "\" names " + found->label() + " of template " +
                          std::string(found->template_name()) + "; RigidMapping's input must be a Rigid3d state");
    throw asker.error(std::string(field) + "=\"" + link + "\" names no mechanical state");
}

}  // namespace

template <class Base>
void RigidPointMap<Base>::init_map(Scene& scene, const std::vector<Vec3>& output_points) {
    in_ = &linked_rigid_state(scene, *this, "input", *input_link);
    if (filename.is_set() && !filename->empty()) throw this->error("field 'filename' is not supported yet");
    if (*use_x0) throw this->error("field 'useX0' is not supported yet");
    if (*geometric_stiffness != 0) throw this->error("field 'geometricStiffness': only 0 (none) is supported");
    points_ = initial_points->empty() ? output_points : *initial_points;
    if (points_.empty()) throw this->error("no points to map: the output is empty and initialPoints is not set");
    const std::size_t frames = in_->size();
    frame_.assign(points_.size(), 0);
    if (rigid_index_per_point->size() == points_.size()) {
        for (std::size_t i = 0; i < points_.size(); ++i) frame_[i] = (*rigid_index_per_point)[i];
    } else {
        if (*index >= frames)
            throw this->error("field 'index': " + std::to_string(*index) + " is not a frame of the " +
                              std::to_string(frames) + "-frame input");
        const std::uint32_t k = *index_from_end ? static_cast<std::uint32_t>(frames - 1 - *index) : *index;
        frame_.assign(points_.size(), k);
    }
    for (std::uint32_t k : frame_)
        if (k >= frames)
            throw this->error("field 'rigidIndexPerPoint': " + std::to_string(k) + " is not a frame of the " +
                              std::to_string(frames) + "-frame input");
    if (*global_to_local)
        for (std::size_t i = 0; i < points_.size(); ++i) {
            const RigidCoord& c = in_->position->at(frame_[i]);
            points_[i] = c.orientation.conjugate() * (points_[i] - c.center);
        }
}

template <class Base>
void RigidPointMap<Base>::emit_positions(StepBuilder& sb, const std::string& name, std::size_t n,
                                         const runtime::DataHandle& out, const char* category) const {
    const runtime::DataHandle xi = sb.coord(*in_, vec::position);
    const std::uint64_t nb = sb.blocks(n);
    for (std::uint64_t b = 0; b < nb; ++b) {
        const runtime::DataHandle ob = out.block(b, nb);
        sb.graph()
            .emit(name,
                  [this, xi, ob](runtime::TaskContext& ctx) {
                      const auto x_in = ctx.data<const RigidCoord>(xi);
                      const auto x_out = ctx.data<Vec3>(ob);
                      for (std::size_t j = 0; j < x_out.size(); ++j) {
                          const std::size_t i = ob.begin() + j;
                          const RigidCoord& c = x_in[frame_[i]];
                          x_out[j] = c.center + c.orientation * points_[i];
                      }
                  })
            .read(xi)
            .write(ob)
            .category(category);
    }
}

template class RigidPointMap<Mapping>;
template class RigidPointMap<VisualMapping>;

void RigidMapping::init(Scene& scene) {
    out_ = &linked_vec3_state(scene, *this, "output", *output_link);
    init_map(scene, *out_->position);
    // The output follows its frames from the start.
    const std::vector<Vec3> rest = *out_->rest_position;
    out_->resize(points_.size());
    if (rest.size() == points_.size()) out_->rest_position.value() = rest;
    for (std::size_t i = 0; i < points_.size(); ++i) {
        const RigidCoord& c = in_->position->at(frame_[i]);
        const RigidDeriv& v = in_->velocity->at(frame_[i]);
        const Vec3 r = c.orientation * points_[i];
        out_->position.value()[i] = c.center + r;
        out_->velocity.value()[i] = v.linear + v.angular.cross(r);
    }
}

void RigidMapping::apply_j(std::span<const RigidCoord> x, std::span<const RigidDeriv> d, std::size_t begin,
                           std::span<Vec3> out) const {
    for (std::size_t j = 0; j < out.size(); ++j) {
        const std::size_t i = begin + j;
        const std::uint32_t k = frame_[i];
        const Vec3 r = x[k].orientation * points_[i];
        out[j] = d[k].linear + d[k].angular.cross(r);
    }
}

void RigidMapping::add_jt(std::span<const RigidCoord> x, std::span<const Vec3> f, std::size_t begin,
                          std::span<RigidDeriv> out) const {
    for (std::size_t j = 0; j < f.size(); ++j) {
        const std::size_t i = begin + j;
        const std::uint32_t k = frame_[i];
        const Vec3 r = x[k].orientation * points_[i];
        out[k].linear += f[j];
        out[k].angular += r.cross(f[j]);
    }
}

void RigidMapping::emit_apply(StepBuilder& sb) {
    const runtime::DataHandle xi = sb.coord(*in_, vec::position), vi = sb.deriv(*in_, vec::velocity);
    const runtime::DataHandle xo = sb.coord(*out_, vec::position), vo = sb.deriv(*out_, vec::velocity);
    const std::uint64_t nb = sb.blocks(out_->size());
    const std::string name = StepBuilder::qualified(*this) + ".apply";
    for (std::uint64_t b = 0; b < nb; ++b) {
        const runtime::DataHandle xb = xo.block(b, nb), vb = vo.block(b, nb);
        sb.graph()
            .emit(name,
                  [this, xi, vi, xb, vb](runtime::TaskContext& ctx) {
                      const auto x_in = ctx.data<const RigidCoord>(xi);
                      const auto v_in = ctx.data<const RigidDeriv>(vi);
                      const auto x_out = ctx.data<Vec3>(xb);
                      const auto v_out = ctx.data<Vec3>(vb);
                      for (std::size_t j = 0; j < x_out.size(); ++j) {
                          const std::size_t i = xb.begin() + j;
                          const std::uint32_t k = frame_[i];
                          const Vec3 r = x_in[k].orientation * points_[i];
                          x_out[j] = x_in[k].center + r;
                          v_out[j] = v_in[k].linear + v_in[k].angular.cross(r);
                      }
                  })
            .read(xi)
            .read(vi)
            .write(xb)
            .write(vb)
            .category("mapping");
    }
}

void RigidMapping::emit_apply_j(StepBuilder& sb, int id) {
    const runtime::DataHandle xi = sb.coord(*in_, vec::position), di = sb.deriv(*in_, id);
    const runtime::DataHandle dout = sb.deriv(*out_, id);
    const std::uint64_t nb = sb.blocks(out_->size());
    const std::string name = StepBuilder::qualified(*this) + ".applyJ";
    for (std::uint64_t b = 0; b < nb; ++b) {
        const runtime::DataHandle ob = dout.block(b, nb);
        sb.graph()
            .emit(name,
                  [this, xi, di, ob](runtime::TaskContext& ctx) {
                      apply_j(ctx.data<const RigidCoord>(xi), ctx.data<const RigidDeriv>(di), ob.begin(), ctx.data<Vec3>(ob));
                  })
            .read(xi)
            .read(di)
            .write(ob)
            .category("mapping");
    }
}

void RigidMapping::emit_apply_jt(StepBuilder& sb, int id) {
    const runtime::DataHandle xi = sb.coord(*in_, vec::position), di = sb.deriv(*in_, id);
    const runtime::DataHandle dout = sb.deriv(*out_, id);
    const std::uint64_t nb = sb.blocks(out_->size());
    const std::string name = StepBuilder::qualified(*this) + ".applyJT";
    if (nb == 1) {
        sb.graph()
            .emit(name,
                  [this, xi, di, dout](runtime::TaskContext& ctx) {
                      add_jt(ctx.data<const RigidCoord>(xi), ctx.data<const Vec3>(dout), 0, ctx.data<RigidDeriv>(di));
                  })
            .read(xi)
            .read(dout)
            .accumulate(di)
            .category("mapping");
        return;
    }
    // Per block: the block's J^T f into its own slice of partial sums (one per frame); then
    // the slices are added to the input in block order.
    const std::size_t frames = in_->size();
    std::vector<RigidDeriv>& partial = partials_[id];
    partial.assign(nb * frames, RigidDeriv{});
    const runtime::DataHandle ph = sb.storage(name + ".partial", partial);
    for (std::uint64_t b = 0; b < nb; ++b) {
        const runtime::DataHandle ob = dout.block(b, nb);
        const runtime::DataHandle pb = ph.sub(b * frames, (b + 1) * frames);
        sb.graph()
            .emit(name,
                  [this, xi, ob, pb](runtime::TaskContext& ctx) {
                      const auto p = ctx.data<RigidDeriv>(pb);
                      for (RigidDeriv& d : p) d = RigidDeriv{};
                      add_jt(ctx.data<const RigidCoord>(xi), ctx.data<const Vec3>(ob), ob.begin(), p);
                  })
            .read(xi)
            .read(ob)
            .write(pb)
            .category("mapping");
    }
    sb.graph()
        .emit(name + ".sum",
              [ph, di, nb, frames](runtime::TaskContext& ctx) {
                  const auto p = ctx.data<const RigidDeriv>(ph);
                  const auto d = ctx.data<RigidDeriv>(di);
                  for (std::uint64_t b = 0; b < nb; ++b)
                      for (std::size_t k = 0; k < frames; ++k) d[k] += p[b * frames + k];
              })
        .read(ph)
        .accumulate(di)
        .category("mapping");
}

void VisualRigidMapping::init(Scene& scene) {
    out_ = &visual_output(scene, *this, *output_link, "RigidMapping");
    init_map(scene, *out_->position);
    // The model shows the frames' placement from the start.
    std::vector<Vec3>& points = out_->position.value();
    points.resize(points_.size());
    for (std::size_t i = 0; i < points_.size(); ++i) {
        const RigidCoord& c = in_->position->at(frame_[i]);
        points[i] = c.center + c.orientation * points_[i];
    }
}

void VisualRigidMapping::emit_update_visual(StepBuilder& sb) {
    std::vector<Vec3>& points = out_->position.value();
    emit_positions(sb, StepBuilder::qualified(*this) + ".updateVisual", points.size(),
                   sb.storage(StepBuilder::qualified(*out_) + ".position", points), "visual");
}

}  // namespace settee::sim
