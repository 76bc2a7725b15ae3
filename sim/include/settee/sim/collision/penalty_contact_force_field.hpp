// settee/sim/collision/penalty_contact_force_field.hpp — the penalty response of one pair of
// collision models in contact (SOFA's PenalityContactForceField, which SOFA's contact manager
// creates and removes, never a scene file): a force field on the two models' states.
//
// Its contacts are data, not structure: the narrow phase's tasks write them, block by block, into
// the pair's buffer (ModelPair::blocks) at the end of each step, a task per pair keeps one per
// contact id (ModelPair::responses), and this force field's tasks read those in the next step. With, per contact, p1 and p2 the contact points at the current positions
// (the detection's barycentric weights), n the detection's unit normal (from 1 to 2),
//   d   = contactDistance of the intersection + both models' contactDistance + the radii,
//   ks  = k1 k2 / d   (the models' contactStiffness; k1 k2 when d = 0),
//   pen = d - (p2 - p1).n:   if pen > 0,  F1 = -ks pen n,  F2 = +ks pen n,
// spread over each end's points by its weights (the J^T of SOFA's contact mapping); no damping,
// no friction. The stiffness for implicit solvers: dF1 = ks ((dp2 - dp1).n) n, dF2 = -dF1, for
// contacts with pen > 0 at the current positions. A model with simulated="0" gets no force and
// its points are taken as fixed (dx = 0).
//
// One task per call (contacts are few): the contacts are visited in block order, then detection
// order, so every point receives its terms in one fixed order (deterministic accumulates).
#pragma once

#include <span>
#include <vector>

#include "settee/sim/collision/proximity.hpp"
#include "settee/sim/mechanics/behavior.hpp"

namespace settee::sim {

class CollisionModel;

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
    bool touching = false;  ///< the last detection found contacts (counts starts and ends)

    [[nodiscard]] const std::vector<Contact>& response_contacts() const noexcept { return (*responses)[index].contacts; }
    [[nodiscard]] std::size_t contact_count() const noexcept { return response_contacts().size(); }
};

class PenaltyContactForceField final : public ForceField {
public:
    explicit PenaltyContactForceField(ModelPair& pair) : pair_(&pair) {}

    void emit_add_force(StepBuilder& sb) override;
    void emit_add_dforce(StepBuilder& sb, int dx, int df, StepFactor k_factor) override;

    [[nodiscard]] const ModelPair& pair() const noexcept { return *pair_; }

    /// The forces of `contacts` (the serial loop the tasks run) at positions x1, x2, added into
    /// f1, f2 (either may be empty: that side gets nothing).
    static void add_forces(const ModelPair& pair, std::span<const ContactBlock> contacts, std::span<const Vec3> x1,
                           std::span<const Vec3> x2, std::span<Vec3> f1, std::span<Vec3> f2);

private:
    ModelPair* pair_;
};

}  // namespace settee::sim
