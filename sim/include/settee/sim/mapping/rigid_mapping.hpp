// settee/sim/mapping/rigid_mapping.hpp — RigidMapping (Rigid3d -> Vec3d): points carried by rigid
// frames, as SOFA's RigidMapping<Rigid3, Vec3>.
//
// Each output point i has local coordinates p_i in its frame k(i) (rotation R, centre c, linear
// and angular velocity v, w); with r_i = R p_i:
//   apply:    x_i = c + r_i,   v_i = v + w x r_i
//   applyJ:   dx_i = dv + dw x r_i                (J = [I  -[r_i]x])
//   applyJT:  F += f_i,   torque += r_i x f_i     (J^T, summed over the frame's points)
// No geometric stiffness (SOFA's default geometricStiffness="0": the implicit solver sees
// J^T K J only).
//
// Fields, with SOFA's defaults: `input` ("@../"), `output` ("@./"); `initialPoints` (local
// coordinates; default: the output's positions at init, which SOFA's scenes write in the frame's
// local coordinates, e.g. Demos/mixedPendulum.scn's "-1 0 0" on a frame at (3,0,0) is the world
// point (2,0,0)); `globalToLocalCoords` (false: when true the output's initial positions are
// world coordinates, turned into local ones by the frames' initial placement); `index` (0: the
// frame of every point), `indexFromEnd` (false: count `index` from the last frame),
// `rigidIndexPerPoint` (one frame per point; used when it has one entry per point, as SOFA).
// SOFA's `filename`, `useX0` and a non-zero `geometricStiffness` are not supported (an error).
// At init the output takes the mapped positions and velocities; its rest_position is left as
// given (SOFA maps it only with applyRestPosition, off by default).
//
// Tasks: apply and applyJ per block of output points (each reads the input whole, writes its
// block); applyJT per block of points into a per-block partial sum, then one task adds the
// partials to the input in block order (the same bits for any worker count). With one block
// there is one task.
//
// VisualRigidMapping: the same map onto a visual model's points (an OglModel, e.g. the Visu
// nodes of SOFA's Demos/chainAll.scn), made when the mapping's node has no mechanical state.
// The model's points at init are the local coordinates (unless initialPoints or
// globalToLocalCoords say otherwise, as above); once per step, after the solves, a task per
// block of points writes x_i = c + R p_i. Nothing flows back: a visual model has no forces.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "settee/sim/core/field.hpp"
#include "settee/sim/mechanics/behavior.hpp"
#include "settee/sim/visual/visual_model.hpp"

namespace settee::sim {

/// The fields and the point map both rigid mappings share. Base: Mapping or VisualMapping.
template <class Base>
class RigidPointMap : public Base {
public:
    Field<std::string> input_link{*this, "input", "@../", "the input Rigid3d state (or its node)"};
    Field<std::vector<Vec3>> initial_points{*this, "initialPoints", {}, "local coordinates of the points"};
    Field<bool> global_to_local{*this, "globalToLocalCoords", false,
                                "the output's initial positions are world coordinates"};
    Field<unsigned> index{*this, "index", 0u, "the input frame of every point"};
    Field<bool> index_from_end{*this, "indexFromEnd", false, "count index from the last frame"};
    Field<std::vector<unsigned>> rigid_index_per_point{*this, "rigidIndexPerPoint", {}, "the input frame of each point"};
    Field<std::string> filename{*this, "filename", "", "points from a file (not supported)"};
    Field<bool> use_x0{*this, "useX0", false, "points from the output's rest positions (not supported)"};
    Field<unsigned> geometric_stiffness{*this, "geometricStiffness", 0u, "0 none (only 0 is supported)"};

    /// The local coordinates of the output points and the frame each follows (after init).
    [[nodiscard]] const std::vector<Vec3>& local_points() const noexcept { return points_; }
    [[nodiscard]] const std::vector<std::uint32_t>& frames() const noexcept { return frame_; }

protected:
    /// Resolves `input`, checks the fields, and sets the local points (initialPoints, else
    /// `output_points`, the output's positions at init) and their frames.
    void init_map(Scene& scene, const std::vector<Vec3>& output_points);
    /// Emits, per block of `out` (n points), out_i = c + R p_i from the input's positions.
    void emit_positions(StepBuilder& sb, const std::string& name, std::size_t n, const runtime::DataHandle& out,
                        const char* category) const;

    MechanicalObject<Rigid3Types>* in_ = nullptr;
    std::vector<Vec3> points_;
    std::vector<std::uint32_t> frame_;
};

extern template class RigidPointMap<Mapping>;
extern template class RigidPointMap<VisualMapping>;

class RigidMapping final : public RigidPointMap<Mapping> {
public:
    Field<std::string> output_link{*this, "output", "@./", "the output Vec3d state (or its node)"};

    void init(Scene& scene) override;
    [[nodiscard]] BaseMechanicalState& input() const override { return *in_; }
    [[nodiscard]] BaseMechanicalState& output() const override { return *out_; }
    void emit_apply(StepBuilder& sb) override;
    void emit_apply_j(StepBuilder& sb, int id) override;
    void emit_apply_jt(StepBuilder& sb, int id) override;

    /// The forces `f` of the output points, at frames `x`, added into `out` as forces and
    /// torques (J^T f); points [begin, begin + f.size()). What applyJT's tasks run.
    void add_jt(std::span<const RigidCoord> x, std::span<const Vec3> f, std::size_t begin, std::span<RigidDeriv> out) const;
    /// dx of the output points [begin, begin + out.size()) from the frames' derivative d (J d).
    void apply_j(std::span<const RigidCoord> x, std::span<const RigidDeriv> d, std::size_t begin, std::span<Vec3> out) const;

private:
    MechanicalObject<Vec3Types>* out_ = nullptr;
    std::map<int, std::vector<RigidDeriv>> partials_;  // applyJT's per-block sums, per vector id
};

/// RigidMapping onto a visual model (see the top of the file).
class VisualRigidMapping final : public RigidPointMap<VisualMapping> {
public:
    Field<std::string> output_link{*this, "output", "@./", "the visual model (or its node)"};

    void init(Scene& scene) override;
    void emit_update_visual(StepBuilder& sb) override;

    [[nodiscard]] VisualModel& visual() const { return *out_; }

private:
    VisualModel* out_ = nullptr;
};

}  // namespace settee::sim
