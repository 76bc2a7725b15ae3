// Determinism over the project's own scenes (scenes/*.scn): the state hash after a few steps is
// the same on every executor kind, worker count (1, 2, 4, 8) and graph strategy as on the
// serial executor with the fine strategy. The reference is computed in the test, never written
// into it. Steps are few so that the large scenes (the 10^4-point cloth) stay well under a
// second per scene in release.
#include <catch2/catch.hpp>

#include <cstring>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "settee/runtime/strategy.hpp"
#include "settee/scheduler/scheduler.hpp"
#include "settee/sim/components.hpp"
#include "settee/sim/io/data_path.hpp"
#include "settee/sim/io/scene_builder.hpp"
#include "settee/sim/io/scene_file.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/mechanical_actions.hpp"
#include "settee/sim/simulation/simulation.hpp"

#include "sim_test_support.hpp"

using namespace settee;
using namespace settee::sim;
using settee::sim::test::executor;
using settee::sim::test::kAsanBuild;
using settee::sim::test::kSlowBuild;

namespace {


/// A scene of scenes/ and a way back to its initial positions and velocities, so that one
/// compiled simulation serves every configuration.
struct SceneRun {
    Scene scene;
    std::vector<std::function<void()>> restore;

    explicit SceneRun(const std::string& file)
        : scene(io::build_scene(io::read_scene_file(std::filesystem::path(test::scenes_dir()) / file, {}),
                                default_factory())) {
        keep<Vec3Types>();
        keep<Rigid3Types>();
    }
    template <class T>
    void keep() {
        for (BaseMechanicalState* b : collect<BaseMechanicalState>(scene.root()))
            if (auto* s = dynamic_cast<MechanicalObject<T>*>(b))
                restore.push_back([s, x = s->coord(vec::position), v = s->deriv(vec::velocity)] {
                    s->coord(vec::position) = x;
                    s->deriv(vec::velocity) = v;
                });
    }
    void reset() {
        for (auto& r : restore) r();
    }
};

/// Runs `file` for `steps` steps from its initial state in every configuration and compares the
/// hash with the serial executor's (per-element tasks in blocks of `block_size`).
void same_bits_everywhere(const std::string& file, int steps, std::size_t block_size = 256) {
    SceneRun run(file);
    Simulation sim(run.scene, block_size);
    const std::uint64_t initial = sim.state_hash();
    const auto hash_after = [&](scheduler::Executor& exec, runtime::Strategy gs) {
        run.reset();
        REQUIRE(sim.state_hash() == initial);
        for (int i = 0; i < steps; ++i) sim.step(exec, gs);
        return sim.state_hash();
    };
    const auto serial = executor(scheduler::ExecutorKind::serial, 1);
    const std::uint64_t reference = hash_after(*serial, runtime::Strategy::fine);
    REQUIRE(reference != initial);  // the scene moved
    std::vector<unsigned> threads{1, 2, 4, 8};
    if (kSlowBuild) threads = {2};  // the races show with two workers already
    if (kAsanBuild) threads = {2, 8};  // and more workers than cores, for memory freed too early
    for (const auto s : {scheduler::ExecutorKind::serial, scheduler::ExecutorKind::work_stealing,
                         scheduler::ExecutorKind::work_stealing_locality, scheduler::ExecutorKind::central_queue})
        for (const unsigned t : threads) {
            if (s == scheduler::ExecutorKind::serial && t != threads.front()) continue;
            const auto exec = executor(s, s == scheduler::ExecutorKind::serial ? 1 : t);
            for (const auto gs : {runtime::Strategy::fine, runtime::Strategy::coarse, runtime::Strategy::static_partition,
                                  runtime::Strategy::affinity}) {
                INFO(file << ": " << scheduler::to_string(s) << "/" << t << " " << runtime::to_string(gs));
                CHECK(hash_after(*exec, gs) == reference);
            }
        }
}

}  // namespace

TEST_CASE("scenes/spring_chain.scn gives the same bits on every executor and strategy", "[sim][scenes][determinism]") {
    same_bits_everywhere("spring_chain.scn", 40);
}

TEST_CASE("scenes/many_cubes.scn gives the same bits on every executor and strategy", "[sim][scenes][determinism]") {
    same_bits_everywhere("many_cubes.scn", 3);
}

TEST_CASE("scenes/cloth.scn gives the same bits on every executor and strategy", "[sim][scenes][determinism]") {
    same_bits_everywhere("cloth.scn", 1);
}

TEST_CASE("scenes/ffd_grid.scn gives the same bits on every executor and strategy", "[sim][scenes][determinism][grid]") {
    // Blocks of 32: the grid's springs (72 points), its CG products and the mapped surface's
    // gathers (162 points) all run as several per-block tasks.
    same_bits_everywhere("ffd_grid.scn", 3, 32);
}

TEST_CASE("scenes/rigid_pendulum.scn gives the same bits on every executor and strategy", "[sim][scenes][determinism][rigid]") {
    same_bits_everywhere("rigid_pendulum.scn", 40);
}

TEST_CASE("SOFA's Demos/mixedPendulum.scn gives the same bits on every executor and strategy",
          "[sim][scenes][determinism][rigid]") {
    const char* rel = "scenes/Demos/mixedPendulum.scn";
    const auto file = io::DataPath::from_environment().resolve(rel, {});
    if (!file) {
        WARN("skipped: " << rel << " not found along SETTEE_DATA_PATH (set it to <sofa-data>:<sofa-data>/scenes)");
        return;
    }
    same_bits_everywhere(std::filesystem::absolute(*file).string(), 40);  // an absolute path replaces scenes/
}

TEST_CASE("scenes/fem_beam.scn gives the same bits on every executor and strategy", "[sim][scenes][determinism][fem]") {
    same_bits_everywhere("fem_beam.scn", 1);
}

TEST_CASE("scenes/four_kinds.scn gives the same bits on every executor and strategy", "[sim][scenes][determinism]") {
    // The four kinds of objects under four solvers: coarse and affinity schedule each solver's
    // group as a whole; blocks of 32 split the larger ones into several per-block tasks.
    same_bits_everywhere("four_kinds.scn", 2, 32);
}

TEST_CASE("scenes/falling_objects.scn gives the same bits on every executor and strategy",
          "[sim][scenes][determinism][collision]") {
    // 40 steps: contacts with the floor and between objects start (recompiles), and
    // every run after the first starts from a reset state with the previous run's contact force
    // fields still in the scene: the structure must follow the state, not the history.
    same_bits_everywhere("falling_objects.scn", 40);
}
