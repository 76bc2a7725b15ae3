// Explicit dynamics against analytic answers: free fall, a spring's period, resting on a plane,
// fixed points; and the same bits for every executor and strategy.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "settee/runtime/strategy.hpp"
#include "settee/scheduler/scheduler.hpp"
#include "settee/sim/components.hpp"
#include "settee/sim/io/scene_builder.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/simulation.hpp"
#include "settee/sim/simulation/state_recorder.hpp"
#include "sim_test_data.hpp"
#include "sim_test_support.hpp"

using namespace settee;
using namespace settee::sim;
using settee::sim::test::executor;
using settee::sim::test::build;

namespace {

/// Fewer worker counts in the sanitizer and perturbation builds (sim_test_support.hpp).
const std::vector<unsigned> kThreadCounts = settee::sim::test::determinism_thread_counts();

MechanicalObject<Vec3Types>& state(Scene& s, const char* name) {
    return dynamic_cast<MechanicalObject<Vec3Types>&>(*s.root().object(name));
}

/// The positions and springs ("i j ks kd L0" each) of an n x n grid of points 0.1 apart at
/// y = 1, each joined to its right and upper neighbour.
std::pair<std::string, std::string> spring_grid(int n) {
    std::string pos, springs;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            pos += std::to_string(i * 0.1) + " 1 " + std::to_string(j * 0.1) + " ";
            if (i + 1 < n) springs += std::to_string(j * n + i) + " " + std::to_string(j * n + i + 1) + " 500 1 0.1 ";
            if (j + 1 < n) springs += std::to_string(j * n + i) + " " + std::to_string((j + 1) * n + i) + " 500 1 0.1 ";
        }
    return {pos, springs};
}

/// Runs `text` for `steps` steps (blocks of 64 points) on the serial executor and on every
/// executor kind, thread count and graph strategy, and checks the state hashes are equal
/// (and that the state moved).
void same_bits_for_text(const std::string& text, int steps) {
    const auto run = [&](scheduler::ExecutorKind s, unsigned threads, runtime::Strategy gs, int n) {
        Scene scene = build(text);
        Simulation sim(scene, 64);
        auto exec = executor(s, threads);
        for (int i = 0; i < n; ++i) sim.step(*exec, gs);
        return sim.state_hash();
    };
    const std::uint64_t reference = run(scheduler::ExecutorKind::serial, 1, runtime::Strategy::fine, steps);
    REQUIRE(reference != run(scheduler::ExecutorKind::serial, 1, runtime::Strategy::fine, 0));  // things moved
    for (const auto s : {scheduler::ExecutorKind::work_stealing, scheduler::ExecutorKind::work_stealing_locality,
                         scheduler::ExecutorKind::central_queue})
        for (const unsigned t : kThreadCounts)
            for (const auto gs : {runtime::Strategy::fine, runtime::Strategy::coarse, runtime::Strategy::static_partition,
                                  runtime::Strategy::affinity}) {
                INFO(scheduler::to_string(s) << "/" << t << " " << runtime::to_string(gs));
                CHECK(run(s, t, gs, steps) == reference);
            }
}

}  // namespace

TEST_CASE("explicit free fall follows the symplectic Euler recurrence", "[sim][dynamics]") {
    Scene scene = build(
        "<Node dt=\"0.01\" gravity=\"0 0 -10\"><EulerExplicitSolver/>"
        "<MechanicalObject name=\"m\" position=\"1 2 3\"/><UniformMass totalMass=\"2\"/></Node>");
    Simulation sim(scene);
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    const int n = 100;
    for (int i = 0; i < n; ++i) sim.step(*exec);
    // v_n = n h g, x_n = x_0 + h^2 g n (n + 1) / 2 (velocity first, then position).
    const double h = 0.01, g = -10;
    auto& m = state(scene, "m");
    CHECK(m.velocity->at(0).z() == Approx(n * h * g).epsilon(1e-12));
    CHECK(m.position->at(0).z() == Approx(3 + h * h * g * n * (n + 1) / 2).epsilon(1e-12));
    CHECK(m.position->at(0).x() == 1);
    CHECK(sim.time() == Approx(1.0));
    CHECK(sim.recompiles() == 0);
    // The exact fall is 3 - 5 t^2 = -2 at t = 1; the scheme's error is h g t / 2 = 0.05.
    CHECK(std::abs(m.position->at(0).z() - (3 - 5.0)) == Approx(0.05).epsilon(1e-9));
}

