// RigidMapping (Rigid3d -> Vec3d) against independent truths: a spinning body's mapped points
// keep their distances; applyJT against a brute-force sum of forces and torques; applyJ against
// finite differences of the mapping under the rigid update rule, and the adjoint identity
// dot(J dx, f) = dot(dx, J^T f); the mapping's errors.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <string>

#include "settee/runtime/graph.hpp"
#include "settee/scheduler/scheduler.hpp"
#include "settee/sim/components.hpp"
#include "settee/sim/io/scene_builder.hpp"
#include "settee/sim/mapping/rigid_mapping.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/simulation.hpp"
#include "settee/sim/visual/visual_model.hpp"
#include "sim_test_data.hpp"
#include "sim_test_support.hpp"

using namespace settee;
using namespace settee::sim;
using settee::sim::test::build;
using settee::sim::test::executor;
using settee::sim::test::run_alone;
using settee::sim::test::error_of;

namespace {

/// `n` points around frames 0 and 1 (rigidIndexPerPoint alternating), frames turned and moving.
std::string two_frame_scene(int n) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    std::string pts, idx;
    for (int i = 0; i < n; ++i) {
        pts += std::to_string(u(rng)) + " " + std::to_string(u(rng)) + " " + std::to_string(u(rng)) + "  ";
        idx += std::to_string(i % 2) + " ";
    }
    return "<Node gravity=\"0 0 0\"><EulerExplicitSolver/><Node name=\"body\">"
           "<MechanicalObject name=\"frames\" template=\"Rigid3\" position=\"1 2 3  0.2 -0.3 0.1 0.9273618  "
           "-1 0 0.5  0 0.6 0 0.8\" velocity=\"0.1 0.2 0.3  1 -2 0.5  0 0 0  0 0 3\"/>"
           "<UniformMass vertexMass=\"1 1 [1 0 0,0 2 0,0 0 3]\"/>"
           "<Node name=\"pts\"><MechanicalObject name=\"p\" position=\"" + pts + "\"/>"
           "<RigidMapping name=\"map\" rigidIndexPerPoint=\"" + idx + "\"/></Node></Node></Node>";
}

struct TwoFrames {
    Scene scene;
    MechanicalObject<Rigid3Types>* frames;
    MechanicalObject<Vec3Types>* points;
    RigidMapping* map;
    explicit TwoFrames(int n) : scene(build(two_frame_scene(n))) {
        Node* body = scene.root().child("body");
        frames = dynamic_cast<MechanicalObject<Rigid3Types>*>(body->object("frames"));
        points = dynamic_cast<MechanicalObject<Vec3Types>*>(body->child("pts")->object("p"));
        map = dynamic_cast<RigidMapping*>(body->child("pts")->object("map"));
    }
};

}  // namespace

TEST_CASE("mapped points follow their frame: x = R p + c, v = v + w x R p", "[sim][rigid][mapping]") {
    // SOFA's mixedPendulum: the mapped point "-1 0 0" is local to the frame at (3, 0, 0).
    Scene scene = build("<Node><MechanicalObject template=\"Rigid3\" position=\"3 0 0  0 0 0 1\"/>"
                        "<Node name=\"c\"><MechanicalObject name=\"p\" position=\"-1 0 0\"/><RigidMapping/></Node></Node>");
    CHECK(dynamic_cast<MechanicalObject<Vec3Types>&>(*scene.root().child("c")->object("p")).position->at(0) == Vec3(2, 0, 0));
    TwoFrames t(5);
    for (std::size_t i = 0; i < 5; ++i) {
        const std::uint32_t k = i % 2;
        const RigidCoord& c = t.frames->position->at(k);
        const RigidDeriv& v = t.frames->velocity->at(k);
        const Vec3 r = c.orientation.toRotationMatrix() * t.map->local_points()[i];
        CHECK((t.points->position->at(i) - (c.center + r)).norm() < 1e-14);
        CHECK((t.points->velocity->at(i) - (v.linear + v.angular.cross(r))).norm() < 1e-14);
    }
}

