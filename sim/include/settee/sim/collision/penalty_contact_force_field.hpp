// settee/sim/collision/penalty_contact_force_field.hpp — the penalty response of one pair of
// collision models in contact (SOFA's PenalityContactForceField, which SOFA's contact manager
// creates and removes, never a scene file): an interaction force field between the pair's two
// contact states, one in a contact node under each model's node (contact_mapping.hpp).
//
// Its contacts are data, not structure: the narrow phase's tasks write them, block by block, into
// the pair's buffer (ModelPair::blocks) at the end of each step, a task per pair keeps one per
// contact id (ModelPair::responses), and in the next step the contact mappings put contact j's
// points in slot j of the two contact states and this force field reads those. With, per
// contact j, p1 = x1[j] and p2 = x2[j] the contact points (the mappings' weighted sums at the
// current positions), n the detection's unit normal (from 1 to 2),
//   d   = contactDistance of the intersection + both models' contactDistance + the radii,
//   ks  = k1 k2 / d   (the models' contactStiffness; k1 k2 when d = 0),
//   pen = d - (p2 - p1).n:   if pen > 0,  f1[j] += -ks pen n,  f2[j] += +ks pen n,
// which the mappings carry to the models' points (J^T: each end's weights); no damping, no
// friction. The stiffness for implicit solvers: df1[j] += ks ((dx2[j] - dx1[j]).n) n,
// df2[j] -= the same, for contacts with pen > 0 at the current positions. A model with
// simulated="0" gets no force and its points are taken as fixed (its dx is not read). Slots
// beyond the contact count get nothing (their mapping carries nothing up).
//
// Why the force field reads contact states rather than the models' states: that is SOFA's
// structure (the contact points are a mapped state of each object, the force field an
// interaction between two states), so the solvers treat a contact like any mapped interaction:
// positions down, forces and products up through the mappings, and a CG product visits a
// contact state only when a force field of the solve acts on it (acts_on).
//
// One task per call (contacts are few): the contacts are visited in detection order, so every
// slot receives its term in one fixed order (deterministic accumulates).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "settee/sim/collision/proximity.hpp"
#include "settee/sim/mechanics/behavior.hpp"

namespace settee::sim {

class CollisionModel;
class ContactMapping;
class Node;

/// The contacts one narrow-phase task found: one entry of a pair's contact buffer.
struct ContactBlock {
    std::vector<Contact> contacts;
};

/// Whether the bounding boxes of a pair overlap this step (written by its broad-phase task).
struct PairOverlap {
    bool near = false;
};

/// A pair of collision models the pipeline tests (first = the test's first element kind).
struct ModelPair {
    CollisionModel* first = nullptr;
    CollisionModel* second = nullptr;
    double contact_distance = 0;  ///< intersection's + both models' (radii are per contact)
    std::vector<PairOverlap> overlap = std::vector<PairOverlap>(1);
    std::vector<ContactBlock> blocks;  ///< one per narrow-phase block of the first model's elements
    /// The contacts the response uses: of the blocks' contacts with one id, the one of smallest
    /// distance (the first of equals), kept in detection order, as SOFA's penalty contact keeps
    /// one contact per DetectionOutput id (per point of a triangle-point pair, per edge of the
    /// larger model of a line-line pair, ...). Entry `index` of the pipeline's buffer of every
    /// pair's response contacts (one buffer, not one per pair: a step graph of thousands of
    /// pairs then declares one buffer for them), written by the pair's filter task (brute force)
    /// or DirectSAP's response task.
    std::vector<ContactBlock>* responses = nullptr;
    std::uint32_t index = 0;
    bool id_from_first = false;  ///< whose element a contact's id is (set by the pipeline)
    /// In the scene from the detection that found the pair touching until the first one that
    /// finds its boxes apart (CollisionPipeline::update_response).
    class PenaltyContactForceField* response = nullptr;
    /// With `response`: the contact node under each model's node ([0] the first model's, [1] the
    /// second's), its state of contact points and its mapping; `capacity` is the states' size,
    /// kept while the response stands and grown (a rebuild) when a detection finds more.
    std::array<Node*, 2> contact_node{};
    std::array<MechanicalObject<Vec3Types>*, 2> contact_state{};
    std::array<ContactMapping*, 2> contact_mapping{};
    std::uint32_t capacity = 0;
    bool touching = false;  ///< the last detection found contacts (counts starts and ends)

    [[nodiscard]] const std::vector<Contact>& response_contacts() const noexcept { return (*responses)[index].contacts; }
    [[nodiscard]] std::size_t contact_count() const noexcept { return response_contacts().size(); }
};

class PenaltyContactForceField final : public ForceField {
public:
    /// Between the pair's contact states `c1` (its first model's side) and `c2`.
    PenaltyContactForceField(ModelPair& pair, MechanicalObject<Vec3Types>& c1, MechanicalObject<Vec3Types>& c2)
        : pair_(&pair), c1_(&c1), c2_(&c2) {}

    void emit_add_force(StepBuilder& sb) override;
    void emit_add_dforce(StepBuilder& sb, int dx, int df, StepFactor k_factor) override;
    /// The contact states of the simulated sides: the only vectors it adds into.
    [[nodiscard]] bool acts_on(const BaseMechanicalState& s) const override;

    [[nodiscard]] const ModelPair& pair() const noexcept { return *pair_; }

    /// The forces of `contacts` (the serial loop the tasks run) at contact points x1, x2 (slot j:
    /// contact j), added into f1, f2 (either may be empty: that side gets nothing).
    static void add_forces(const ModelPair& pair, std::span<const Contact> contacts, std::span<const Vec3> x1,
                           std::span<const Vec3> x2, std::span<Vec3> f1, std::span<Vec3> f2);

private:
    ModelPair* pair_;
    MechanicalObject<Vec3Types>* c1_;
    MechanicalObject<Vec3Types>* c2_;
};

}  // namespace settee::sim