TEST_CASE("a mass on a spring oscillates with period 2 pi sqrt(m / k)", "[sim][dynamics]") {
    // Point 0 fixed at the origin, point 1 of mass 0.5 at rest length 1 plus 0.1, k = 200, no
    // damping, no gravity: x(t) - 1 = 0.1 cos(w t), w = sqrt(k / m) = 20, period pi / 10.
    Scene scene = build(
        "<Node dt=\"0.0005\" gravity=\"0 0 0\"><EulerExplicitSolver/>"
        "<MechanicalObject name=\"m\" position=\"0 0 0  1.1 0 0\"/><UniformMass vertexMass=\"0.5\"/>"
        "<FixedProjectiveConstraint indices=\"0\"/>"
        "<SpringForceField spring=\"0 1 200 0 1\"/></Node>");
    Simulation sim(scene);
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    auto& m = state(scene, "m");
    // Upward zero crossings of the displacement give the period.
    std::vector<double> crossings;
    double prev = m.position->at(1).x() - 1;
    for (int i = 0; i < 2000; ++i) {
        sim.step(*exec);
        const double now = m.position->at(1).x() - 1;
        if (prev < 0 && now >= 0) crossings.push_back(sim.time() - 0.0005 * now / (now - prev));
        prev = now;
    }
    REQUIRE(crossings.size() >= 2);
    const double period = (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
    CHECK(period == Approx(std::numbers::pi / 10).epsilon(0.01));
    CHECK(m.position->at(0) == Vec3::Zero());  // the fixed point never moved
    CHECK(m.velocity->at(0) == Vec3::Zero());
}

TEST_CASE("a point resting on a plane settles at the penetration m g / k", "[sim][dynamics]") {
    Scene scene = build(
        "<Node dt=\"0.001\" gravity=\"0 -10 0\"><EulerExplicitSolver/>"
        "<MechanicalObject name=\"m\" position=\"0 0.05 0\"/><UniformMass vertexMass=\"2\"/>"
        "<PlaneForceField normal=\"0 1 0\" d=\"0\" stiffness=\"4000\" damping=\"4000\"/></Node>");
    Simulation sim(scene);
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    for (int i = 0; i < 20000; ++i) sim.step(*exec);
    // m g / k = 2 * 10 / 4000 = 0.005 below the plane.
    CHECK(state(scene, "m").position->at(0).y() == Approx(-0.005).epsilon(1e-3));
    CHECK(std::abs(state(scene, "m").velocity->at(0).y()) < 1e-6);
}

TEST_CASE("a diverging simulation stops with an error naming the object and the step", "[sim][dynamics]") {
    // A stiff spring with a huge time step explodes under explicit Euler.
    Scene scene = build(
        "<Node dt=\"1\" gravity=\"0 0 0\"><EulerExplicitSolver/>"
        "<MechanicalObject name=\"m\" position=\"0 0 0  2 0 0\"/><UniformMass vertexMass=\"1\"/>"
        "<SpringForceField spring=\"0 1 1000000 0 1\"/></Node>");
    Simulation sim(scene);
    auto exec = executor(scheduler::ExecutorKind::serial, 1);
    try {
        for (int i = 0; i < 1000; ++i) sim.step(*exec);
        FAIL("never diverged");
    } catch (const io::SceneError& e) {
        CHECK(e.element() == "<MechanicalObject name=\"m\">");
        CHECK(e.message().find("diverged at step") != std::string::npos);
    }
}

TEST_CASE("divergence is caught by the step's check tasks: the object that diverged, at the same step everywhere",
          "[sim][dynamics]") {
    // Three objects under one solver; only "bad" has a spring stiff enough to explode at this
    // time step. The check runs as one task per state inside the step graph, so on several
    // workers it must still name "bad" (not the first or the last state) and stop at the step a
    // plain serial loop of the same integrator stops at.
    const std::string text =
        "<Node dt=\"0.5\" gravity=\"0 0 0\"><EulerExplicitSolver/>"
        "<Node name=\"a\"><MechanicalObject name=\"good1\" position=\"0 0 0  2 0 0\"/><UniformMass vertexMass=\"1\"/>"
        "<SpringForceField spring=\"0 1 1 0 2\"/></Node>"
        "<Node name=\"b\"><MechanicalObject name=\"bad\" position=\"0 0 0  2 0 0\"/><UniformMass vertexMass=\"1\"/>"
        "<SpringForceField spring=\"0 1 1000000 0 1\"/></Node>"
        "<Node name=\"c\"><MechanicalObject name=\"good2\" position=\"0 0 0  2 0 0\"/><UniformMass vertexMass=\"1\"/>"
        "<SpringForceField spring=\"0 1 1 0 2\"/></Node></Node>";
    const auto in = [](Scene& sc, const char* node, const char* name) -> MechanicalObject<Vec3Types>& {
        return dynamic_cast<MechanicalObject<Vec3Types>&>(*sc.root().child(node)->object(name));
    };
    // The reference: the first step at which the serial executor's run reports divergence, and
    // independently the first step at which any of bad's components is no longer finite.
    std::uint64_t reference_step = 0;
    {
        Scene scene = build(text);
        Simulation sim(scene);
        auto exec = executor(scheduler::ExecutorKind::serial, 1);
        auto& bad = in(scene, "b", "bad");
        for (std::uint64_t i = 1; i <= 1000 && reference_step == 0; ++i) {
            bool threw = false;
            try {
                sim.step(*exec);
            } catch (const io::SceneError&) {
                threw = true;
            }
            bool all_finite = true;
            for (const Vec3& x : *bad.position) all_finite = all_finite && x.allFinite();
            for (const Vec3& v : *bad.velocity) all_finite = all_finite && v.allFinite();
            REQUIRE(threw == !all_finite);  // it throws exactly at the first non-finite step
            if (threw) reference_step = i;
        }
        REQUIRE(reference_step > 1);
    }
    for (const auto& [kind, threads] : {std::pair{scheduler::ExecutorKind::work_stealing, 2u},
                                        std::pair{scheduler::ExecutorKind::work_stealing, 4u},
                                        std::pair{scheduler::ExecutorKind::central_queue, 2u}}) {
        for (const runtime::Strategy strategy : {runtime::Strategy::fine, runtime::Strategy::static_partition}) {
            Scene scene = build(text);
            Simulation sim(scene);
            auto exec = executor(kind, threads);
            std::uint64_t stopped = 0;
            std::string element, message;
            for (std::uint64_t i = 1; i <= reference_step && stopped == 0; ++i) {
                try {
                    sim.step(*exec, strategy);
                } catch (const io::SceneError& e) {
                    stopped = i;
                    element = e.element();
                    message = e.message();
                }
            }
            CAPTURE(threads, message);
            CHECK(stopped == reference_step);
            CHECK(element == "<MechanicalObject name=\"bad\">");
            CHECK(message.find("diverged at step " + std::to_string(reference_step)) != std::string::npos);
            // The good objects stayed finite: the error was not a false alarm on them.
            for (const auto& [node, name] : {std::pair{"a", "good1"}, std::pair{"c", "good2"}})
                for (const Vec3& x : *in(scene, node, name).position) CHECK(x.allFinite());
        }
    }
}

TEST_CASE("explicit dynamics give the same bits on every executor and strategy", "[sim][dynamics][determinism]") {
    // A cloth-like grid of springs between many points, several blocks per state.
    const auto [pos, springs] = spring_grid(24);
    const std::string text = "<Node dt=\"0.001\"><EulerExplicitSolver/><Node name=\"a\"><MechanicalObject position=\"" + pos +
                             "\"/><UniformMass totalMass=\"1\"/><FixedProjectiveConstraint indices=\"0 23\"/>"
                             "<SpringForceField spring=\"" + springs + "\"/>"
                             "<PlaneForceField normal=\"0 1 0\" d=\"0.8\" stiffness=\"1000\"/></Node>"
                             "<Node name=\"b\"><MechanicalObject position=\"" + pos +
                             "\"/><UniformMass totalMass=\"2\"/><SpringForceField spring=\"" + springs + "\"/></Node></Node>";
    same_bits_for_text(text, 50);  // 576 points: 9 blocks of 64 per per-point task
}

TEST_CASE("recorded states read back as the trajectory that was simulated", "[sim][dynamics][io]") {
    settee::sim::test::ScratchDir dir;
    Scene scene = build(
        "<Node dt=\"0.01\" gravity=\"0 0 -10\"><EulerExplicitSolver/>"
        "<Node name=\"body\"><MechanicalObject name=\"m\" position=\"0 0 5  1 0 5\"/><UniformMass totalMass=\"2\"/></Node>"
        "<Node name=\"unsolved\"/></Node>");
    Simulation sim(scene);
    StateRecorder rec(scene, dir.path());
    REQUIRE(rec.files().size() == 1);
    CHECK(rec.files()[0].filename() == "0_m.txt");
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    for (int i = 0; i < 10; ++i) {
        rec.record(sim.time());
        sim.step(*exec);
    }
    const io::StateTrajectory t = io::read_state_file(rec.files()[0]);
    REQUIRE(t.frames.size() == 10);
    for (int n = 0; n < 10; ++n) {
        // Recorded before step n, i.e. after n steps: z = 5 + h^2 g n (n + 1) / 2, v = n h g.
        const double z = 5 - 0.001 * n * (n + 1) / 2.0;
        CHECK(t.frames[n].time == Approx(0.01 * n));
        CHECK(t.frames[n].x[2] == Approx(z).epsilon(1e-6));
        CHECK(t.frames[n].v[2] == Approx(-0.1 * n).epsilon(1e-6).margin(1e-12));
    }
}

TEST_CASE("implicit Euler: free fall is exact in velocity, a stiff spring stays stable", "[sim][dynamics][implicit]") {
    SECTION("free fall: M dv = h M g, so v_n = n h g and x as the symplectic recurrence") {
        Scene scene = build(
            "<Node dt=\"0.01\" gravity=\"0 -10 0\"><EulerImplicitSolver/><CGLinearSolver iterations=\"10\"/>"
            "<MechanicalObject name=\"m\" position=\"0 0 0  1 0 0\"/><UniformMass totalMass=\"3\"/></Node>");
        Simulation sim(scene);
        auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
        for (int i = 0; i < 50; ++i) sim.step(*exec);
        auto& m = state(scene, "m");
        CHECK(m.velocity->at(1).y() == Approx(-0.01 * 10 * 50).epsilon(1e-9));
        CHECK(m.position->at(1).y() == Approx(-0.0001 * 10 * 50 * 51 / 2.0).epsilon(1e-9));
    }
    SECTION("a step 10x past explicit Euler's stability limit") {
        // k = 1e4, m = 1: w = 100, explicit symplectic Euler is stable only for h < 2 / w = 0.02.
        const std::string body = "<MechanicalObject name=\"m\" position=\"0 0 0  1.5 0 0\"/><UniformMass vertexMass=\"1\"/>"
                                 "<FixedProjectiveConstraint indices=\"0\"/><SpringForceField spring=\"0 1 10000 0 1\"/></Node>";
        Scene implicit = build("<Node dt=\"0.2\" gravity=\"0 0 0\"><EulerImplicitSolver/><CGLinearSolver/>" + body);
        Scene explicit_ = build("<Node dt=\"0.2\" gravity=\"0 0 0\"><EulerExplicitSolver/>" + body);
        Simulation si(implicit), se(explicit_);
        auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
        double worst = 0;
        for (int i = 0; i < 200; ++i) {
            si.step(*exec);
            worst = std::max(worst, std::abs(state(implicit, "m").position->at(1).x() - 1));
        }
        CHECK(worst <= 0.5 + 1e-9);  // never further from rest than it started
        CHECK(std::abs(state(implicit, "m").position->at(1).x() - 1) < 0.05);  // and damped towards rest
        CHECK_THROWS_AS([&] { for (int i = 0; i < 200; ++i) se.step(*exec); }(), io::SceneError);
    }
}

TEST_CASE("implicit dynamics (CG loops, reductions) give the same bits on every executor and strategy",
          "[sim][dynamics][implicit][determinism]") {
    const auto [pos, springs] = spring_grid(16);
    const std::string text = "<Node dt=\"0.01\"><EulerImplicitSolver rayleighStiffness=\"0.1\" rayleighMass=\"0.1\"/>"
                             "<CGLinearSolver iterations=\"25\" tolerance=\"1e-9\" threshold=\"1e-12\"/>"
                             "<Node name=\"a\"><MechanicalObject position=\"" + pos +
                             "\"/><UniformMass totalMass=\"1\"/><FixedProjectiveConstraint indices=\"0 15\"/>"
                             "<SpringForceField spring=\"" + springs + "\"/>"
                             "<PlaneForceField normal=\"0 1 0\" d=\"0.9\" stiffness=\"1000\"/></Node>"
                             "<Node name=\"b\"><MechanicalObject position=\"" + pos +
                             "\"/><UniformMass totalMass=\"2\"/><SpringForceField spring=\"" + springs + "\"/></Node></Node>";
    // 256 points: 4 blocks of 64 each, 8 pieces per dot product. 48 runs of up to 25 CG
    // iterations per step: 20 steps took 2.1 s in release and 86 s under ASan (8 workers on 2
    // cores), hence 8.
    same_bits_for_text(text, 8);
}

TEST_CASE("rigid bodies with many mapped points give the same bits on every executor and strategy",
          "[sim][dynamics][implicit][determinism][rigid]") {
    // 100 points on each of two frames (4 blocks of 64: RigidMapping's per-block partial sums),
    // an interaction spring from a fixed point, implicit Euler (the CG's products go down and up
    // the mapping) beside an explicitly integrated free frame.
    std::string pts;
    for (int i = 0; i < 100; ++i)
        pts += std::to_string(0.01 * i - 0.7) + " " + std::to_string(0.3 * std::sin(i)) + " " + std::to_string(0.2 * std::cos(3 * i)) + " ";
    const std::string body = "<MechanicalObject name=\"f\" template=\"Rigid3\" position=\"0.5 -1 0 0 0 0.2 0.9797959  -0.5 -1 0 0.1 0 0 0.9949874\" "
                             "velocity=\"0 0 0 0 0 0  0 0 0 1 0 0\"/><UniformMass vertexMass=\"1 1 [0.1 0 0,0 0.2 0,0 0 0.3]\"/>"
                             "<Node name=\"m\"><MechanicalObject name=\"p\" position=\"" + pts + pts + "\"/>"
                             "<RigidMapping rigidIndexPerPoint=\"" + [] { std::string s; for (int i = 0; i < 200; ++i) s += i < 100 ? "0 " : "1 "; return s; }() + "\"/></Node>";
    const std::string text = "<Node dt=\"0.005\" gravity=\"0 -10 0\">"
                             "<Node name=\"implicit\"><EulerImplicitSolver rayleighMass=\"0.1\"/><CGLinearSolver iterations=\"25\" tolerance=\"1e-9\" threshold=\"1e-12\"/>"
                             "<Node name=\"pin\"><MechanicalObject name=\"a\" position=\"0 0 0\"/><UniformMass totalMass=\"1\"/><FixedConstraint indices=\"0\"/></Node>"
                             "<Node name=\"b\">" + body + "</Node>"
                             "<SpringForceField object1=\"@pin/a\" object2=\"@b/m/p\" indices1=\"0 0\" indices2=\"3 160\" stiffness=\"300\" damping=\"1\" lengths=\"1 1.2\"/></Node>"
                             "<Node name=\"explicit\"><EulerExplicitSolver/>" + body + "</Node></Node>";
    same_bits_for_text(text, 6);
}