TEST_CASE("a spinning body's mapped points keep their mutual distances and their distance to the centre",
          "[sim][rigid][mapping]") {
    TwoFrames t(12);
    std::vector<Vec3> x0 = *t.points->position;
    std::vector<RigidCoord> f0 = *t.frames->position;
    Simulation sim(t.scene);
    auto exec = executor();
    for (int i = 0; i < 500; ++i) sim.step(*exec);
    const std::vector<Vec3>& x = *t.points->position;
    double worst = 0;  // relative change of any distance
    for (std::size_t i = 0; i < x.size(); ++i) {
        const std::uint32_t k = i % 2;
        const double d0 = (x0[i] - f0[k].center).norm(), d = (x[i] - t.frames->position->at(k).center).norm();
        worst = std::max(worst, std::abs(d - d0) / d0);
        for (std::size_t j = i + 2; j < x.size(); j += 2) {  // points of the same frame
            const double e0 = (x0[i] - x0[j]).norm(), e = (x[i] - x[j]).norm();
            worst = std::max(worst, std::abs(e - e0) / e0);
        }
    }
    // Every position is R(q) p + c from a unit q: only rounding (a few 1e-16) separates the
    // distances, however far the frames turned (here 500 steps of 0.01 s at up to 3 rad/s).
    CHECK(worst < 1e-13);
    CHECK(t.frames->velocity->at(0).angular == Vec3(1, -2, 0.5));  // no torque: the spin is kept
    CHECK(1 - std::abs(t.frames->position->at(1).orientation.dot(f0[1].orientation)) > 1e-3);  // it did turn
}

TEST_CASE("a RigidMapping onto a visual model places its points by the frames, every step", "[sim][rigid][mapping][visual]") {
    // The visual model's points are local coordinates, as SOFA's Demos/chainAll.scn writes its
    // OglModels: "-1 0 0" on a frame at (3, 0, 0) shows at (2, 0, 0) from the start.
    Scene one = build("<Node><MechanicalObject template=\"Rigid3\" position=\"3 0 0  0 0 0 1\"/>"
                      "<Node name=\"Visu\"><OglModel name=\"Visual\" position=\"-1 0 0\"/>"
                      "<RigidMapping input=\"@..\" output=\"@Visual\"/></Node></Node>");
    CHECK(dynamic_cast<VisualModel&>(*one.root().child("Visu")->object("Visual")).position->at(0) == Vec3(2, 0, 0));

    // Two spinning frames; an OglModel with local points split between them. After each step
    // every visual point must be c + R p of its frame's new placement (R from the rotation
    // matrix here, not the quaternion product the mapping uses), and a frame's points keep
    // their mutual distances.
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<Vec3> local;
    std::string pts, idx;
    for (int i = 0; i < 10; ++i) {
        local.emplace_back(u(rng), u(rng), u(rng));
        pts += std::to_string(local.back().x()) + " " + std::to_string(local.back().y()) + " " +
               std::to_string(local.back().z()) + "  ";
        idx += std::to_string(i % 2) + " ";
    }
    Scene scene = build(
        "<Node gravity=\"0 -9.81 0\"><EulerExplicitSolver/><Node name=\"body\">"
        "<MechanicalObject name=\"frames\" template=\"Rigid3\" position=\"1 2 3  0.2 -0.3 0.1 0.9273618  "
        "-1 0 0.5  0 0.6 0 0.8\" velocity=\"0.1 0.2 0.3  1 -2 0.5  0 0 0  0 0 3\"/>"
        "<UniformMass vertexMass=\"1 1 [1 0 0,0 2 0,0 0 3]\"/>"
        "<Node name=\"Visu\"><OglModel name=\"Visual\" position=\"" + pts + "\"/>"
        "<RigidMapping input=\"@..\" output=\"@Visual\" rigidIndexPerPoint=\"" + idx + "\"/></Node></Node></Node>");
    Node* body = scene.root().child("body");
    auto& frames = dynamic_cast<MechanicalObject<Rigid3Types>&>(*body->object("frames"));
    auto& visual = dynamic_cast<VisualModel&>(*body->child("Visu")->object("Visual"));
    // The points as parsed (to_string's 6 decimals), the mapping's local coordinates.
    const std::vector<Vec3> p = *visual.position;
    for (std::size_t i = 0; i < p.size(); ++i) {
        const RigidCoord& c = frames.position->at(i % 2);
        local[i] = c.orientation.conjugate() * (p[i] - c.center);
    }
    Simulation sim(scene);
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    double worst = 0, worst_distance = 0;
    for (int step = 0; step < 200; ++step) {
        sim.step(*exec);
        const std::vector<Vec3>& x = *visual.position;
        REQUIRE(x.size() == local.size());
        for (std::size_t i = 0; i < x.size(); ++i) {
            const RigidCoord& c = frames.position->at(i % 2);
            worst = std::max(worst, (x[i] - (c.center + c.orientation.toRotationMatrix() * local[i])).norm());
            for (std::size_t j = i + 2; j < x.size(); j += 2)
                worst_distance =
                    std::max(worst_distance, std::abs((x[i] - x[j]).norm() - (local[i] - local[j]).norm()));
        }
    }
    CHECK(worst < 1e-12);
    CHECK(worst_distance < 1e-12);
    CHECK(frames.position->at(0).center.y() < 2 - 1);  // it fell (0.5 g t^2 = 19.6 over 2 s)

    // Errors: an output that names no visual model, and a mapping declared before its node's state.
    const io::SceneError e = error_of([] {
        (void)build("<Node><MechanicalObject template=\"Rigid3\" position=\"0 0 0  0 0 0 1\"/><Node name=\"Visu\">\n"
                    "<OglModel name=\"Visual\" position=\"0 0 0\"/>\n<RigidMapping name=\"m\" output=\"@Nothing\"/></Node></Node>");
    });
    CHECK(e.where().line == 3);
    CHECK(e.element() == "<RigidMapping name=\"m\">");
    CHECK_THAT(e.message(), Catch::Contains("@Nothing"));
}

