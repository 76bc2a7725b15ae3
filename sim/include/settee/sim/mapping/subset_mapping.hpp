// settee/sim/mapping/subset_mapping.hpp — IdentityMapping and SubsetMapping (Vec3d -> Vec3d): the
// output's point i is the input's point indices[i] (IdentityMapping: every point, in order).
//
// `input` (default "@../": the parent node's state) and `output` (default "@./": this node's
// state) link the two states; `indices` lists the input points (SubsetMapping). At init the
// output takes one point per index and the input's positions. J is a selection: apply copies,
// applyJT adds each output force into its input point.
#pragma once

#include <string>
#include <vector>

#include "settee/sim/core/field.hpp"
#include "settee/sim/mechanics/behavior.hpp"

namespace settee::sim {

class SubsetMapping : public Mapping {
public:
    Field<std::string> input_link{*this, "input", "@../", "the input state (or its node)"};
    Field<std::string> output_link{*this, "output", "@./", "the output state (or its node)"};
    Field<std::vector<unsigned>> indices{*this, "indices", {}, "input point of each output point"};

    void init(Scene& scene) override;
    [[nodiscard]] BaseMechanicalState& input() const override { return *in_; }
    [[nodiscard]] BaseMechanicalState& output() const override { return *out_; }
    void emit_apply(StepBuilder& sb) override;
    void emit_apply_j(StepBuilder& sb, int id) override;
    void emit_apply_jt(StepBuilder& sb, int id) override;

protected:
    /// IdentityMapping: every input point, in order (indices are not read).
    explicit SubsetMapping(bool identity) : identity_(identity) {}

public:
    SubsetMapping() : SubsetMapping(false) {}

private:
    bool identity_;
    MechanicalObject<Vec3Types>* in_ = nullptr;
    MechanicalObject<Vec3Types>* out_ = nullptr;
    std::vector<std::uint32_t> map_;
};

class IdentityMapping final : public SubsetMapping {
public:
    IdentityMapping() : SubsetMapping(true) {}
};

/// The Vec3 state a mapping link names: an object, or the state of the node it names. Throws
/// `asker`'s SceneError.
MechanicalObject<Vec3Types>& linked_vec3_state(Scene& scene, const Object& asker, const char* field,
                                               const std::string& link);

}  // namespace settee::sim
