// Simulation's detection of a state set from outside between steps (simulation.hpp): the next
// step must start from contacts detected on that state, not on the state the previous step
// ended with. The truth: a ball moved into a floor between two steps is pushed up during the
// next step (its velocity gains on free fall), and one left in the air falls freely.
#include <catch2/catch.hpp>

#include "settee/scheduler/scheduler.hpp"
#include "settee/sim/collision/collision_pipeline.hpp"
#include "settee/sim/core/node.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/simulation.hpp"
#include "sim_test_support.hpp"

using namespace settee;
using namespace settee::sim;
using settee::sim::test::build;
using settee::sim::test::executor;

TEST_CASE("a state moved between steps is detected again before the next step", "[sim][collision][simulation]") {
    const double dt = 0.01, g = 10;
    Scene scene = build(
        "<Node name=\"root\" dt=\"0.01\" gravity=\"0 -10 0\"><CollisionPipeline/><BruteForceBroadPhase/>"
        "<BVHNarrowPhase/><MinProximityIntersection alarmDistance=\"0.5\" contactDistance=\"0.1\"/>"
        "<CollisionResponse response=\"PenalityContactForceField\"/>"
        "<Node name=\"ball\"><EulerImplicitSolver rayleighMass=\"0\" rayleighStiffness=\"0\"/>"
        "<CGLinearSolver iterations=\"25\" tolerance=\"1e-12\" threshold=\"1e-30\"/>"
        "<MechanicalObject position=\"0.2 5 0.3\"/><UniformMass totalMass=\"0.5\"/>"
        "<SphereCollisionModel radius=\"0.3\" contactStiffness=\"200\"/></Node>"
        "<Node name=\"floor\"><MechanicalObject position=\"-2 0 -2  2 0 -2  2 0 2  -2 0 2\"/>"
        "<MeshTopology triangles=\"0 2 1  0 3 2\"/>"
        "<TriangleCollisionModel moving=\"0\" simulated=\"0\" contactStiffness=\"50\"/></Node></Node>");
    Simulation sim(scene);
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    auto& ball = *scene.root().child("ball")->find<MechanicalObject<Vec3Types>>();
    for (int i = 0; i < 3; ++i) sim.step(*exec);
    CHECK(sim.collision()->contacts_started() == 0);
    // Free fall so far: one more step in the air changes v by -g dt (implicit Euler, no forces
    // but gravity).
    double vy = ball.velocity->at(0).y();
    sim.step(*exec);
    CHECK(ball.velocity->at(0).y() == Approx(vy - g * dt).epsilon(1e-12));
    // Moved to 0.25 above the floor (inside contact distance + radius = 0.4), still falling:
    // the step must see the contact and push up.
    ball.position.value()[0] = Vec3(0.2, 0.25, 0.3);
    vy = ball.velocity->at(0).y();
    sim.step(*exec);
    CHECK(sim.collision()->contacts_started() == 1);
    CHECK(ball.velocity->at(0).y() > vy - g * dt + 1);  // the penalty force ks (d - h) = 3750 N on 0.5 kg
}
