// settee/sim/collision/collision_pipeline.hpp — the collision pipeline (SOFA's CollisionPipeline,
// old name DefaultPipeline) and the components it drives, under SOFA's names:
//   BruteForceBroadPhase      all pairs of model bounding boxes
//   DirectSAP                 sweep and prune over the model boxes, the same pairs in the same
//                             order in fewer tasks (direct_sap.hpp)
//   BruteForceDetection       SOFA's older broad + narrow phase in one component (the same here)
//   BVHNarrowPhase            the element pairs of each pair of models (see "Narrow phase")
//   MinProximityIntersection / NewProximityIntersection    the proximity tests (proximity.hpp),
//                             `alarmDistance` (1), `contactDistance` (0.5), use* switches;
//                             NewProximity adds SOFA's triangle-triangle test (owned vertices
//                             against triangles, owned edges against edges) and otherwise runs
//                             MinProximity's tests
//   CollisionResponse (DefaultContactManager)   `response`: "PenalityContactForceField" or
//                             "default" (the same); any other name is an error at its element
// The pipeline needs one of each in its node (an error names what is missing).
//
// The problem: contacts change the scene, and the step is a compiled task graph. The design:
// the set of model pairs in contact is structure, their contact points are data.
//
//   structure of a pair that keeps a response (SOFA's contact mapper and penalty contact):
//
//     <model 1's node>                         <model 2's node>
//       MechanicalObject (the model's state)     MechanicalObject
//       CollisionModel 1                         CollisionModel 2
//       contact<k>a/                             contact<k>b/
//         points  (MechanicalObject, capacity)     points
//         mapping (ContactMapping: state -> points, slot j = response contact j's end)
//     PenalityContactForceField "contact /m1 /m2" between the two `points` states, at the first
//     common ancestor, or in the simulated model's node when the other has simulated="0"
//
//   step graph:  [contact points the force fields read before any solve (simulation.hpp)]
//                -> [explicit contact forces] -> [solves: contact points down, forces and
//                   products up through the contact mappings] -> [visual mappings]
//   then the detection graph (emit_detection; compiled once, as the pairs are fixed: Simulation):
//                boxes (per moving model) -> broad (per pair) -> narrow (per block of a
//                   pair's first model's elements) -> keep the closest per id (per pair)
//                      writes the pair's response contacts, read by its mappings and force
//                      field in the next step
//                (with DirectSAP: boxes -> one sweep -> a fixed number of narrow tasks over the
//                 near pairs' blocks -> one response task; direct_sap.hpp)
//   after the runs: update_response(): a pair that started touching gets its contact nodes and a
//                PenaltyContactForceField in the scene, one whose boxes (grown by the alarm
//                distance) no longer meet loses them, and a pair with more contacts than its
//                contact states hold gets larger ones; if any did, Simulation rebuilds
//                (recompiles) the step graph.
//
// Contact counts change every step, the structure does not: a buffer has the size its compile
// declared. A pair's contact states have a capacity (contact_mapping.hpp): the next power of two
// of its contacts, at least min_contact_capacity() (64), at most the contacts it can keep (one
// per id); slots past the count map to zero and get no force. The capacity stays while the
// response does (a rebuild for another pair keeps it) and grows when a detection finds more
// contacts, which then rebuilds before the step that uses them. Why 64: SOFA's torus chain's
// pairs start with 1 to 4 contacts and reach nearly 40; a minimum of 8 rebuilt 24 more times in
// 100 steps, 64 none, and a slot costs a few Vec3 per vector. Other ways were weighed: a state
// per pair sized by the most contacts the pair can keep (the ids, hundreds per torus pair) has
// no growth but makes every per-slot task and the memory scale with the models; a state per
// model shared by all its pairs would need its slots split between pairs and a rebuild whenever
// that split changes.
//
// Why the force field outlives the contacts: pairs in resting or rolling contact touch and stop
// touching from one step to the next while their boxes stay near (SOFA's torus chain: 75
// recompiles in 100 steps when the force field followed the contacts; the 64-object pile: 156 in
// 200). A force field with no contacts adds nothing, to forces or to stiffness, so keeping it
// while the boxes are near changes no state (the sums gain +0 terms) and the structure follows
// the slower-changing "touched and still near". contacts_started()/contacts_ended() count the
// contacts themselves (a pair's first and last detection with contacts), as before. That holds
// for explicit forces and for a solve's own contacts; integration groups (simulation.hpp) are
// formed from the kept force fields, so a group lasts while its pair's boxes are near, and a
// group's joint CG differs from two separate ones within the CG's tolerance. After a state set
// from outside (and at the first step), only touching pairs keep one, and capacities start from
// the contacts alone: a restart from a saved state gets the structure of that state, whatever
// the run did before.
//
// Contact nodes are made at run time: state files (StateRecorder, SOFA's numbering of the
// scene's states), VTK output, the step's finite checks and Simulation::state_hash() leave their
// states out (is_contact_state).
//
// Detection runs at the end of a step, on the positions the next step starts from (SOFA detects
// at the start of a step: the same positions, as nothing moves the states in between); the same
// detection graph also runs before the first step and before any step whose start state was
// changed from outside (Simulation compares the states' bytes with those detection saw).
//
// Pairs, fixed at the first emission, as SOFA's BruteForceBroadPhase makes them: each model of the
// pipeline's subtree (scene order) with every earlier one it can_collide_with() and that a test
// joins, the later model first unless the test wants the other order (ordered_kinds). For two
// models of one kind the later is therefore first; that decides whose elements contact ids are.
// A model with selfCollision="1" also forms a pair with itself (first == second), before its
// pairs with the later models; DirectSAP's sweep meets distinct boxes only, so its sweep task
// adds the self pairs through brute force's box test (a box is near itself unless empty).
// After the narrow phase a task per pair keeps one contact per id, the closest (ModelPair::responses).
//
// Where a pair's force field lives (SOFA's rule): with the other model non-simulated, in the
// simulated model's node (its forces and stiffness then belong to that node's implicit solve);
// otherwise in the first common ancestor of the two models' nodes: at a node without a solver it
// is evaluated explicitly before the solves (StepBuilder::explicit_interactions), and under a
// solver it is part of that solve. Its contact nodes are always under the models' nodes, so a
// solve holds the contact states of its own objects: their mappings carry the contact forces
// (and, in a CG product, dx down and df up) like any mapping.
//
// Narrow phase: each element of a block of the first model is tested against the second
// model's elements whose boxes are near its own (grown by the alarm distance), found through
// the second model's BoxTree (box_tree.hpp): built at the first emission from the boxes then,
// refit in the model's box task each step (`<model>.boundingBox` writes `<model>.box` and
// `<model>.tree`; narrow tasks read both). The candidates are exactly those of a scan over
// every element box, in ascending element order, so the tree changes the cost, never the
// contacts. Determinism: each block writes its own entry, in element order of both models, so
// the contacts and their order never depend on workers or strategy.
// A pair on one state (a model against itself, or two models of one node) skips the element
// pairs that touch through the mesh and, for a model against itself, tests element i against
// j < i only (skipped_on_one_state; the rules and where they depart from SOFA are in
// sim/README.md, "Collision"). Tasks of such a pair declare a shared buffer once.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "settee/sim/collision/box_tree.hpp"
#include "settee/sim/collision/collision_model.hpp"
#include "settee/sim/collision/direct_sap.hpp"
#include "settee/sim/collision/penalty_contact_force_field.hpp"
#include "settee/sim/core/field.hpp"
#include "settee/sim/core/object.hpp"
#include "settee/sim/simulation/step_builder.hpp"