TEST_CASE("applyJT gives the force and torque of a brute-force sum", "[sim][rigid][mapping]") {
    for (const std::size_t block : {std::size_t{4}, std::size_t{256}}) {  // per-block partial sums, and one task
        INFO("block size " << block);
        TwoFrames t(37);
        std::mt19937 rng(11);
        std::uniform_real_distribution<double> u(-2, 2);
        std::vector<Vec3>& f = t.points->deriv(vec::force);
        for (Vec3& v : f) v = Vec3(u(rng), u(rng), u(rng));
        const RigidDeriv before{Vec3(0.5, 0, 0), Vec3(0, 0.25, 0)};  // applyJT adds to what is there
        for (RigidDeriv& d : t.frames->deriv(vec::force)) d = before;
        run_alone([&](StepBuilder& sb) { t.map->emit_apply_jt(sb, vec::force); }, block);
        for (std::uint32_t k = 0; k < 2; ++k) {
            const RigidCoord& c = t.frames->position->at(k);
            Vec3 force = before.linear, torque = before.angular;
            for (std::size_t i = k; i < f.size(); i += 2) {
                const Vec3 arm = t.points->position->at(i) - c.center;  // the mapped point's lever
                force += f[i];
                torque += arm.cross(f[i]);
            }
            const RigidDeriv& got = t.frames->deriv(vec::force)[k];
            CHECK((got.linear - force).norm() < 1e-12);
            CHECK((got.angular - torque).norm() < 1e-12);
        }
    }
}

TEST_CASE("applyJ is the derivative of the mapping and the adjoint of applyJT", "[sim][rigid][mapping]") {
    TwoFrames t(37);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-1, 1);
    const auto random_deriv = [&] { return RigidDeriv{Vec3(u(rng), u(rng), u(rng)), Vec3(u(rng), u(rng), u(rng))}; };
    std::vector<RigidDeriv>& dx = t.frames->deriv(vec::dx);
    for (RigidDeriv& d : dx) d = random_deriv();
    std::vector<Vec3>& f = t.points->deriv(vec::df);
    for (Vec3& v : f) v = Vec3(u(rng), u(rng), u(rng));
    for (RigidDeriv& d : t.frames->deriv(vec::df)) d = RigidDeriv{};
    run_alone(
        [&](StepBuilder& sb) {
            t.map->emit_apply_j(sb, vec::dx);
            t.map->emit_apply_jt(sb, vec::df);
        },
        8);
    const std::vector<Vec3>& jdx = t.points->deriv(vec::dx);
    SECTION("dot(J dx, f) == dot(dx, J^T f)") {
        double lhs = 0, rhs = 0;
        for (std::size_t i = 0; i < f.size(); ++i) lhs += jdx[i].dot(f[i]);
        for (std::size_t k = 0; k < 2; ++k) rhs += dot(dx[k], t.frames->deriv(vec::df)[k]);
        CHECK(std::abs(lhs - rhs) <= 1e-12 * std::abs(lhs));
    }
    SECTION("J dx is the central difference of x(q + e dx) under the rigid update rule") {
        const double e = 1e-6;
        for (std::size_t i = 0; i < f.size(); ++i) {
            const std::uint32_t k = i % 2;
            RigidCoord plus = t.frames->position->at(k), minus = plus;
            plus += e * dx[k];
            minus += -e * dx[k];
            const Vec3 p = t.map->local_points()[i];
            const Vec3 fd = ((plus.center + plus.orientation * p) - (minus.center + minus.orientation * p)) / (2 * e);
            CHECK((fd - jdx[i]).norm() < 1e-8);  // O(e^2) plus rounding / e
        }
    }
}

