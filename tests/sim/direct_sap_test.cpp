// DirectSAP, the sweep-and-prune broad phase (collision/direct_sap.hpp): its sweep against the
// double loop over every pair of boxes (random sets, clustered, degenerate, with NaN), whole
// scenes against BruteForceBroadPhase (the same state bits, contacts and recompiles on several
// worker counts), and scenes/pile.scn (64 objects into a box) staying finite and in its box.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "settee/runtime/strategy.hpp"
#include "settee/scheduler/scheduler.hpp"
#include "settee/sim/collision/collision_pipeline.hpp"
#include "settee/sim/collision/direct_sap.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/mechanical_actions.hpp"
#include "settee/sim/simulation/simulation.hpp"
#include "sim_test_support.hpp"

using namespace settee;
using namespace settee::sim;
using settee::sim::test::build;
using settee::sim::test::executor;

namespace {

// ThreadSanitizer, the perturbation build and AddressSanitizer (clang's, -O1) run the pile many
// times slower than the release build: its comparison with brute force took over the tests'
// 120 s timeout under AddressSanitizer beside a CPU hog. There the runs are shorter.

std::vector<SweepAndPrune::Pair> double_loop(const std::vector<Aabb>& boxes, double margin) {
    std::vector<SweepAndPrune::Pair> out;
    for (std::uint32_t i = 0; i < boxes.size(); ++i)
        for (std::uint32_t j = i + 1; j < boxes.size(); ++j)
            if (boxes[i].near(boxes[j], margin)) out.emplace_back(i, j);
    return out;
}

std::string read_text(const std::filesystem::path& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

/// `text` with its broad phase replaced by `broad` (the scene must name BruteForceBroadPhase or
/// DirectSAP once).
std::string with_broad_phase(std::string text, const std::string& broad) {
    for (const std::string from : {"<BruteForceBroadPhase/>", "<DirectSAP/>"}) {
        const std::size_t at = text.find(from);
        if (at != std::string::npos) return text.replace(at, from.size(), broad);
    }
    FAIL("the scene has no broad phase to replace");
    return text;
}

struct Run {
    std::uint64_t hash, started, ended, recompiles;
    std::size_t contacts;
};

Run run_scene(const std::string& text, scheduler::Executor& exec, int steps) {
    Scene scene = build(text);
    Simulation sim(scene);
    for (int i = 0; i < steps; ++i) sim.step(exec, runtime::Strategy::fine);
    return {sim.state_hash(), sim.collision()->contacts_started(), sim.collision()->contacts_ended(), sim.recompiles(),
            sim.collision()->contact_count()};
}

/// Both broad phases on `text` for `steps` steps, on the serial executor and on 1, 2 and 4
/// workers: every run gives the bits, contact counts and recompiles of the serial brute force.
void same_as_brute_force(const std::string& text, int steps) {
    const std::string brute = with_broad_phase(text, "<BruteForceBroadPhase/>");
    const std::string sap = with_broad_phase(text, "<DirectSAP/>");
    const auto serial = executor(scheduler::ExecutorKind::serial, 1);
    const Run ref = run_scene(brute, *serial, steps);
    REQUIRE(ref.started >= 2);  // contacts began, so the structure changed during the run
    REQUIRE(ref.contacts > 0);
    std::vector<unsigned> threads{1, 2, 4};
    if (test::kSanitizedBuild) threads = {2};
    for (const unsigned t : threads) {
        const auto exec = executor(scheduler::ExecutorKind::work_stealing, t);
        for (const std::string* text_of : {&brute, &sap}) {
            if (test::kSanitizedBuild && text_of == &brute) continue;  // sanitizers: brute force only as the reference
            INFO((text_of == &sap ? "DirectSAP" : "BruteForceBroadPhase") << " on " << t << " workers");
            const Run r = run_scene(*text_of, *exec, steps);
            CHECK(r.hash == ref.hash);
            CHECK(r.started == ref.started);
            CHECK(r.ended == ref.ended);
            CHECK(r.recompiles == ref.recompiles);
            CHECK(r.contacts == ref.contacts);
        }
    }
    const Run r = run_scene(sap, *serial, steps);
    CHECK(r.hash == ref.hash);
}

}  // namespace

TEST_CASE("the sweep finds the pairs of the double loop, in its order", "[sim][collision][sap]") {
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(0, 1);
    std::size_t pairs_seen = 0, cases_with_pairs = 0;
    for (int trial = 0; trial < 300; ++trial) {
        const std::size_t n = 1 + static_cast<std::size_t>(u(rng) * 120);
        // Spread from a line (every box overlaps every other on two axes) to a wide cloud.
        const double spread = trial % 3 == 0 ? 2.0 : 20.0 * u(rng) + 1.0;
        const double size = 0.05 + 1.5 * u(rng);
        const double margin = trial % 5 == 0 ? 0.0 : 0.5 * u(rng);
        std::vector<Aabb> boxes(n);
        for (std::size_t i = 0; i < n; ++i) {
            Vec3 c(spread * u(rng), trial % 7 == 0 ? 0.0 : spread * u(rng), spread * u(rng));
            if (trial % 4 == 0) c = Vec3(std::round(c.x()), std::round(c.y()), std::round(c.z()));  // ties in the sort
            const Vec3 h(size * u(rng), size * u(rng), size * u(rng));
            boxes[i].add(c - h);
            boxes[i].add(c + h);
            // Now and then an empty box (a model without elements), a point box, or a box
            // just touching a neighbour at the margin.
            if (u(rng) < 0.03) boxes[i] = Aabb{};
            if (u(rng) < 0.03) boxes[i] = Aabb{c, c};
            if (i > 0 && u(rng) < 0.05) {
                boxes[i] = boxes[i - 1];
                const double w = boxes[i].max.x() - boxes[i].min.x();
                boxes[i].min.x() += w + margin;
                boxes[i].max.x() += w + margin;
            }
        }
        const auto expected = double_loop(boxes, margin);
        SweepAndPrune sap;
        std::vector<SweepAndPrune::Pair> got{{99, 100}};  // the call clears what was there
        sap.find_pairs(boxes, margin, got);
        INFO("trial " << trial << ", " << n << " boxes, axis " << sap.last_axis());
        REQUIRE(got == expected);
        pairs_seen += got.size();
        cases_with_pairs += got.empty() ? 0 : 1;
        // A second call on the same object (warm scratch) gives the same.
        sap.find_pairs(boxes, margin, got);
        REQUIRE(got == expected);
    }
    CHECK(cases_with_pairs > 200);
    CHECK(pairs_seen > 1000);
}

TEST_CASE("the sweep tests boxes with NaN or infinite ends against all, as the double loop does",
          "[sim][collision][sap]") {
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(0, 10);
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    for (int trial = 0; trial < 50; ++trial) {
        std::vector<Aabb> boxes(40);
        for (Aabb& b : boxes) {
            const Vec3 c(u(rng), u(rng), u(rng));
            b.add(c, 0.8);
        }
        boxes[static_cast<std::size_t>(trial) % 40].min.y() = nan;
        boxes[static_cast<std::size_t>(trial * 7 + 3) % 40].max = Vec3(nan, nan, nan);
        boxes[static_cast<std::size_t>(trial * 11 + 5) % 40].max.z() = inf;
        SweepAndPrune sap;
        std::vector<SweepAndPrune::Pair> got;
        sap.find_pairs(boxes, 0.2, got);
        INFO("trial " << trial);
        REQUIRE(got == double_loop(boxes, 0.2));
    }
}

TEST_CASE("DirectSAP gives the bits of BruteForceBroadPhase on falling_objects.scn",
          "[sim][collision][sap][determinism]") {
    same_as_brute_force(read_text(std::filesystem::path(test::scenes_dir()) / "falling_objects.scn"),
                        test::kSanitizedBuild ? 40 : 150);
}

TEST_CASE("DirectSAP gives the bits of BruteForceBroadPhase on the pile", "[sim][collision][sap][determinism]") {
    // The bottom layer reaches the floor after about 35 steps (contacts with the walls begin,
    // then between objects as the layers above land).
    same_as_brute_force(read_text(std::filesystem::path(test::scenes_dir()) / "pile.scn"), test::kSanitizedBuild ? 45 : 80);
}

TEST_CASE("DirectSAP gives the bits of BruteForceBroadPhase on a cloth folding onto itself",
          "[sim][collision][sap][determinism][self]") {
    // scenes/folded_cloth.scn: a model against itself (points) and two models of one node
    // (triangles and points), both touching once the free half lands, at about 0.3 s.
    same_as_brute_force(read_text(std::filesystem::path(test::scenes_dir()) / "folded_cloth.scn"),
                        test::kSanitizedBuild ? 45 : 80);
}

TEST_CASE("scenes/pile.scn falls into its box and stays there, finite", "[sim][collision][sap][scenes]") {
    Scene scene = build(read_text(std::filesystem::path(test::scenes_dir()) / "pile.scn"));
    Simulation sim(scene);
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    const int steps = test::kSanitizedBuild ? 100 : 500;
    // The box: 6 x 6 inside, walls from y = 0 to 4. Objects may sink into a wall by the
    // contact layer (contactDistance 0.1, radii 0.1 to 0.3) but no point may go through.
    const double inside = 3.0, tol = 0.1;
    std::vector<MechanicalObject<Vec3Types>*> states;
    for (BaseMechanicalState* b : collect<BaseMechanicalState>(scene.root()))
        if (auto* s = dynamic_cast<MechanicalObject<Vec3Types>*>(b); s && s->node()->parent()->name() != "box")
            states.push_back(s);
    REQUIRE(states.size() == 64);
    double lowest = 1e9, widest = 0, fastest = 0;
    std::vector<std::vector<Vec3>> before;  // the positions 10 steps before the end
    for (int i = 0; i < steps; ++i) {
        if (i == steps - 10)
            for (const auto* s : states) before.push_back(*s->position);
        sim.step(*exec);
        for (const auto* s : states)
            for (const Vec3& p : *s->position) {
                REQUIRE(std::isfinite(p.squaredNorm()));
                lowest = std::min(lowest, p.y());
                widest = std::max({widest, std::abs(p.x()), std::abs(p.z())});
            }
    }
    // Speeds from positions (the rigid objects' surface states are mapped; their velocities
    // are not what moved them).
    std::size_t at_rest = 0;
    for (std::size_t k = 0; k < states.size(); ++k) {
        double object = 0;
        for (std::size_t j = 0; j < before[k].size(); ++j)
            object = std::max(object, ((*states[k]->position)[j] - before[k][j]).norm() / (10 * 0.01));
        fastest = std::max(fastest, object);
        at_rest += object < 0.2 ? 1 : 0;
    }
    CHECK(lowest > -tol);
    CHECK(widest < inside + tol);
    CHECK(sim.collision()->contact_count() > 64);  // more contacts than objects (not a per-object check)
    // No energy from nowhere: nothing faster than a fall from the top layer (y = 4.9, the
    // highest point 5.4) to the floor, sqrt(2 g 5.4) = 10.3 m/s.
    CHECK(fastest < 10.3);
    // After 5 s half of the pile or more is at rest. Not all: there is no friction, and contacts
    // between objects are explicit forces, so a few objects pressed between others keep
    // sliding or rocking (up to about 3 m/s, bounded; the check above).
    if (!test::kSanitizedBuild) CHECK(at_rest >= states.size() / 2);
}
