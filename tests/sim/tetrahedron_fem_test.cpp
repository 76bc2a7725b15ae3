// TetrahedronFEMForceField against invariants and analytic answers: no force after a rigid motion
// of the rest shape (large, polar), Hooke's law on a uniformly stretched bar, and the same bits on
// every executor and strategy.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "fem_test_mesh.hpp"
#include "settee/runtime/strategy.hpp"
#include "settee/scheduler/scheduler.hpp"
#include "settee/sim/components.hpp"
#include "settee/sim/forcefield/tetrahedron_fem_force_field.hpp"
#include "settee/sim/io/scene_builder.hpp"
#include "settee/sim/io/scene_file.hpp"
#include "settee/sim/core/node.hpp"
#include "settee/sim/simulation/simulation.hpp"
#include "sim_test_support.hpp"

using namespace settee;
using namespace settee::sim;
using settee::sim::test::executor;
using Fem = TetrahedronFEMForceField;

namespace {

struct Built {
    std::vector<Fem::Element> elements;
    std::vector<Fem::Frame> frames;
};

Built build(const test::TetMesh& m, Fem::Method method, double young = 5000, double poisson = 0.45) {
    Built b;
    for (const Tetrahedron& t : m.tets) {
        Fem::Frame f;
        b.elements.push_back(Fem::make_element(t, m.points, young, poisson, method, f));
        b.frames.push_back(f);
    }
    return b;
}

Mat3 random_rotation(std::mt19937& rng) {
    std::normal_distribution<double> n;
    return Quat(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
}

}  // namespace

TEST_CASE("FEM large and polar: no force after a rigid motion of the rest shape", "[sim][forcefield][fem]") {
    const test::TetMesh m = test::tet_bar(3, 2, 2, 0.5);
    std::mt19937 rng(11);
    for (const Fem::Method method : {Fem::Method::large, Fem::Method::polar}) {
        Built b = build(m, method);
        for (int trial = 0; trial < 5; ++trial) {
            const Mat3 r = random_rotation(rng);
            const Vec3 t(1.5, -2, 0.25);
            std::vector<Vec3> x;
            for (const Vec3& p : m.points) x.push_back(r * p + t);
            std::vector<Vec3> f(x.size(), Vec3::Zero());
            Fem::add_forces(b.elements, method, false, x, b.frames, f);
            double worst = 0;
            for (const Vec3& v : f) worst = std::max(worst, v.norm());
            INFO("method " << static_cast<int>(method) << " trial " << trial);
            // Forces of a 1% stretch are ~E h^2 0.01 = 12.5: round-off is far below.
            CHECK(worst <= 1e-9);
        }
    }
    // The small method does not have that invariance: a check that the test can fail.
    Built s = build(m, Fem::Method::small);
    const Mat3 r = Eigen::AngleAxisd(0.5, Vec3::UnitZ()).toRotationMatrix();
    std::vector<Vec3> x, f(m.points.size(), Vec3::Zero());
    for (const Vec3& p : m.points) x.push_back(r * p);
    Fem::add_forces(s.elements, Fem::Method::small, false, x, s.frames, f);
    double worst = 0;
    for (const Vec3& v : f) worst = std::max(worst, v.norm());
    CHECK(worst > 1);
}

TEST_CASE("FEM uniaxial stretch of a bar gives the stress E * strain", "[sim][forcefield][fem]") {
    // Bar 4 x 1 x 1 along x, stretched by strain eps with the lateral contraction -nu eps: a
    // uniform uniaxial stress E eps, which linear tetrahedra represent exactly. The end face
    // x = L then carries the reaction -E eps A, every inner node none.
    const double young = 5000, nu = 0.3, eps = 1e-3, side = 0.25;
    const test::TetMesh m = test::tet_bar(16, 4, 4, side);
    const double length = 16 * side, area = 1.0;
    std::vector<Vec3> x;
    for (const Vec3& p : m.points) x.emplace_back(p.x() * (1 + eps), p.y() * (1 - nu * eps), p.z() * (1 - nu * eps));
    // large and polar: the frame of the first edge and face, and the polar factor of the edge
    // matrix (rows = edges, SOFA's), both turn by O(eps) under a stretch: an O(eps) relative error.
    for (const auto& [method, tol] : {std::pair{Fem::Method::small, 1e-9}, std::pair{Fem::Method::polar, 1e-2},
                                      std::pair{Fem::Method::large, 1e-2}}) {
        Built b = build(m, method, young, nu);
        std::vector<Vec3> f(x.size(), Vec3::Zero());
        Fem::add_forces(b.elements, method, false, x, b.frames, f);
        Vec3 end = Vec3::Zero();
        double inner = 0;
        for (std::size_t i = 0; i < m.points.size(); ++i) {
            const Vec3& p = m.points[i];
            if (std::abs(p.x() - length) < 1e-12) end += f[i];
            const bool boundary = p.x() < 1e-12 || std::abs(p.x() - length) < 1e-12 || p.y() < 1e-12 ||
                                  std::abs(p.y() - 1) < 1e-12 || p.z() < 1e-12 || std::abs(p.z() - 1) < 1e-12;
            if (!boundary) inner = std::max(inner, f[i].norm());
        }
        const double expected = -young * eps * area;
        INFO("method " << static_cast<int>(method));
        CHECK(std::abs(end.x() - expected) <= tol * std::abs(expected));
        CHECK(std::abs(end.y()) + std::abs(end.z()) <= tol * std::abs(expected) + 1e-12);
        CHECK(inner <= tol * std::abs(expected) + 1e-9);
    }
}

namespace {

/// A bar hanging from its x = 0 end under gravity: implicit Euler + CG, method `method`.
std::string hanging_bar(const std::string& method) {
    const test::TetMesh m = test::tet_bar(8, 2, 2, 0.25);
    std::string fixed;
    for (std::size_t i = 0; i < m.points.size(); ++i)
        if (m.points[i].x() == 0) fixed += std::to_string(i) + " ";
    return "<Node dt=\"0.01\" gravity=\"0 -10 0\"><EulerImplicitSolver/>"
           "<CGLinearSolver iterations=\"25\" tolerance=\"1e-9\" threshold=\"1e-12\"/>"
           "<MeshTopology tetrahedra=\"" + m.tets_text() + "\"/><MechanicalObject position=\"" + m.positions_text() +
           "\"/><UniformMass totalMass=\"1\"/><FixedProjectiveConstraint indices=\"" + fixed +
           "\"/><TetrahedronFEMForceField youngModulus=\"3000\" poissonRatio=\"0.3\" method=\"" + method +
           "\" updateStiffnessMatrix=\"" + (method == "polar" ? "true" : "false") + "\"/></Node>";
}

std::uint64_t run(const std::string& text, std::size_t block, scheduler::ExecutorKind s, unsigned threads,
                  runtime::Strategy gs, int steps) {
    Scene scene = io::build_scene(io::read_scene_string(text, "t.scn"), default_factory());
    Simulation sim(scene, block);
    auto exec = executor(s, threads);
    for (int i = 0; i < steps; ++i) sim.step(*exec, gs);
    return sim.state_hash();
}

}  // namespace

TEST_CASE("FEM: the same bits on every executor and strategy", "[sim][fem][determinism]") {
    const std::vector<unsigned> thread_counts = test::determinism_thread_counts();
    for (const std::string method : {"large", "polar", "small"}) {
        INFO(method);
        const std::string text = hanging_bar(method);  // 81 points, 192 tetrahedra: 2 and 3 blocks of 64
        const int steps = 2;
        const std::uint64_t reference = run(text, 64, scheduler::ExecutorKind::serial, 1, runtime::Strategy::fine, steps);
        REQUIRE(reference != run(text, 64, scheduler::ExecutorKind::serial, 1, runtime::Strategy::fine, 0));
        // Every executor and thread count on one method, one executor for the others (< 1 s).
        const auto executors = method == "large" ? std::vector{scheduler::ExecutorKind::work_stealing,
                                                               scheduler::ExecutorKind::work_stealing_locality,
                                                               scheduler::ExecutorKind::central_queue}
                                                 : std::vector{scheduler::ExecutorKind::work_stealing};
        for (const auto s : executors)
            for (const unsigned t : thread_counts) {
                if (method != "large" ? t != 4 : s != scheduler::ExecutorKind::work_stealing && (t == 1 || t == 4))
                    continue;
                for (const auto gs : {runtime::Strategy::fine, runtime::Strategy::coarse,
                                      runtime::Strategy::static_partition, runtime::Strategy::affinity}) {
                    INFO(scheduler::to_string(s) << "/" << t << " " << runtime::to_string(gs));
                    CHECK(run(text, 64, s, t, gs, steps) == reference);
                }
            }
    }
}

TEST_CASE("FEM large and polar tasks: no force after a rigid rotation of every node", "[sim][forcefield][fem]") {
    // The same invariance through the emitted tasks (several element and point blocks), on a
    // scene's state whose every point is rotated and moved; small, which lacks it, as a control.
    const test::TetMesh m = test::tet_bar(4, 2, 2, 0.5);
    const Mat3 r = Eigen::AngleAxisd(1.1, Vec3(1, 2, -0.5).normalized()).toRotationMatrix();
    for (const std::string method : {"large", "polar", "small"}) {
        INFO(method);
        Scene scene = io::build_scene(io::read_scene_string("<Node><MeshTopology tetrahedra=\"" + m.tets_text() +
                                                                "\"/><MechanicalObject position=\"" + m.positions_text() +
                                                                "\"/><TetrahedronFEMForceField method=\"" + method +
                                                                "\"/></Node>",
                                                            "t.scn"),
                                      default_factory());
        auto* state = scene.root().find<MechanicalObject<Vec3Types>>();
        auto* fem = scene.root().find<Fem>();
        for (Vec3& p : state->position.value()) p = r * p + Vec3(0.3, -1, 2);
        for (Vec3& f : state->force.value()) f.setZero();
        test::run_alone([&](StepBuilder& sb) { fem->emit_add_force(sb); }, 16);
        double worst = 0;
        for (const Vec3& f : *state->force) worst = std::max(worst, f.norm());
        if (method == "small")
            CHECK(worst > 1);
        else
            CHECK(worst <= 1e-9);
    }
}

TEST_CASE("FEM: the static partition splits the element blocks evenly between workers", "[sim][fem][strategy]") {
    // scenes/fem_large.scn: 10080 tetrahedra in 40 blocks of about 252, next to dozens of small
    // tasks (vector operations, the mass, the constraint). Without cost estimates the partition
    // balanced task counts, so the worker that took the small tasks got fewer element blocks
    // (461 against 619 over five steps' CG products in a trace of the 2-worker run).
    const std::filesystem::path file = std::filesystem::path(test::scenes_dir()) / "fem_large.scn";
    const io::DataPath roots({std::filesystem::path(test::scenes_dir())});
    Scene scene = io::build_scene(io::read_scene_file(file, roots), default_factory(), roots);
    Simulation sim(scene);
    runtime::CompiledGraph& g = sim.step_graph();
    for (const unsigned workers : {2u, 3u}) {
        INFO(workers << " workers");
        const auto m = g.static_mapping(workers);
        std::vector<int> blocks(workers, 0);
        int total = 0;
        for (std::uint32_t t = 0; t < g.task_count(); ++t) {
            const std::string_view name = g.task_name(runtime::TaskId{t});
            if (name.size() >= 18 && name.substr(name.size() - 18) == ".addForce.elements") {
                ++blocks[m[t]];
                ++total;
            }
        }
        REQUIRE(total == 40);  // 10080 elements in blocks of at most 256
        const auto [lo, hi] = std::minmax_element(blocks.begin(), blocks.end());
        CHECK(*hi - *lo <= 1);
    }
}

TEST_CASE("FEM tasks: addForce and addDForce have the bits of the serial loops", "[sim][forcefield][fem][determinism]") {
    // The emitted tasks keep their Frames two elements side by side and compute addDForce two
    // at a time (tetrahedron_fem_force_field.hpp); the serial add_forces / add_dforces, one
    // element at a time on Frames, are the reference. An odd element count leaves a pair half
    // used; block sizes of one task, of several blocks and of odd blocks.
    test::TetMesh m = test::tet_bar(3, 2, 1, 0.5);
    if (m.tets.size() % 2 == 0) m.tets.pop_back();
    REQUIRE(m.tets.size() % 2 == 1);
    const auto same_bits = [](const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
        return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
    };
    std::mt19937 rng(21);
    std::uniform_real_distribution<double> u(-0.1, 0.1);
    const Mat3 r = random_rotation(rng);
    for (const auto& [method, update] : {std::pair{Fem::Method::small, false}, std::pair{Fem::Method::large, false},
                                         std::pair{Fem::Method::polar, false}, std::pair{Fem::Method::polar, true}}) {
        const std::string name = method == Fem::Method::small ? "small" : method == Fem::Method::large ? "large" : "polar";
        for (const std::size_t block : {std::size_t{4096}, std::size_t{8}, std::size_t{5}}) {
            INFO(name << (update ? " updating" : "") << ", blocks of " << block);
            Scene scene = io::build_scene(
                io::read_scene_string("<Node><MeshTopology tetrahedra=\"" + m.tets_text() +
                                          "\"/><MechanicalObject position=\"" + m.positions_text() +
                                          "\"/><TetrahedronFEMForceField youngModulus=\"3000\" poissonRatio=\"0.3\" "
                                          "method=\"" + name + "\" updateStiffnessMatrix=\"" +
                                          (update ? "true" : "false") + "\"/></Node>",
                                      "t.scn"),
                default_factory());
            auto* state = scene.root().find<MechanicalObject<Vec3Types>>();
            auto* fem = scene.root().find<Fem>();
            Built ref = build(m, method, 3000, 0.3);
            for (Vec3& p : state->position.value()) p = r * (p + Vec3(u(rng), u(rng), u(rng))) + Vec3(1, -2, 0.5);
            std::vector<Vec3>& dx = state->deriv(vec::dx);
            for (Vec3& d : dx) d = Vec3(u(rng), u(rng), u(rng));
            const std::vector<Vec3> x = *state->position;
            const double k = -0.37;

            for (Vec3& f : state->force.value()) f.setZero();
            test::run_alone([&](StepBuilder& sb) { fem->emit_add_force(sb); }, block);
            std::vector<Vec3> f(x.size(), Vec3::Zero());
            Fem::add_forces(ref.elements, method, update, x, ref.frames, f);
            CHECK(same_bits(*state->force, f));

            std::vector<Vec3>& df = state->deriv(vec::df);
            for (Vec3& d : df) d.setZero();
            test::run_alone([&](StepBuilder& sb) { fem->emit_add_dforce(sb, vec::dx, vec::df, StepFactor{k, 0, 0}); },
                            block);
            std::vector<Vec3> expected(x.size(), Vec3::Zero());
            Fem::add_dforces(ref.elements, ref.frames, dx, k, expected);
            CHECK(same_bits(state->deriv(vec::df), expected));
            double largest = 0;
            for (const Vec3& d : expected) largest = std::max(largest, d.norm());
            CHECK(largest > 1);  // the product is not trivially zero
        }
    }
}
