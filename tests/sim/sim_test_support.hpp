// Helpers shared by the sim tests: a scene from inline text, a two-thread executor, and running
// one component's emitted tasks on their own.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "../build_flags.hpp"
#include "settee/runtime/compiled_graph.hpp"
#include "settee/runtime/graph.hpp"
#include "settee/scheduler/scheduler.hpp"
#include "settee/sim/components.hpp"
#include "settee/sim/core/scene.hpp"
#include "settee/sim/io/scene_builder.hpp"
#include "settee/sim/simulation/step_builder.hpp"

namespace settee::sim::test {

/// ThreadSanitizer and the perturbation build run the scenes about 10x slower than release
/// (tests/build_flags.hpp).
inline constexpr bool kSlowBuild = ::settee::build_flags::kTsan || ::settee::build_flags::kPerturb;

/// AddressSanitizer (clang's, -O1): slower still on the collision scenes (chainAll about 16x).
inline constexpr bool kAsanBuild = ::settee::build_flags::kAsan;

/// Any sanitizer or the perturbation build: the long scene runs are shorter there.
inline constexpr bool kSanitizedBuild = kSlowBuild || kAsanBuild;

/// Worker counts for the "same bits on every executor" tests: every count in release; 2 and 4
/// under ThreadSanitizer and perturbation (~10x slower, and their races show with two workers
/// already); 2 and the oversubscribed 8 under AddressSanitizer, where a task that touches memory
/// freed too early is likeliest to be caught by interleavings of more workers than cores.
inline std::vector<unsigned> determinism_thread_counts() {
    if (kSlowBuild) return {2u, 4u};
    if (kAsanBuild) return {2u, 8u};
    return {1u, 2u, 4u, 8u};
}

/// The project's scenes/ folder. It is compiled into one generated file (tests/sim/CMakeLists.txt)
/// rather than passed as a definition to every test file: the compiler cache hashes a
/// definition's value, so each clone's absolute path would make all of them miss.
const char* scenes_dir();

/// The scene an inline `.scn` text describes (errors name "t.scn").
inline Scene build(const std::string& text) {
    return io::build_scene(io::read_scene_string(text, "t.scn"), default_factory());
}

/// The default executor kind on two threads.
inline std::unique_ptr<scheduler::Executor> executor() {
    scheduler::Options o;
    o.threads = 2;
    return scheduler::make_executor(o);
}

/// An executor of kind `s` on `threads` threads.
inline std::unique_ptr<scheduler::Executor> executor(scheduler::ExecutorKind s, unsigned threads) {
    scheduler::Options o;
    o.kind = s;
    o.threads = threads;
    return scheduler::make_executor(o);
}

/// A collision pipeline for the root of an inline scene: brute-force broad phase, BVH narrow
/// phase, MinProximityIntersection with these distances, penalty contacts.
inline std::string penalty_pipeline(double alarm, double contact) {
    std::ostringstream o;
    o << "<CollisionPipeline/><BruteForceBroadPhase/><BVHNarrowPhase/>"
      << "<MinProximityIntersection alarmDistance=\"" << alarm << "\" contactDistance=\"" << contact << "\"/>"
      << "<CollisionResponse response=\"PenalityContactForceField\"/>";
    return o.str();
}

/// Two spheres on their own explicit solvers in a head-on collision, without gravity: masses 1
/// and 2, velocities 1 and -0.25 along x, centres 0.1 apart across; they touch once (their
/// contact force field at the root) and part, within 1500 steps of 0.001 s.
inline std::string head_on_spheres_scene() {
    return "<Node name=\"root\" dt=\"0.001\" gravity=\"0 0 0\">" + penalty_pipeline(0.2, 0.1) +
           "<Node name=\"a\"><EulerExplicitSolver/><MechanicalObject position=\"0 0 0\" velocity=\"1 0 0\"/>"
           "<UniformMass totalMass=\"1\"/><SphereCollisionModel radius=\"0.5\"/></Node>"
           "<Node name=\"b\"><EulerExplicitSolver/><MechanicalObject position=\"2 0.1 0\" velocity=\"-0.25 0 0\"/>"
           "<UniformMass totalMass=\"2\"/><SphereCollisionModel radius=\"0.5\"/></Node></Node>";
}

/// Points as a `position` attribute, every digit kept.
inline std::string points_text(const std::vector<Vec3>& ps) {
    std::ostringstream o;
    o.precision(17);
    for (const Vec3& p : ps) o << p.x() << ' ' << p.y() << ' ' << p.z() << ' ';
    return o.str();
}

/// Runs what `emit` emits once, as its own graph (blocks of `block_size` elements).
inline void run_alone(const std::function<void(StepBuilder&)>& emit, std::size_t block_size) {
    runtime::Graph g("alone");
    StepBuilder sb(g, block_size);
    emit(sb);
    runtime::CompiledGraph c = g.compile();
    sb.bind(c);
    auto exec = executor();
    StepParams params;
    runtime::RunOptions o;
    o.params = params;
    c.run(*exec, o);
}

}  // namespace settee::sim::test
