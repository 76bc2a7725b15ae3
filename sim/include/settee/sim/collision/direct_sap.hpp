// settee/sim/collision/direct_sap.hpp — DirectSAP, the sweep-and-prune broad phase (SOFA's
// component name), and the sweep it runs each step.
//
// What it does. BruteForceBroadPhase tests the boxes of every pair of models the pipeline fixed
// at its first emission: n models make n (n - 1) / 2 box tests a step, and in the step graph one
// broad task, the narrow tasks and a filter task per pair, most of which find nothing when the
// models are many and apart. DirectSAP sorts the models' boxes by their lower end on one axis
// (the axis along which the box centres spread most, chosen again each step), sweeps that order
// keeping only the boxes whose ranges on that axis come within the largest alarm distance of a
// pair, and runs the full box test on those: O(n log n + k) for k candidates, in one task.
//
// In the step graph (CollisionPipeline::emit_detection, collision_pipeline.hpp):
//   boxes (per moving model) -> sweep (one task: reads every model's box, writes the list of
//   near pairs in pair order, split into blocks of the first model's elements) -> narrow (a
//   fixed number of tasks; task s takes the list's entries s, s + W, s + 2W, ... and writes its
//   own results) -> response (one task: per near pair, in pair order, the closest contact per
//   id from its blocks, in block order; clears the pairs that had contacts the step before).
// So the tasks a step no longer grow with the pairs, and the compiled graph does not change
// when pairs come near or part: the list is data, only the pairs' force fields are structure
// (touching pairs, kept while their boxes stay near: collision_pipeline.hpp), as with brute
// force.
//
// Same result as brute force, bit for bit: the pairs, their order (scene order, fixed at the
// first emission), which model is first, and the box test a pair must pass (Aabb::near with
// the pair's alarm distance) are the brute-force pipeline's; the sweep only skips pairs whose
// boxes are apart on the sweep axis by more than the largest alarm, which rounding cannot turn
// into a pass (x - a >= x - b when a <= b, in floating point too). A block's contacts do not
// depend on the block split (an element's candidates are those whose box is near its own), so
// the response sees the same contacts in the same order. A box that is not finite (NaN from a
// diverged state) is tested against every other box, as brute force would.
//
// How it differs from SOFA's DirectSAP: SOFA's sorts the end points of the boxes of the
// collision elements' top-level bounding volumes each step on the axis of greatest variance
// and reports the overlapping pairs to the narrow phase in the order it finds them; here the
// boxes are the models' (the narrow phase's boxes per element are BVHNarrowPhase's job), the
// candidates are reported in the brute-force pair order, and a pair passes with the same
// alarm-distance test as BruteForceBroadPhase. Its `draw` and `showOnlyInvestigatedBoxes`
// fields are display only and not read; a scene still needs a BVHNarrowPhase beside it.
#pragma once

#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "settee/sim/collision/collision_model.hpp"

namespace settee::sim {

/// The sweep: the pairs of a set of boxes that are near each other.
class SweepAndPrune {
public:
    using Pair = std::pair<std::uint32_t, std::uint32_t>;

    /// Writes into `out`, in increasing (i, j) order, every pair i < j of `boxes` with
    /// boxes[i].near(boxes[j], margin): exactly the pairs of the double loop over all of them.
    /// Keeps its scratch between calls (no allocation once the sizes have been seen).
    void find_pairs(std::span<const Aabb> boxes, double margin, std::vector<Pair>& out);

    /// The axis the last call swept (0, 1, 2).
    [[nodiscard]] int last_axis() const noexcept { return axis_; }

private:
    std::vector<std::uint32_t> order_;  // the finite boxes, by lower end on the axis
    std::vector<std::uint32_t> loose_;  // the others (NaN, infinite), tested against all
    int axis_ = 0;
};

}  // namespace settee::sim
