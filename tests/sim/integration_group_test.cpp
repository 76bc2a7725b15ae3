// Integration groups (simulation.hpp, ContactSolve::integration_groups): objects of different
// implicit solvers that touch are solved as one system for the step. The independent truths:
// the same scene written with one solver above both objects (SOFA's own way of solving them
// together), momentum conservation, the dissipation of backward Euler on a stiff contact that the
// explicit coupling turns into a gain, the transitive merging of a chain, and the same bits on
// every executor and strategy.
#include <catch2/catch.hpp>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "settee/runtime/strategy.hpp"
#include "settee/scheduler/scheduler.hpp"
#include "settee/sim/collision/collision_pipeline.hpp"
#include "settee/sim/core/node.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/mechanical_actions.hpp"
#include "settee/sim/simulation/simulation.hpp"
#include "sim_test_support.hpp"

using namespace settee;
using namespace settee::sim;
using settee::sim::test::build;
using settee::sim::test::executor;
using settee::sim::test::kAsanBuild;
using settee::sim::test::kSlowBuild;

namespace {


const std::string kPipeline =
    "<CollisionPipeline/><BruteForceBroadPhase/><BVHNarrowPhase/>"
    "<MinProximityIntersection alarmDistance=\"0.2\" contactDistance=\"0.1\"/>"
    "<CollisionResponse response=\"PenalityContactForceField\"/>";

std::string solver(double rayleigh = 0) {
    std::ostringstream o;
    o << "<EulerImplicitSolver rayleighStiffness=\"" << rayleigh << "\" rayleighMass=\"" << rayleigh << "\"/>"
      << "<CGLinearSolver iterations=\"200\" tolerance=\"1e-20\" threshold=\"1e-30\"/>";
    return o.str();
}

/// A sphere (one point) of mass m at x moving at v along x, its own solver unless `with_solver`
/// is false.
std::string ball(const std::string& name, double x, double v, double m, double k, bool with_solver = true) {
    std::ostringstream o;
    o << "<Node name=\"" << name << "\">" << (with_solver ? solver() : "") << "<MechanicalObject position=\"" << x
      << " 0 0\" velocity=\"" << v << " 0 0\"/><UniformMass totalMass=\"" << m
      << "\"/><SphereCollisionModel radius=\"0.5\" contactStiffness=\"" << k << "\"/></Node>";
    return o.str();
}

MechanicalObject<Vec3Types>& state_at_path(Scene& scene, const std::string& path) {
    Node* n = &scene.root();
    std::istringstream in(path);
    for (std::string part; std::getline(in, part, '/');) n = n->child(part);
    REQUIRE(n);
    auto* s = n->find<MechanicalObject<Vec3Types>>();
    REQUIRE(s);
    return *s;
}

}  // namespace

TEST_CASE("an integration group follows the same scene solved by one solver above both objects",
          "[sim][collision][groups]") {
    // Two balls, each under its own implicit solver; with groups, their contact makes one system
    // for the step, which is what SOFA solves when one solver sits above both (the contact force
    // field then lives under that solver). Both runs solve the CG to rounding (tolerance 1e-20,
    // 200 iterations on a 6-unknown system), so only the order of accumulation differs.
    // Penalty stiffness k^2 / d = 100 / 1.1 against a reduced mass of 2/3: the contact lasts
    // about 0.27 s, 27 steps.
    const double k = 10;
    Scene grouped = build("<Node name=\"root\" dt=\"0.01\" gravity=\"0 0 0\">" + kPipeline + ball("a", 0, 1, 1, k) +
                          ball("b", 1.15, -0.5, 2, k) + "</Node>");
    Scene one = build("<Node name=\"root\" dt=\"0.01\" gravity=\"0 0 0\">" + kPipeline + "<Node name=\"both\">" +
                      solver() + ball("a", 0, 1, 1, k, false) + ball("b", 1.15, -0.5, 2, k, false) + "</Node></Node>");
    Scene forces = build("<Node name=\"root\" dt=\"0.01\" gravity=\"0 0 0\">" + kPipeline + ball("a", 0, 1, 1, k) +
                         ball("b", 1.15, -0.5, 2, k) + "</Node>");
    Simulation sg(grouped), so(one), sf(forces);
    sg.set_contact_solve(ContactSolve::integration_groups);
    CHECK(sf.contact_solve() == ContactSolve::explicit_forces);  // SOFA's way is the default
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    double max_diff = 0, explicit_diff = 0;
    bool grouped_once = false;
    for (int i = 0; i < 100; ++i) {
        sg.step(*exec);
        so.step(*exec);
        sf.step(*exec);
        grouped_once = grouped_once || sg.integration_groups() == 1;
        CHECK(sf.integration_groups() == 0);
        for (const char* n : {"a", "b"}) {
            const std::string p1 = n, p2 = std::string("both/") + n;
            const Vec3 dx = state_at_path(grouped, p1).position->at(0) - state_at_path(one, p2).position->at(0);
            const Vec3 dv = state_at_path(grouped, p1).velocity->at(0) - state_at_path(one, p2).velocity->at(0);
            max_diff = std::max({max_diff, dx.norm(), dv.norm()});
            const Vec3 ev = state_at_path(forces, p1).velocity->at(0) - state_at_path(one, p2).velocity->at(0);
            explicit_diff = std::max(explicit_diff, ev.norm());
        }
    }
    CHECK(grouped_once);
    CHECK(sg.collision()->contacts_started() >= 1);
    CHECK(max_diff < 1e-10);
    // The explicit coupling is a different scheme: not a vacuous comparison.
    CHECK(explicit_diff > 1e-3);
    // They parted: the group is gone with the contact.
    CHECK(sg.integration_groups() == 0);
}