namespace settee::sim {

/// BruteForceBroadPhase, BruteForceDetection (which is also the narrow phase): all pairs of
/// model boxes; DirectSAP (`sweep`): sweep and prune (direct_sap.hpp).
class BroadPhase final : public Object {
public:
    explicit BroadPhase(bool with_narrow_phase = false, bool sweep = false)
        : with_narrow_(with_narrow_phase), sweep_(sweep) {}
    [[nodiscard]] bool with_narrow_phase() const noexcept { return with_narrow_; }
    [[nodiscard]] bool sweep() const noexcept { return sweep_; }

    Field<bool> draw{*this, "draw", false, "display only"};
    Field<bool> show_only_investigated_boxes{*this, "showOnlyInvestigatedBoxes", true, "display only (DirectSAP)"};

private:
    bool with_narrow_;
    bool sweep_;
};

/// BVHNarrowPhase.
class NarrowPhase final : public Object {};

/// MinProximityIntersection, NewProximityIntersection (`new_proximity`: also triangle-triangle).
class ProximityIntersection final : public Object {
public:
    explicit ProximityIntersection(bool new_proximity = false) : new_proximity_(new_proximity) {}

    Field<double> alarm_distance{*this, "alarmDistance", 1.0};
    Field<double> contact_distance{*this, "contactDistance", 0.5};
    Field<bool> use_point_point{*this, "usePointPoint", true};
    Field<bool> use_line_point{*this, "useLinePoint", true};
    Field<bool> use_line_line{*this, "useLineLine", true};
    Field<bool> use_sphere_triangle{*this, "useSphereTriangle", true};
    Field<bool> use_surface_normals{*this, "useSurfaceNormals", false};

    void init(Scene& scene) override;
    [[nodiscard]] ProximityOptions options() const;

private:
    bool new_proximity_;
};

/// CollisionResponse (DefaultContactManager).
class CollisionResponse final : public Object {
public:
    Field<std::string> response{*this, "response", "PenalityContactForceField"};
    Field<std::string> response_params{*this, "responseParams", "", "kept; no parameter is used"};

