// settee/sim/collision/contact_mapping.hpp — the mapping from a collision model's state to the
// contact points of one pair on that model's side (SOFA's contact mapper: a child node of the
// collision model's node holding a state of contact points and the mapping that feeds it).
//
// The contacts are data, the node is structure. The pair's response contacts change every step
// (the detection at the end of a step writes them into the pipeline's `collision.responses`
// buffer) while the node and its state stand as long as the pair keeps a response. So the
// output state has a capacity, fixed while the structure stands (buffers have the size the
// compile declared), and slot j holds contact j of the pair's response contacts:
//   j < count:   x_c[j] = sum_k w_k x[p_k]   (the contact's end on this side: ContactEnd)
//                the same weights for v and any derivative (applyJ),
//                f[p_k] += w_k f_c[j]         (applyJT)
//   j >= count:  x_c[j] = v_c[j] = dx_c[j] = 0, and nothing goes up.
// A detection that finds more contacts than the capacity makes the contact manager rebuild the
// structure with a larger one (CollisionPipeline::update_response); until then the slots beyond
// the capacity could not be reached, which is why the rebuild happens before the step that
// would use them.
//
// Who propagates the points: a solve holding the contact state (its force field is part of that
// solve) propagates it as any mapping, x and v at the solve's start and end, dx in its CG
// products. Points a force field reads before any solve holding them propagates them (a force
// field evaluated explicitly at a node without a solver; a simulated="0" side outside the
// force field's solve) are propagated once at the step's start instead, and the solves leave
// them out (Simulation, StepBuilder::propagate_at_step_start): they then hold, after the step,
// the points their force field read. Forces always go up through the solve that holds the state.
//
// Every task reads the pair's entry of `collision.responses`, which the detection graph writes
// after the step graph has run (Simulation runs them one after the other): the contacts a
// step's mappings and force field read are those of the detection that ended the step before.
// One task per call, over all slots (contacts are few); applyJT adds in slot order, then the
// end's term order, one fixed order for every worker count and strategy.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "settee/sim/collision/proximity.hpp"
#include "settee/sim/mechanics/behavior.hpp"

namespace settee::sim {

struct ModelPair;

/// A pair's contact points on one side: input the collision model's state, output the contact
/// state of its contact node (one slot per response contact, up to the state's size).
class ContactMapping final : public Mapping {
public:
    /// `first`: the side of the pair's first model (ends end1), else its second (end2).
    ContactMapping(const ModelPair& pair, bool first, MechanicalObject<Vec3Types>& in, MechanicalObject<Vec3Types>& out)
        : pair_(&pair), first_(first), in_(&in), out_(&out) {}

    [[nodiscard]] BaseMechanicalState& input() const override { return *in_; }
    [[nodiscard]] BaseMechanicalState& output() const override { return *out_; }
    [[nodiscard]] MechanicalObject<Vec3Types>& contact_state() const noexcept { return *out_; }
    [[nodiscard]] const ModelPair& pair() const noexcept { return *pair_; }
    [[nodiscard]] bool first_side() const noexcept { return first_; }

    void emit_apply(StepBuilder& sb) override;
    void emit_apply_j(StepBuilder& sb, int id) override;
    void emit_apply_jt(StepBuilder& sb, int id) override;

    /// The serial loops the tasks run, for `contacts` (a pair's response contacts) on one side:
    /// out[j] = the contact point of contact j at `in` for j < count, 0 beyond.
    static void apply(std::span<const Contact> contacts, bool first, std::span<const Vec3> in, std::span<Vec3> out);
    /// in[p_k] += w_k out[j] for the contacts j < min(count, out.size()), in slot order.
    static void add_jt(std::span<const Contact> contacts, bool first, std::span<const Vec3> out, std::span<Vec3> in);

private:
    const ModelPair* pair_;
    bool first_;
    MechanicalObject<Vec3Types>* in_;
    MechanicalObject<Vec3Types>* out_;
};

/// Whether `s` is the state of a contact node (created by the contact manager at run time):
/// outputs, state files and the simulation's hash leave those out.
[[nodiscard]] bool is_contact_state(const BaseMechanicalState& s);

}  // namespace settee::sim