TEST_CASE("an integration group conserves momentum and dissipates a stiff contact the explicit coupling amplifies",
          "[sim][collision][groups]") {
    // Stiff contact, large step: ks = k^2 / d = 210^2 / 1.1 = 4.0e4, ks dt^2 / m = 4 for each
    // ball of mass 1 (8 for their reduced mass). Solved in one implicit system, backward Euler
    // can only lose energy on the linear penalty spring (and the forces are equal and opposite:
    // momentum stays). Evaluated explicitly at the step's start, the contact force overshoots
    // (explicit stepping of that spring is stable below ks dt^2 / m_reduced = 4): the balls
    // leave faster than they came.
    const double k = 210, dt = 0.01;
    const auto scene_text = [&] {
        std::ostringstream o;
        o << "<Node name=\"root\" dt=\"" << dt << "\" gravity=\"0 0 0\">" << kPipeline << ball("a", 0, 1, 1, k)
          << ball("b", 1.15, -1, 1, k) << "</Node>";
        return o.str();
    };
    const auto run = [&](ContactSolve mode, double& max_dp) {
        Scene scene = build(scene_text());
        Simulation sim(scene);
        sim.set_contact_solve(mode);
        auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
        max_dp = 0;
        for (int i = 0; i < 100; ++i) {
            sim.step(*exec);
            const Vec3 p = state_at_path(scene, "a").velocity->at(0) + state_at_path(scene, "b").velocity->at(0);
            max_dp = std::max(max_dp, p.norm());
        }
        REQUIRE(sim.collision()->contacts_started() >= 1);
        const double va = state_at_path(scene, "a").velocity->at(0).x(), vb = state_at_path(scene, "b").velocity->at(0).x();
        return 0.5 * (va * va + vb * vb);  // kinetic energy after the bounce
    };
    double dp_grouped = 0, dp_explicit = 0;
    const double e0 = 0.5 * (1 + 1);
    const double e_grouped = run(ContactSolve::integration_groups, dp_grouped);
    const double e_explicit = run(ContactSolve::explicit_forces, dp_explicit);
    INFO("kinetic energy before " << e0 << ", after: grouped " << e_grouped << ", explicit " << e_explicit);
    CHECK(dp_grouped < 1e-9);
    CHECK(e_grouped <= e0);
    CHECK(e_explicit > e0);
}

TEST_CASE("touching pairs merge transitively, and the group's bits do not depend on executor or strategy",
          "[sim][collision][groups][determinism]") {
    // Five balls in scene order a, b, c, d, e along x: a-b and c-d touch from the start (two
    // groups of two) and move towards e, in the middle, which both reach at the same time. The
    // pairs in order (b,a), (d,c), (e,b), (e,c) then merge {a, b} with e and that group with
    // {c, d}: two groups of several solvers joined into one of five.
    Scene scene = build("<Node name=\"root\" dt=\"0.005\" gravity=\"0 -1 0\">" + kPipeline + ball("a", 0, 0.5, 1, 500) +
                        ball("b", 1.12, 0.5, 1, 500) + ball("c", 4.6, -0.5, 1, 500) + ball("d", 5.72, -0.5, 1, 500) +
                        ball("e", 2.86, 0, 1, 500) + "</Node>");
    const std::vector<std::string> names{"a", "b", "c", "d", "e"};
    std::vector<std::pair<Vec3, Vec3>> start;
    for (const std::string& n : names) start.emplace_back(state_at_path(scene, n).position->at(0), state_at_path(scene, n).velocity->at(0));
    Simulation sim(scene);
    sim.set_contact_solve(ContactSolve::integration_groups);
    const auto reset = [&] {
        for (std::size_t i = 0; i < names.size(); ++i) {
            state_at_path(scene, names[i]).coord(vec::position)[0] = start[i].first;
            state_at_path(scene, names[i]).deriv(vec::velocity)[0] = start[i].second;
        }
    };
    const int steps = 250;
    bool two_groups = false, one_of_five = false;
    const auto hash_after = [&](scheduler::Executor& exec, runtime::Strategy gs, bool watch) {
        reset();
        for (int i = 0; i < steps; ++i) {
            sim.step(exec, gs);
            if (!watch) continue;
            // Which solvers a group holds follows from the pairs with a force field: with a-b
            // and c-d only, two groups; with e's two pairs too and one group, all five.
            std::size_t with_field = 0;
            for (const auto& p : sim.collision()->pairs()) with_field += p->response ? 1 : 0;
            if (with_field == 2 && sim.integration_groups() == 2) two_groups = true;
            if (with_field == 4 && sim.integration_groups() == 1) one_of_five = true;
        }
        return sim.state_hash();
    };
    const auto serial = executor(scheduler::ExecutorKind::serial, 1);
    const std::uint64_t reference = hash_after(*serial, runtime::Strategy::fine, true);
    CHECK(two_groups);
    CHECK(one_of_five);
    std::vector<unsigned> threads{1, 2, 4};
    if (kSlowBuild) threads = {2};
    if (kAsanBuild) threads = {2, 8};
    for (const auto s : {scheduler::ExecutorKind::work_stealing, scheduler::ExecutorKind::central_queue})
        for (const unsigned t : threads) {
            const auto exec = executor(s, t);
            for (const auto gs : {runtime::Strategy::fine, runtime::Strategy::coarse, runtime::Strategy::static_partition,
                                  runtime::Strategy::affinity}) {
                INFO(scheduler::to_string(s) << "/" << t << " " << runtime::to_string(gs));
                CHECK(hash_after(*exec, gs, false) == reference);
            }
        }
}