TEST_CASE("a fixed frame stays put under a torque; a free one turns", "[sim][rigid][mapping]") {
    // An interaction spring pulls a mapped point off the frame's centre sideways: a torque.
    const auto run = [](bool fixed) {
        Scene scene = build(std::string("<Node dt=\"0.01\" gravity=\"0 0 0\"><EulerExplicitSolver/>"
                                        "<Node name=\"a\"><MechanicalObject name=\"pin\" position=\"1 1 0\"/><UniformMass totalMass=\"1\"/>"
                                        "<FixedConstraint indices=\"0\"/></Node>"
                                        "<Node name=\"b\"><MechanicalObject name=\"f\" template=\"Rigid3\"/><UniformMass totalMass=\"1\"/>") +
                            (fixed ? "<FixedConstraint indices=\"0\"/>" : "") +
                            "<Node name=\"m\"><MechanicalObject name=\"p\" position=\"1 0 0\"/><RigidMapping/></Node></Node>"
                            "<SpringForceField object1=\"@a/pin\" object2=\"@b/m/p\" indices1=\"0\" indices2=\"0\" "
                            "stiffness=\"50\" damping=\"0\" lengths=\"0.5\"/></Node>");
        Simulation sim(scene);
        auto exec = executor();
        for (int i = 0; i < 30; ++i) sim.step(*exec);
        const auto& f = dynamic_cast<MechanicalObject<Rigid3Types>&>(*scene.root().child("b")->object("f"));
        return std::pair{f.position->at(0), f.velocity->at(0)};
    };
    const auto [xf, vf] = run(true);
    CHECK(xf == RigidCoord{});
    CHECK(vf == RigidDeriv{});
    const auto [x, v] = run(false);
    CHECK(v.angular.z() > 0.01);  // pulled up at +x: turns counter-clockwise about z
    CHECK(v.linear.y() > 0.01);
}

TEST_CASE("RigidMapping errors name the file, the line and the mapping", "[sim][rigid][mapping]") {
    SECTION("a parent that is not Rigid3d") {
        const io::SceneError e = error_of([] {
            (void)build("<Node>\n<MechanicalObject name=\"pts\" position=\"0 0 0\"/>\n<Node name=\"c\">\n"
                        "<MechanicalObject position=\"1 0 0\"/>\n<RigidMapping name=\"map\"/>\n</Node></Node>");
        });
        CHECK(e.where().file == "t.scn");
        CHECK(e.where().line == 5);
        CHECK(e.element() == "<RigidMapping name=\"map\">");
        CHECK(e.message().find("names <MechanicalObject name=\"pts\"> of template Vec3d") != std::string::npos);
        CHECK(e.message().find("must be a Rigid3d state") != std::string::npos);
    }
    SECTION("a template other than Rigid3,Vec3") {
        const io::SceneError e = error_of([] {
            (void)build("<Node>\n<MechanicalObject template=\"Rigid3\"/>\n<Node name=\"c\"><MechanicalObject/>\n"
                        "<RigidMapping name=\"map\" template=\"Vec3,Vec3\"/>\n</Node></Node>");
        });
        CHECK(e.where().line == 4);
        CHECK(e.element() == "<RigidMapping name=\"map\">");
    }
    SECTION("a frame index past the input's frames") {
        const io::SceneError e = error_of([] {
            (void)build("<Node><MechanicalObject template=\"Rigid3\"/><Node name=\"c\"><MechanicalObject position=\"1 0 0\"/>"
                        "<RigidMapping name=\"map\" index=\"1\"/></Node></Node>");
        });
        CHECK(e.message().find("field 'index': 1 is not a frame of the 1-frame input") != std::string::npos);
    }
}