    void init(Scene& scene) override;
};

/// CollisionPipeline (DefaultPipeline).
class CollisionPipeline final : public Object {
public:
    CollisionPipeline();

    Field<int> depth{*this, "depth", 6, "bounding-tree depth (kept: the tree's depth follows from its leaf size)"};
    Field<bool> verbose{*this, "verbose", false};
    Field<bool> draw{*this, "draw", false, "display only"};

    void init(Scene& scene) override;

    /// Emits the detection tasks (boxes, broad, narrow) of every pair; the first call fixes the
    /// pairs and the boxes of the models that do not move.
    void emit_detection(StepBuilder& sb);
    /// After a run of detection: when the set of pairs that keep a force field changed (those
    /// touching now, and those that had one and whose boxes are still near), puts in the scene
    /// the force fields of that set, in pair order (so the structure depends on the set only,
    /// not on the order pairs joined it), and returns true; otherwise leaves the scene and
    /// returns false. `fresh`: the state did not come from the previous step (the first step,
    /// or a state set from outside): only touching pairs keep one, so the structure is a
    /// function of that state alone, not of an earlier trajectory.
    bool update_response(Scene& scene, bool fresh = false);

    [[nodiscard]] const std::vector<std::unique_ptr<ModelPair>>& pairs() const noexcept { return pairs_; }
    /// Whether the last detection found the boxes of pairs()[k] near (grown by its alarm
    /// distance: the broad phase's test).
    [[nodiscard]] bool pair_near(std::size_t k) const;
    /// Contacts started (a pair found touching after a detection that found it apart) and
    /// ended since the start.
    [[nodiscard]] std::uint64_t contacts_started() const noexcept { return started_; }
    [[nodiscard]] std::uint64_t contacts_ended() const noexcept { return ended_; }
    /// Contacts found by the last detection, over all pairs.
    [[nodiscard]] std::size_t contact_count() const noexcept;
    /// The fewest slots a new pair's contact states get (64; the next power of two of its
    /// contacts when more, never more than the pair can keep). Takes effect at the next
    /// structure change; a smaller value makes growth, and its rebuilds, likelier (tests).
    void set_min_contact_capacity(std::uint32_t n) noexcept { min_capacity_ = n; }
    [[nodiscard]] std::uint32_t min_contact_capacity() const noexcept { return min_capacity_; }

private:
    void prepare();
    /// The brute-force detection: a broad task, narrow tasks and a filter task per pair.
    void emit_pairs(StepBuilder& sb, const std::vector<runtime::DataHandle>& box,
                    const std::vector<runtime::DataHandle>& tree);
    /// DirectSAP's: one sweep task, a fixed number of narrow tasks, one response task.
    void emit_sweep(StepBuilder& sb, const std::vector<runtime::DataHandle>& box,
                    const std::vector<runtime::DataHandle>& tree, const std::vector<bool>& used);

    /// DirectSAP's per-step data, each vector a buffer of the step graph (one entry, or one per
    /// narrow task), so its tasks' accesses are annotated like any other.
    struct SweepItem {
        std::uint32_t pair;
        std::uint32_t begin, end;  // the block of the pair's first model's elements
    };
    struct SweepList {
        SweepAndPrune sap;                  // its scratch
        std::vector<Aabb> boxes;            // the used models' boxes, gathered
        std::vector<SweepAndPrune::Pair> found;
        std::vector<std::uint32_t> near;    // pairs through the box test, in pair order
        std::vector<SweepItem> items;       // the near pairs' blocks, in pair then block order
    };
    struct SweepResults {
        std::vector<ContactBlock> blocks;   // narrow task s: items s, s + W, s + 2W, ...
    };
    struct SweepFilled {
        std::vector<std::uint32_t> pairs;   // pairs whose response contacts are not empty
        std::vector<const ContactBlock*> scratch;
    };
    BroadPhase* broad_ = nullptr;
    std::vector<SweepList> sweep_list_ = std::vector<SweepList>(1);
    std::vector<SweepResults> sweep_results_;
    std::vector<SweepFilled> sweep_filled_ = std::vector<SweepFilled>(1);

    ProximityIntersection* intersection_ = nullptr;
    bool prepared_ = false;
    std::vector<CollisionModel*> models_;
    std::vector<std::vector<Aabb>> boxes_;  // per model: its box, then its elements' (a buffer each)
    std::vector<std::vector<BoxTree>> trees_;  // per model: its tree over its elements' boxes (a buffer of one each)
    std::vector<std::unique_ptr<ModelPair>> pairs_;
    std::vector<ContactBlock> responses_;  // per pair, its response contacts (ModelPair::responses)
    std::uint64_t started_ = 0, ended_ = 0;
    std::uint32_t min_capacity_;
};

}  // namespace settee::sim
