// Rigid bodies in whole scenes: the project's rigid pendulum (scenes/rigid_pendulum.scn) keeps
// its energy under symplectic Euler and loses it under implicit Euler, as the integrators
// predict; SOFA's Demos/mixedPendulum.scn runs, and its interaction spring pushes both bodies
// with equal and opposite impulses (and the rigid one with the torque r x F).
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>

#include "settee/scheduler/scheduler.hpp"
#include "settee/sim/components.hpp"
#include "settee/sim/forcefield/spring_force_field.hpp"
#include "settee/sim/io/scene_builder.hpp"
#include "settee/sim/mass/rigid_uniform_mass.hpp"
#include "settee/sim/mass/uniform_mass.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/simulation.hpp"
#include "sim_test_data.hpp"
#include "sim_test_support.hpp"

using namespace settee;
using namespace settee::sim;
using settee::sim::test::executor;

namespace {

std::string pendulum_text() {
    std::ifstream in(std::filesystem::path(test::scenes_dir()) / "rigid_pendulum.scn");
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

Scene build_pendulum(const std::string& text) { return io::build_scene(io::read_scene_string(text, "rigid_pendulum.scn"), default_factory()); }

/// The pendulum's total energy: the body's kinetic (linear and angular) and gravitational
/// energy, and the tie's elastic energy (the pivot is fixed).
struct PendulumEnergy {
    MechanicalObject<Rigid3Types>* frame;
    MechanicalObject<Vec3Types>* anchor;
    MechanicalObject<Vec3Types>* points;
    const RigidUniformMass* mass;
    const SpringForceField* tie;
    Vec3 g;

    explicit PendulumEnergy(Scene& s) : g(s.gravity) {
        Node* body = s.root().child("body");
        frame = dynamic_cast<MechanicalObject<Rigid3Types>*>(body->object("frame"));
        mass = dynamic_cast<const RigidUniformMass*>(body->object("bodyMass"));
        points = dynamic_cast<MechanicalObject<Vec3Types>*>(body->child("marks")->object("points"));
        anchor = dynamic_cast<MechanicalObject<Vec3Types>*>(s.root().child("pivot")->object("anchor"));
        tie = dynamic_cast<const SpringForceField*>(s.root().object("tie"));
    }
    [[nodiscard]] double operator()() const {
        const RigidCoord& c = frame->position->at(0);
        const RigidDeriv& v = frame->velocity->at(0);
        const double m = mass->frame_mass();
        double e = 0.5 * m * v.linear.squaredNorm() + 0.5 * v.angular.dot(mass->angular_mass() * v.angular) - m * g.dot(c.center);
        // The tie's end on the body from the frame itself (R p + c, independent of the mapping).
        const SpringForceField::Spring& s = tie->springs().at(0);
        const Vec3 end = c.center + c.orientation * Vec3(0, 0.25, 0);
        const double stretch = (end - anchor->position->at(s.a)).norm() - s.rest;
        return e + 0.5 * s.ks * stretch * stretch;
    }
};

}  // namespace

TEST_CASE("the rigid pendulum keeps its energy under symplectic Euler", "[sim][rigid][scenes]") {
    Scene scene = build_pendulum(pendulum_text());
    PendulumEnergy energy(scene);
    Simulation sim(scene);
    auto exec = executor();
    const double e0 = energy();
    // Symplectic Euler conserves a modified energy within O(h) of the true one: no drift, a
    // band of width ~ h times the fastest frequency times the energy exchanged. Here h = 1e-3 s,
    // the tie's spring (k = 2000 on m = 2: 32 rad/s) is the fastest motion, and the body swings
    // with a few J of kinetic energy: a band of order 0.1 J. Measured (release build): worst
    // |E - E0| = 0.025 J over 3 s, the first and last seconds' means 1.3e-4 J apart.
    double worst = 0, first_mean = 0, last_mean = 0;
    const int n = 3000;
    for (int i = 0; i < n; ++i) {
        sim.step(*exec);
        const double e = energy();
        worst = std::max(worst, std::abs(e - e0));
        if (i < 1000) first_mean += e / 1000;
        if (i >= n - 1000) last_mean += e / 1000;
    }
    INFO(std::setprecision(6) << "E0 = " << e0 << " J, worst |E - E0| = " << worst << " J, drift of the 1 s means " << last_mean - first_mean);
    CHECK(worst < 0.1);
    CHECK(std::abs(last_mean - first_mean) < 0.005);  // no secular drift
    // It swung: the centre crossed below the pivot to the other side (it starts at x = 0.6).
    CHECK(energy.frame->position->at(0).center.x() < 0.6);
    CHECK(std::abs(energy.frame->position->at(0).orientation.norm() - 1) < 1e-14);
}

TEST_CASE("the rigid pendulum loses energy under implicit Euler, never gains it", "[sim][rigid][scenes][implicit]") {
    std::string text = pendulum_text();
    const std::string explicit_solver = "<EulerExplicitSolver name=\"solver\"/>";
    REQUIRE(text.find(explicit_solver) != std::string::npos);
    text.replace(text.find(explicit_solver), explicit_solver.size(),
                 "<EulerImplicitSolver name=\"solver\"/><CGLinearSolver iterations=\"100\" tolerance=\"1e-12\" threshold=\"1e-20\"/>");
    Scene scene = build_pendulum(text);
    PendulumEnergy energy(scene);
    Simulation sim(scene);
    auto exec = executor();
    const double e0 = energy();
    // Backward Euler dissipates: every step's energy is at most the previous one's, up to the
    // CG's residual (1e-12 relative) and the linearisation of the tie within a step.
    double previous = e0, worst_rise = 0;
    for (int i = 0; i < 3000; ++i) {
        sim.step(*exec);
        const double e = energy();
        worst_rise = std::max(worst_rise, e - previous);
        previous = e;
    }
    INFO("E0 = " << e0 << " J, E(3 s) = " << previous << " J, worst rise in a step " << worst_rise << " J");
    CHECK(previous < e0 - 0.05);
    CHECK(worst_rise < 1e-3);
}

TEST_CASE("SOFA's mixedPendulum runs, and its interaction spring acts on both bodies", "[sim][rigid][sofa]") {
    const char* rel = "scenes/Demos/mixedPendulum.scn";
    const auto file = settee::sim::test::sofa_data(rel);
    if (!file) {
        WARN(settee::sim::test::no_data(rel));
        return;
    }
    const auto load = [&] { return io::build_scene(io::read_scene_file(*file, io::DataPath::from_environment()), default_factory()); };
    const auto rigid_of = [](Scene& s) -> MechanicalObject<Rigid3Types>& {
        return dynamic_cast<MechanicalObject<Rigid3Types>&>(*s.root().child("rigidBody")->object("Dof2"));
    };
    const auto deformable_of = [](Scene& s) -> MechanicalObject<Vec3Types>& {
        return dynamic_cast<MechanicalObject<Vec3Types>&>(*s.root().child("deformableBody")->object("Dof1"));
    };
    auto exec = executor();
    SECTION("100 steps without NaN; the spring holds the rigid body back and pulls it towards the pivot") {
        Scene scene = load();
        Simulation sim(scene);
        for (int i = 0; i < 100; ++i) sim.step(*exec);  // throws on a NaN or an infinity
        const RigidCoord& c = rigid_of(scene).position->at(0);
        // Free fall for 100 steps of symplectic Euler: y = -h^2 g n (n + 1) / 2 = -5.05.
        CHECK(c.center.y() > -5.05 + 1);
        CHECK(c.center.x() < 3 - 1);  // swung towards the fixed point at the origin
        const Vec3 mapped = dynamic_cast<MechanicalObject<Vec3Types>&>(
                                *scene.root().child("rigidBody")->child("rigidParticles")->object("Dof3"))
                                .position->at(0);
        CHECK((mapped - (c.center + c.orientation * Vec3(-1, 0, 0))).norm() < 1e-12);
    }
    SECTION("one step from a stretched spring: equal and opposite impulses, and the torque r x F") {
        Scene scene = load();
        Simulation sim(scene);
        sim.params().gravity = Vec3::Zero();
        auto& rigid = rigid_of(scene);
        auto& deformable = deformable_of(scene);
        rigid.position.value()[0].center = Vec3(3.4, 0.3, 0.2);  // the mapped point moves with it at the step's start
        const Vec3 x1 = deformable.position->at(1);
        const Vec3 arm = rigid.position->at(0).orientation * Vec3(-1, 0, 0);
        const Vec3 x3 = rigid.position->at(0).center + arm;
        const double d = (x3 - x1).norm();
        const Vec3 f_def = 100 * (d - 1) * (x3 - x1) / d;  // on the deformable point: towards the rigid body
        sim.step(*exec);
        const double h = 0.01, m1 = 0.5, m2 = 0.3;
        const RigidDeriv& v2 = rigid.velocity->at(0);
        CHECK((deformable.velocity->at(1) - h * f_def / m1).norm() < 1e-12);
        CHECK((v2.linear + h * f_def / m2).norm() < 1e-12);
        CHECK((m1 * deformable.velocity->at(1) + m2 * v2.linear).norm() < 1e-12);  // momentum balance
        const Vec3 torque = arm.cross(-f_def);
        CHECK((0.03 * v2.angular - h * torque).norm() < 1e-12);  // angular mass 0.3 * 0.1
        CHECK(torque.norm() > 1);
    }
}
