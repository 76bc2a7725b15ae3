// The collision pipeline: the proximity tests against an independent construction, the
// narrow phase's tasks against a brute-force loop, a sphere at rest on a triangle floor against
// the equilibrium of the penalty law, determinism over executors and strategies, bad input,
// and SOFA's collision tutorials.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "settee/runtime/graph.hpp"
#include "settee/runtime/strategy.hpp"
#include "settee/scheduler/scheduler.hpp"
#include "settee/sim/collision/collision_model.hpp"
#include "settee/sim/collision/collision_pipeline.hpp"
#include "settee/sim/collision/proximity.hpp"
#include "settee/sim/components.hpp"
#include "settee/sim/core/node.hpp"
#include "settee/sim/io/scene_builder.hpp"
#include "settee/sim/io/scene_file.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/mechanical_actions.hpp"
#include "settee/sim/simulation/simulation.hpp"
#include "settee/sim/simulation/state_recorder.hpp"
#include "sim_test_data.hpp"
#include "sim_test_support.hpp"

using namespace settee;
using namespace settee::sim;
using settee::sim::test::executor;
using settee::sim::test::build;
using settee::sim::test::error_of;
using settee::sim::test::kAsanBuild;
using settee::sim::test::kSlowBuild;
using settee::sim::test::head_on_spheres_scene;
using settee::sim::test::penalty_pipeline;
using settee::sim::test::points_text;

namespace {

// AddressSanitizer (clang's, -O1) runs chainAll about 16x slower than the release build: 30
// steps of its reference test took 85 s on a quiet machine, against 17 s for 100 steps in the
// release build beside another job, and the tests' timeout is 120 s. There the reference test
// follows SOFA for 8 steps (contacts from step 1) and the determinism test is left out
// (kAsanBuild).

MechanicalObject<Vec3Types>& state_at(Scene& s, const std::string& node) {
    return *s.root().child(node)->find<MechanicalObject<Vec3Types>>();
}

/// The closest point of the plane of triangle (a, b, c) to p, and its barycentric weights from
/// signed areas: a construction independent of the normal equations proximity() solves.
struct PlaneFoot {
    Vec3 q;
    std::array<double, 3> w;
};
PlaneFoot plane_foot(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& p) {
    const Vec3 n = (b - a).cross(c - a).normalized();
    const Vec3 q = p - (p - a).dot(n) * n;
    const double area = (b - a).cross(c - a).dot(n);
    return {q, {(b - q).cross(c - q).dot(n) / area, (c - q).cross(a - q).dot(n) / area, (a - q).cross(b - q).dot(n) / area}};
}

}  // namespace

TEST_CASE("point-triangle proximity agrees with the plane-foot construction", "[sim][collision]") {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    int inside = 0, outside = 0;
    for (int trial = 0; trial < 2000; ++trial) {
        const std::vector<Vec3> tri{Vec3(u(rng), u(rng), u(rng)), Vec3(u(rng), u(rng), u(rng)), Vec3(u(rng), u(rng), u(rng))};
        const std::vector<Vec3> pt{Vec3(u(rng), u(rng), u(rng))};
        const PlaneFoot ref = plane_foot(tri[0], tri[1], tri[2], pt[0]);
        const double dist = (pt[0] - ref.q).norm();
        const double alarm = 0.8;
        CollisionElement t;
        t.v = {0, 1, 2};
        t.count = 3;
        CollisionElement p;
        std::vector<Contact> out;
        const bool found = proximity(ElementKind::triangle, t, tri, ElementKind::point, p, pt, alarm, out);
        const double wmin = std::min({ref.w[0], ref.w[1], ref.w[2]});
        // Away from the borders of the decision (a margin far above rounding), the two agree.
        if (std::abs(wmin - 1e-6) < 1e-9 || std::abs(dist - alarm) < 1e-9) continue;
        const bool expected = wmin > 1e-6 && dist < alarm;
        INFO("trial " << trial);
        REQUIRE(found == expected);
        if (!found) {
            ++outside;
            continue;
        }
        ++inside;
        const Contact& c = out.front();
        CHECK(c.distance == Approx(dist).epsilon(1e-9));
        for (int k = 0; k < 3; ++k) CHECK(c.end1.weight[k] == Approx(ref.w[k]).margin(1e-9));
        // The normal goes from the triangle's point to the point.
        CHECK((c.normal - (pt[0] - ref.q) / dist).norm() < 1e-9);
        CHECK((c.end1.at(tri) - ref.q).norm() < 1e-9);
    }
    CHECK(inside > 100);
    CHECK(outside > 100);
}

TEST_CASE("line-line and line-point proximity find the closest points", "[sim][collision]") {
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-1, 1);
    CollisionElement l1, l2, p;
    l1.v = {0, 1, 0};
    l1.count = 2;
    l2 = l1;
    int lines = 0, points = 0;
    for (int trial = 0; trial < 500; ++trial) {
        const std::vector<Vec3> a{Vec3(u(rng), u(rng), u(rng)), Vec3(u(rng), u(rng), u(rng))};
        const std::vector<Vec3> b{Vec3(u(rng), u(rng), u(rng)), Vec3(u(rng), u(rng), u(rng))};
        // The closest points of two segments, by sampling both on a 200 x 200 grid.
        double sampled = 1e9;
        for (int i = 0; i <= 200; ++i)
            for (int j = 0; j <= 200; ++j)
                sampled = std::min(sampled, ((a[0] + (a[1] - a[0]) * (i / 200.0)) - (b[0] + (b[1] - b[0]) * (j / 200.0))).norm());
        std::vector<Contact> out;
        if (proximity(ElementKind::line, l1, a, ElementKind::line, l2, b, 4.0, out)) {
            ++lines;
            const Contact& c = out.front();
            const Vec3 pq = c.end2.at(b) - c.end1.at(a);
            CHECK(std::abs(pq.dot(a[1] - a[0])) < 1e-9);  // the segment between them is normal to both
            CHECK(std::abs(pq.dot(b[1] - b[0])) < 1e-9);
            CHECK(c.distance <= sampled + 1e-12);
            CHECK(c.distance >= sampled - 0.02);  // the sampling's resolution
            CHECK((c.normal - pq / pq.norm()).norm() < 1e-9);
        }
        // Line-point: the closest point of the segment, ends included.
        const std::vector<Vec3> q{b[0]};
        out.clear();
        REQUIRE(proximity(ElementKind::line, l1, a, ElementKind::point, p, q, 4.0, out));
        ++points;
        double best = 1e9;
        for (int i = 0; i <= 2000; ++i) best = std::min(best, ((a[0] + (a[1] - a[0]) * (i / 2000.0)) - q[0]).norm());
        CHECK(out.front().distance <= best + 1e-12);
        CHECK(out.front().distance >= best - 1e-3);
    }
    CHECK(lines > 50);  // segments whose closest points are inside both
    CHECK(points == 500);
}

TEST_CASE("the narrow phase's tasks find the contacts of a brute-force loop, in its order", "[sim][collision]") {
    // A rough 6x6 grid of triangles and 60 points scattered above and below it (alarm 0.3, so
    // that some points are near two triangles); blocks of 8
    // triangles, so the pair's narrow phase is 9 tasks.
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<Vec3> grid;
    std::ostringstream tris;
    for (int j = 0; j <= 6; ++j)
        for (int i = 0; i <= 6; ++i) grid.emplace_back(i * 0.5, 0.5 * (u(rng) - 0.5), j * 0.5);
    for (int j = 0; j < 6; ++j)
        for (int i = 0; i < 6; ++i) {
            const int a = j * 7 + i, b = a + 1, c = a + 8, d = a + 7;
            tris << a << ' ' << b << ' ' << c << ' ' << a << ' ' << c << ' ' << d << ' ';
        }
    std::vector<Vec3> pts;
    for (int k = 0; k < 60; ++k) pts.emplace_back(3 * u(rng), 0.6 * (u(rng) - 0.5), 3 * u(rng));
    Scene scene = build("<Node name=\"root\" gravity=\"0 0 0\">" + penalty_pipeline(0.3, 0.05) +
                        "<Node name=\"floor\"><MechanicalObject position=\"" + points_text(grid) +
                        "\"/><MeshTopology triangles=\"" + tris.str() +
                        "\"/><TriangleCollisionModel simulated=\"0\" moving=\"0\"/></Node>"
                        "<Node name=\"cloud\"><MechanicalObject position=\"" + points_text(pts) +
                        "\"/><PointCollisionModel/></Node></Node>");
    auto* pipe = scene.root().find<CollisionPipeline>();
    runtime::Graph g("detection");
    StepBuilder sb(g, 8);
    pipe->emit_detection(sb);
    runtime::CompiledGraph c = g.compile();
    sb.bind(c);
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    StepParams params;
    runtime::RunOptions o;
    o.params = params;
    c.run(*exec, o);
    REQUIRE(pipe->pairs().size() == 1);
    const ModelPair& p = *pipe->pairs().front();
    CHECK(p.blocks.size() == 9);

    // The brute-force reference: every triangle against every point, triangle-major.
    const auto& tri = p.first->elements();
    std::vector<Contact> ref;
    for (std::uint32_t i = 0; i < tri.size(); ++i)
        for (std::uint32_t j = 0; j < pts.size(); ++j) {
            CollisionElement e;
            e.v[0] = j;
            if (proximity(ElementKind::triangle, tri[i], grid, ElementKind::point, e, pts, 0.3, ref)) {
                ref.back().element1 = i;
                ref.back().element2 = j;
            }
        }
    std::vector<Contact> got;
    for (const ContactBlock& b : p.blocks) got.insert(got.end(), b.contacts.begin(), b.contacts.end());
    REQUIRE(ref.size() > 5);
    REQUIRE(got.size() == ref.size());
    for (std::size_t k = 0; k < ref.size(); ++k) {
        INFO("contact " << k);
        CHECK(got[k].element1 == ref[k].element1);
        CHECK(got[k].element2 == ref[k].element2);
        CHECK(got[k].distance == ref[k].distance);
    }
    // The response keeps, per point (the id of a triangle-point contact), its closest contact,
    // the first of equals, in detection order.
    std::vector<Contact> closest;
    for (std::size_t k = 0; k < ref.size(); ++k) {
        bool best = true;
        for (std::size_t j = 0; j < ref.size() && best; ++j)
            if (ref[j].element2 == ref[k].element2 &&
                (ref[j].distance < ref[k].distance || (ref[j].distance == ref[k].distance && j < k)))
                best = false;
        if (best) closest.push_back(ref[k]);
    }
    const std::vector<Contact>& kept = p.response_contacts();
    REQUIRE(closest.size() < ref.size());  // some points are near two triangles
    REQUIRE(kept.size() == closest.size());
    for (std::size_t k = 0; k < kept.size(); ++k) {
        CHECK(kept[k].element1 == closest[k].element1);
        CHECK(kept[k].element2 == closest[k].element2);
    }
}

TEST_CASE("a sphere on a triangle floor rests at the penetration of the penalty law", "[sim][collision]") {
    // Penalty law (penalty_contact_force_field.hpp): d = contactDistance of the intersection +
    // the models' (0 here) + the radius, ks = k_ball k_floor / d, and the floor pushes the centre
    // up by ks (d - h) for a centre at height h < d. At rest that balances the weight m g:
    //   h = d - m g / ks = d - m g d / (k_ball k_floor).
    // With d = 0.1 + 0.3 = 0.4, ks = 200 * 50 / 0.4 = 25000, m g = 0.5 * 10 = 5: h = 0.3998.
    const double r = 0.3, cd = 0.1, kb = 200, kf = 50, m = 0.5, g = 10;
    Scene scene = build("<Node name=\"root\" dt=\"0.01\" gravity=\"0 -10 0\">" + penalty_pipeline(0.5, cd) +
                        "<Node name=\"ball\"><EulerImplicitSolver rayleighMass=\"1\" rayleighStiffness=\"0.1\"/>"
                        "<CGLinearSolver iterations=\"25\" tolerance=\"1e-12\" threshold=\"1e-30\"/>"
                        "<MechanicalObject position=\"0.2 0.45 0.3\"/><UniformMass totalMass=\"0.5\"/>"
                        "<SphereCollisionModel radius=\"0.3\" contactStiffness=\"200\"/></Node>"
                        "<Node name=\"floor\"><MechanicalObject position=\"-2 0 -2  2 0 -2  2 0 2  -2 0 2\"/>"
                        "<MeshTopology triangles=\"0 2 1  0 3 2\"/>"
                        "<TriangleCollisionModel moving=\"0\" simulated=\"0\" contactStiffness=\"50\"/></Node></Node>");
    Simulation sim(scene);
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    double lowest = 1e9;
    for (int i = 0; i < 400; ++i) {
        sim.step(*exec);
        lowest = std::min(lowest, state_at(scene, "ball").position->at(0).y());
    }
    const double d = cd + r, h = d - m * g * d / (kb * kf);
    const Vec3 x = state_at(scene, "ball").position->at(0);
    const Vec3 v = state_at(scene, "ball").velocity->at(0);
    CHECK(x.y() == Approx(h).margin(1e-9));
    CHECK(v.norm() < 1e-9);
    CHECK(std::abs(x.x() - 0.2) < 1e-12);
    CHECK(std::abs(x.z() - 0.3) < 1e-12);
    CHECK(lowest > 0);  // never through the floor
    // The pair touched from the first detection on: one force field, in the ball's node (the
    // floor is not simulated, so the contact is part of the ball's implicit solve), one
    // recompile for the whole run.
    const CollisionPipeline& pipe = *sim.collision();
    REQUIRE(pipe.pairs().size() == 1);
    REQUIRE(pipe.pairs().front()->response);
    CHECK(pipe.pairs().front()->response->node() == scene.root().child("ball"));
    CHECK(pipe.contacts_started() == 1);
    CHECK(pipe.contacts_ended() == 0);
    CHECK(sim.recompiles() == 1);
}

TEST_CASE("two spheres in a head-on collision conserve momentum, touch once and part", "[sim][collision]") {
    // Each sphere has its own solver, so their contact force field sits at the root and is
    // evaluated explicitly before both solves: equal and opposite forces, momentum kept to
    // rounding. Masses 1 and 2, velocities 1 and -0.25 along x: momentum 0.5.
    Scene scene = build(head_on_spheres_scene());
    Simulation sim(scene);
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    const auto momentum = [&] {
        return Vec3(1 * state_at(scene, "a").velocity->at(0) + 2 * state_at(scene, "b").velocity->at(0));
    };
    const Vec3 p0 = momentum();
    bool touched_at_root = false;
    double max_dev = 0;
    for (int i = 0; i < 1500; ++i) {
        sim.step(*exec);
        max_dev = std::max(max_dev, (momentum() - p0).norm());
        const auto& pair = *sim.collision()->pairs().front();
        if (pair.response) touched_at_root = touched_at_root || pair.response->node() == &scene.root();
    }
    CHECK(max_dev < 1e-12);
    CHECK(touched_at_root);
    // They bounced: a moves back (its x velocity is now below b's), and the contact ended.
    CHECK(state_at(scene, "a").velocity->at(0).x() < state_at(scene, "b").velocity->at(0).x());
    CHECK(state_at(scene, "a").velocity->at(0).x() < 0);
    CHECK(sim.collision()->contacts_started() == 1);
    CHECK(sim.collision()->contacts_ended() == 1);
    CHECK(sim.recompiles() == 2);
}

TEST_CASE("detection is a graph of its own, compiled once, that rebuilds leave alone", "[sim][collision]") {
    // The head-on scene above: its step graph is rebuilt when the contact starts and when it
    // ends. Every collision task is in the detection graph and none in the step graph, the
    // detection graph is compiled with the simulation and never again (its tasks keep the costs
    // set on them before the rebuilds), and the step's task count is both graphs'.
    Scene scene = build(head_on_spheres_scene());
    Simulation sim(scene);
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    sim.step(*exec);
    runtime::CompiledGraph& det = sim.detection_graph();
    REQUIRE(det.task_count() > 0);
    const auto collision_tasks = [](const runtime::CompiledGraph& c) {
        std::size_t n = 0;
        for (std::uint32_t t = 0; t < c.task_count(); ++t) n += c.task_category(runtime::TaskId{t}) == "collision" ? 1 : 0;
        return n;
    };
    CHECK(collision_tasks(det) == det.task_count());
    for (std::uint32_t t = 0; t < det.task_count(); ++t) det.set_cost(runtime::TaskId{t}, 7.0 + t);
    const std::size_t detection_tasks = det.task_count();
    for (int i = 0; i < 1500; ++i) {
        sim.step(*exec, runtime::Strategy::static_partition);
        CHECK(collision_tasks(sim.step_graph()) == 0);
        CHECK(sim.tasks_per_step() == sim.step_graph().task_count() + detection_tasks);
    }
    REQUIRE(sim.recompiles() == 2);
    REQUIRE(det.task_count() == detection_tasks);
    for (std::uint32_t t = 0; t < det.task_count(); ++t) CHECK(det.task_cost(runtime::TaskId{t}) == 7.0 + t);

    // A traced step's record covers both runs: every detection task once in the category
    // times, the step graph's tasks in theirs, and one trace naming both graphs.
    sim.set_keep_trace(true);
    sim.set_learn_costs(false);
    runtime::RunOptions traced;
    traced.trace = true;
    traced.stats = true;
    sim.step(*exec, traced);
    std::uint64_t collision = 0, all = 0;
    for (const runtime::CategoryTime& c : sim.last_category_times()) {
        all += c.tasks;
        if (c.category == "collision") collision += c.tasks;
    }
    CHECK(collision == detection_tasks);
    CHECK(all == sim.tasks_per_step());  // no loops or composites in these graphs
    CHECK(sim.last_run_stats().tasks == sim.tasks_per_step());
    CHECK(sim.last_trace().find("\"graph\":\"detection\"") != std::string::npos);
    CHECK(sim.last_trace().find("\"graph\":\"step\"") != std::string::npos);
}

TEST_CASE("a recompile on a contact keeps the costs set on the step graph for unchanged tasks", "[sim][collision]") {
    // The head-on scene of the test above: its step graph is recompiled when the contact
    // starts. Costs set on the step graph before must reach every task whose name and accesses
    // did not change, found here by a brute-force comparison of the two graphs' descriptions.
    const std::string text = head_on_spheres_scene();
    struct Described {
        std::string name;
        std::vector<std::tuple<std::string, std::uint64_t, std::uint64_t, int, int>> accesses;
        double cost = 0;
        bool operator==(const Described& o) const { return name == o.name && accesses == o.accesses; }
    };
    const auto describe = [](const runtime::CompiledGraph& c) {
        std::vector<Described> out;
        for (std::uint32_t t = 0; t < c.task_count(); ++t) {
            Described d{std::string(c.task_name(runtime::TaskId{t})), {}, c.task_cost(runtime::TaskId{t})};
            for (const runtime::AccessRecord& a : c.accesses(runtime::TaskId{t}))
                d.accesses.emplace_back(std::string(c.buffer_name(a.handle.buffer())), a.handle.begin(), a.handle.end(),
                                        static_cast<int>(a.access), static_cast<int>(a.order));
            out.push_back(std::move(d));
        }
        return out;
    };
    Scene scene = build(text);
    Simulation sim(scene);
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    const auto set_costs = [&] {
        runtime::CompiledGraph& c = sim.step_graph();
        for (std::uint32_t t = 0; t < c.task_count(); ++t) c.set_cost(runtime::TaskId{t}, 100.0 + 3 * t);
    };
    set_costs();

    SECTION("a rebuild of an unchanged scene keeps every cost") {
        const std::vector<Described> was = describe(sim.step_graph());
        sim.rebuild();
        const std::vector<Described> now = describe(sim.step_graph());
        REQUIRE(now.size() == was.size());
        for (std::size_t t = 0; t < now.size(); ++t) {
            INFO("task " << t << " " << now[t].name);
            CHECK(now[t] == was[t]);
            CHECK(now[t].cost == was[t].cost);
        }
    }
    SECTION("the contact's recompile keeps the costs of the tasks it did not change") {
        std::vector<Described> was = describe(sim.step_graph());
        for (int i = 0; i < 1500 && sim.recompiles() == 0; ++i) {
            sim.step(*exec, runtime::Strategy::static_partition);
            if (sim.recompiles() == 0) was = describe(sim.step_graph());
        }
        REQUIRE(sim.recompiles() >= 1);
        const std::vector<Described> now = describe(sim.step_graph());
        std::vector<bool> used(was.size(), false);
        std::size_t kept = 0, fresh = 0;
        for (std::size_t t = 0; t < now.size(); ++t) {
            std::size_t p = 0;
            while (p < was.size() && (used[p] || !(was[p] == now[t]))) ++p;
            INFO("task " << t << " " << now[t].name);
            if (p < was.size()) {
                used[p] = true;
                ++kept;
                CHECK(now[t].cost == was[p].cost);
            } else {
                ++fresh;
            }
        }
        CHECK(kept > 0);
        CHECK(fresh > 0);  // the contact's tasks
        // And the bits: carried costs and static lists change plans only.
        Scene other_scene = build(text);
        Simulation other(other_scene);
        for (int i = 0; i < 1500 && other.recompiles() == 0; ++i) other.step(*exec, runtime::Strategy::static_partition);
        REQUIRE(other.steps() == sim.steps());
        for (int i = 0; i < 50; ++i) {
            sim.step(*exec, runtime::Strategy::static_partition);
            other.step(*exec, runtime::Strategy::static_partition);
        }
        CHECK(sim.state_hash() == other.state_hash());
    }
}

namespace {

/// Two spring cubes (sphere models; triangle, line and point models) over a floor, and a third
/// that starts beside them: contacts with the floor (implicit), between the cubes (explicit, at
/// the root) and, for the third, none for a while. Each cube has its own implicit solver.
std::string cubes_scene() {
    const auto cube = [](const std::string& name, const std::string& at, const std::string& models, double k) {
        std::ostringstream o;
        o << "<Node name=\"" << name << "\"><EulerImplicitSolver rayleighStiffness=\"0.1\" rayleighMass=\"0.1\"/>"
          << "<CGLinearSolver iterations=\"25\" tolerance=\"1e-5\" threshold=\"1e-5\"/>"
          << "<MechanicalObject position=\"0 0 0  1 0 0  0 1 0  1 1 0  0 0 1  1 0 1  0 1 1  1 1 1\" translation=\"" << at
          << "\"/><MeshTopology hexas=\"0 4 6 2 1 5 7 3\"/><UniformMass totalMass=\"1\"/>"
          << "<MeshSpringForceField stiffness=\"" << k << "\" damping=\"1\"/>" << models << "</Node>";
        return o.str();
    };
    return "<Node name=\"root\" dt=\"0.01\" gravity=\"0 -9.81 0\">" + penalty_pipeline(0.3, 0.1) +
           cube("A", "0 0.5 0", "<SphereCollisionModel radius=\"0.2\"/>", 100) +
           cube("B", "0.3 1.9 0.2", "<TriangleCollisionModel/><LineCollisionModel/><PointCollisionModel/>", 50) +
           cube("C", "3 2.5 0", "<TriangleCollisionModel/><LineCollisionModel/><PointCollisionModel/>", 50) +
           "<Node name=\"floor\"><MechanicalObject position=\"-5 0 -5  5 0 -5  5 0 5  -5 0 5\"/>"
           "<MeshTopology triangles=\"0 2 1  0 3 2\"/>"
           "<TriangleCollisionModel moving=\"0\" simulated=\"0\"/></Node></Node>";
}

struct CubesRun {
    std::uint64_t hash, started, ended, recompiles;
    std::size_t contacts;
};

CubesRun run_cubes(scheduler::Executor& exec, runtime::Strategy s, int steps) {
    Scene scene = build(cubes_scene());
    Simulation sim(scene);
    for (int i = 0; i < steps; ++i) sim.step(exec, s);
    return {sim.state_hash(), sim.collision()->contacts_started(), sim.collision()->contacts_ended(), sim.recompiles(),
            sim.collision()->contact_count()};
}

}  // namespace

TEST_CASE("contacts give the same bits on every executor, worker count and strategy", "[sim][collision][determinism]") {
    const int steps = kSlowBuild ? 40 : 120;
    const auto serial = executor(scheduler::ExecutorKind::serial, 1);
    const CubesRun ref = run_cubes(*serial, runtime::Strategy::fine, steps);
    // The run has contacts starting (floor, cube on cube) and a structure that changed.
    REQUIRE(ref.started >= 2);
    REQUIRE(ref.recompiles >= 2);
    REQUIRE(ref.contacts > 0);
    std::vector<unsigned> threads{1, 2, 4};
    if (kSlowBuild) threads = {2};
    for (const auto kind : {scheduler::ExecutorKind::work_stealing, scheduler::ExecutorKind::central_queue})
        for (const unsigned t : threads) {
            const auto exec = executor(kind, t);
            for (const auto s : runtime::all_strategies) {
                INFO(scheduler::to_string(kind) << "/" << t << " " << runtime::to_string(s));
                const CubesRun r = run_cubes(*exec, s, steps);
                CHECK(r.hash == ref.hash);
                CHECK(r.started == ref.started);
                CHECK(r.ended == ref.ended);
                CHECK(r.recompiles == ref.recompiles);
                CHECK(r.contacts == ref.contacts);
            }
        }
}

TEST_CASE("cubes dropped on a floor stay above it", "[sim][collision]") {
    Scene scene = build(cubes_scene());
    Simulation sim(scene);
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    double lowest = 1e9;
    for (int i = 0; i < (kSlowBuild ? 100 : 400); ++i) {
        sim.step(*exec);
        for (const char* n : {"A", "B", "C"})
            for (const Vec3& p : *state_at(scene, n).position) lowest = std::min(lowest, p.y());
    }
    // Points rest at about contactDistance (0.1) above the floor, less their weight's
    // penetration; cube A's spheres at 0.1 + 0.2. Nothing goes through (y < 0).
    CHECK(lowest > 0);
    CHECK(sim.collision()->contact_count() > 0);
}

TEST_CASE("collision input errors name the file and line", "[sim][collision][errors]") {
    const std::string ball = "<Node name=\"b\"><MechanicalObject position=\"0 0 0\"/><SphereCollisionModel/></Node>";
    SECTION("an unknown response") {
        const io::SceneError e = error_of([&] {
            (void)build("<Node>\n<CollisionPipeline/><BruteForceBroadPhase/><BVHNarrowPhase/><MinProximityIntersection/>\n"
                        "<CollisionResponse response=\"FrictionContactConstraint\"/>" + ball + "</Node>");
        });
        CHECK(e.where().file == "t.scn");
        CHECK(e.where().line == 3);
        CHECK(e.message().find("FrictionContactConstraint") != std::string::npos);
        CHECK(e.message().find("PenalityContactForceField") != std::string::npos);
    }
    SECTION("a pipeline without an intersection method") {
        const io::SceneError e = error_of([&] {
            (void)build("<Node>\n\n<CollisionPipeline/><BruteForceBroadPhase/><BVHNarrowPhase/><CollisionResponse/>" + ball +
                        "</Node>");
        });
        CHECK(e.where().line == 3);
        CHECK(e.message().find("MinProximityIntersection") != std::string::npos);
    }
    SECTION("a pipeline below the root") {
        const io::SceneError e = error_of([&] { (void)build("<Node><Node name=\"sub\">\n" + penalty_pipeline(1, 0.5) + "</Node>" + ball + "</Node>"); });
        CHECK(e.where().line == 2);
        CHECK(e.message().find("root") != std::string::npos);
    }
    SECTION("a triangle model without a topology") {
        const io::SceneError e = error_of([&] {
            (void)build("<Node>" + penalty_pipeline(1, 0.5) +
                        "<Node name=\"b\">\n\n<MechanicalObject position=\"0 0 0\"/>\n<TriangleCollisionModel/></Node></Node>");
        });
        CHECK(e.where().line == 4);
        CHECK(e.message().find("topology") != std::string::npos);
    }
}

TEST_CASE("SOFA's collision tutorials load and run", "[sim][collision][sofa]") {
    for (const char* rel : {"scenes/Tutorials/Collision/ModelizationSphereBased.scn",
                            "scenes/Tutorials/Collision/ModelizationTriangleBased.scn",
                            "scenes/Tutorials/Collision/MultipleObjectsTwoCubes.scn"}) {
        const auto file = test::sofa_data(rel);
        if (!file) {
            WARN(test::no_data(rel));
            continue;
        }
        INFO(rel);
        const io::DataPath roots = io::DataPath::from_environment();
        Scene scene = io::build_scene(io::read_scene_file(*file, roots), default_factory(), roots);
        Simulation sim(scene);
        auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
        // 2 s of simulated time: the cubes (bottom at y = 0) fall onto the floor (top at
        // y = -1.33) and come to it; check_finite() throws on a NaN.
        const int steps = kSlowBuild ? 50 : 200;
        REQUIRE_NOTHROW([&] {
            for (int i = 0; i < steps; ++i) sim.step(*exec);
        }());
        if (kSlowBuild) continue;
        CHECK(sim.collision()->contacts_started() >= 1);
        double lowest = 1e9;
        for (BaseMechanicalState* s : collect<BaseMechanicalState>(scene.root()))
            if (s->node()->name() != "Floor")
                for (const Vec3& p : *dynamic_cast<MechanicalObject<Vec3Types>&>(*s).position) lowest = std::min(lowest, p.y());
        CHECK(lowest > -1.33 - 0.05);  // on the floor's top face, not through it
    }
}


namespace {

/// SOFA's Demos/chainAll.scn, as shipped or without its Visu nodes (they only draw: OglModels
/// moved by barycentric and rigid mappings).
Scene chain_all(const std::filesystem::path& file, bool with_visuals = false) {
    const io::DataPath roots = io::DataPath::from_environment();
    io::SceneDocument doc = io::read_scene_file(file, roots);
    if (with_visuals) return io::build_scene(doc, default_factory(), roots);
    std::function<void(io::SceneElement&)> strip = [&](io::SceneElement& e) {
        auto& c = e.children;
        c.erase(std::remove_if(c.begin(), c.end(),
                               [](const io::SceneElement& k) { return k.is_node() && k.get("name") == "Visu"; }),
                c.end());
        for (io::SceneElement& k : c) strip(k);
    };
    strip(doc.root);
    return io::build_scene(doc, default_factory(), roots);
}

}  // namespace

TEST_CASE("SOFA's chainAll with its contacts follows SOFA's trajectory step by step", "[sim][collision][sofa-reference]") {
    // The torus chain: 21 objects (FEM, spring, FFD and rigid tori, each with triangle, line and
    // point models on a mapped surface) falling onto each other and onto two fixed tori; real
    // contacts from the first step on. The file as shipped, with its Visu nodes (OglModels on
    // barycentric and rigid mappings). Every solved state, mapped ones included, is compared
    // with SOFA's file of it at every step (6 significant digits, so differences of 1e-4 are
    // the files' rounding).
    const std::string rel = "scenes/Demos/chainAll.scn";
    const auto file = test::sofa_data(rel);
    if (!file) {
        WARN(test::no_data(rel));
        return;
    }
    Scene scene = chain_all(*file, true);
    Simulation sim(scene);
    test::ScratchDir dir;
    StateRecorder rec(scene, dir.path());
    REQUIRE(rec.files().size() == 40);
    auto exec = test::executor();
    const int steps = kSlowBuild ? 3 : kAsanBuild ? 8 : 100;
    for (int i = 0; i < steps; ++i) {
        rec.record(sim.time());
        sim.step(*exec);
    }
    CHECK(sim.collision()->contacts_started() > (kSlowBuild || kAsanBuild ? 5u : 20u));
    CHECK(sim.recompiles() > 1);
    const std::vector<std::filesystem::path> ours = rec.files();
    const auto first_ref = test::sofa_data("references-perstep/Demos/chainAll.scn.reference_0_mObject2_mstate.txt.gz");
    REQUIRE(first_ref);
    const std::filesystem::path refs = first_ref->parent_path();
    for (std::size_t k = 0; k < ours.size(); ++k) {
        const std::string prefix = "chainAll.scn.reference_" + std::to_string(k) + "_";
        std::optional<std::filesystem::path> ref;
        for (const auto& f : std::filesystem::directory_iterator(refs))
            if (f.path().filename().string().rfind(prefix, 0) == 0) ref = f.path();
        REQUIRE(ref);
        INFO(ref->filename().string() << " against " << rec.states()[k]->label());
        io::StateTrajectory r = io::read_state_file(*ref);
        r.frames.resize(static_cast<std::size_t>(steps));
        const io::StateTrajectory g = io::read_state_file(ours[k]);
        const std::size_t vpp = rec.states()[k]->template_name() == Rigid3Types::name ? 7 : 3;
        CHECK(io::regression_error(r, g, vpp) <= 1e-4);  // SOFA's own epsilon for the scene: 1e-2
        CHECK(io::max_position_difference(r, g) <= 3e-4);
    }
}



TEST_CASE("SOFA's chainAll gives the same bits on several executors and strategies", "[sim][collision][determinism]") {
    // Hundreds of contacts over 1380 model pairs, recompiles at most steps: the same state hash
    // (and contacts) as the serial executor's for a few configurations (each run is a fresh
    // scene; 6 steps keep it short).
    const std::string rel = "scenes/Demos/chainAll.scn";
    const auto file = test::sofa_data(rel);
    if (!file) {
        WARN(test::no_data(rel));
        return;
    }
    // The falling-objects and cube scenes cover the sanitizer builds: under AddressSanitizer this
    // test took 76 s of the 120 s timeout, on a quiet machine.
    if (kSlowBuild || kAsanBuild) return;
    const auto run = [&](scheduler::Executor& exec, runtime::Strategy s) {
        Scene scene = chain_all(*file);
        Simulation sim(scene);
        for (int i = 0; i < 6; ++i) sim.step(exec, s);
        return std::pair{sim.state_hash(), sim.collision()->contact_count()};
    };
    const auto serial = executor(scheduler::ExecutorKind::serial, 1);
    const auto ref = run(*serial, runtime::Strategy::fine);
    REQUIRE(ref.second > 20);
    const auto ws4 = executor(scheduler::ExecutorKind::work_stealing, 4);
    const auto cq2 = executor(scheduler::ExecutorKind::central_queue, 2);
    CHECK(run(*ws4, runtime::Strategy::static_partition) == ref);
    CHECK(run(*ws4, runtime::Strategy::fine) == ref);
    CHECK(run(*cq2, runtime::Strategy::coarse) == ref);
    CHECK(run(*cq2, runtime::Strategy::affinity) == ref);
}


TEST_CASE("NewProximity's triangle-triangle test: owned vertices and edges", "[sim][collision]") {
    // Ownership: two triangles sharing the edge 1-2; the first owns all its vertices and edges,
    // the second only its own vertex 3 and its two edges not shared.
    Scene scene = build("<Node>" + penalty_pipeline(0.5, 0.1) +
                        "<Node name=\"s\"><MechanicalObject position=\"0 0 0  1 0 0  0 1 0  1 1 0\"/>"
                        "<MeshTopology triangles=\"0 1 2  2 1 3\"/><TriangleCollisionModel/></Node></Node>");
    const auto& m = *scene.root().child("s")->find<CollisionModel>();
    namespace F = triangle_flag;
    REQUIRE(m.triangle_flags().size() == 2);
    CHECK(m.triangle_flags()[0] == (F::p1 | F::p2 | F::p3 | F::e12 | F::e23 | F::e31));
    CHECK(m.triangle_flags()[1] == (F::p3 | F::e23 | F::e31));  // (2 1 3): owns 3, edges 1-3 and 3-2

    // A triangle whose vertex 0 hangs 0.3 above the inside of a unit triangle: one vertex
    // contact, at that distance, along the plane's normal, with the ids of the test.
    const std::vector<Vec3> low{Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(0, 0, 2)};
    const std::vector<Vec3> high{Vec3(0.5, 0.3, 0.5), Vec3(0.5, 3, 0.5), Vec3(0.6, 3, 0.5)};
    CollisionElement t;
    t.v = {0, 1, 2};
    t.count = 3;
    constexpr std::uint8_t all = F::p1 | F::p2 | F::p3 | F::e12 | F::e23 | F::e31;
    std::vector<Contact> out;
    CHECK(triangle_triangle(t, all, 4, 10, high, t, all, 7, low, 0.5, out) == 1);
    REQUIRE(out.size() == 1);
    CHECK(out[0].distance == Approx(0.3));
    CHECK((out[0].normal - Vec3(0, -1, 0)).norm() < 1e-12);  // from the first (above) to the second
    CHECK(out[0].id == 3 * 4 + 0);
    CHECK((out[0].end2.at(low) - Vec3(0.5, 0, 0.5)).norm() < 1e-12);
    out.clear();
    CHECK(triangle_triangle(t, all, 4, 10, high, t, all, 7, low, 0.25, out) == 0);  // beyond the alarm
    // The same vertex as the second triangle's vertex 0: the second's ids (3 n1 + 12 i2 + 0).
    CHECK(triangle_triangle(t, all, 7, 10, low, t, all, 4, high, 0.5, out) == 1);
    CHECK(out[0].id == 3 * 10 + 12 * 4 + 0);
    CHECK((out[0].normal - Vec3(0, 1, 0)).norm() < 1e-12);
}

TEST_CASE("SOFA's chainHybrid (triangles only, NewProximity) stays near SOFA's state at T = 0.99",
          "[sim][collision][sofa-reference]") {
    // Only SOFA's states at T = 0 and T = 0.99 exist for this scene. Without a triangle-triangle
    // test nothing collides and the FEM torus ends 4.8 away from SOFA's (while SOFA's regression
    // metric, averaged over 200 points, still stays below its epsilon of 1e-2); with it every
    // state is within 0.06 of SOFA's, not yet to its rounding (see sim/README.md).
    const std::string rel = "scenes/Demos/chainHybrid.scn";
    const auto file = test::sofa_data(rel);
    if (!file) {
        WARN(test::no_data(rel));
        return;
    }
    if (kSlowBuild) return;  // 100 steps
    Scene scene = chain_all(*file);
    Simulation sim(scene);
    test::ScratchDir dir;
    StateRecorder rec(scene, dir.path());
    auto exec = test::executor();
    for (int i = 0; i < 100; ++i) {
        if (i == 0 || i == 99) rec.record(sim.time());
        sim.step(*exec);
    }
    CHECK(sim.collision()->contacts_started() >= 2);
    const auto r0 = test::sofa_data("references/Demos/chainHybrid.scn.reference_0_MechanicalObject1_mstate.txt.gz");
    REQUIRE(r0);
    const std::vector<std::filesystem::path> ours = rec.files();
    REQUIRE(ours.size() == 8);
    for (std::size_t k = 0; k < ours.size(); ++k) {
        std::optional<std::filesystem::path> ref;
        for (const auto& f : std::filesystem::directory_iterator(r0->parent_path()))
            if (f.path().filename().string().rfind("chainHybrid.scn.reference_" + std::to_string(k) + "_", 0) == 0) ref = f.path();
        REQUIRE(ref);
        INFO(ref->filename().string() << " against " << rec.states()[k]->label());
        const io::StateTrajectory r = io::read_state_file(*ref), g = io::read_state_file(ours[k]);
        const std::size_t vpp = rec.states()[k]->template_name() == Rigid3Types::name ? 7 : 3;
        CHECK(io::regression_error(r, g, vpp) <= 1e-3);
        CHECK(io::max_position_difference(r, g) <= 0.06);
    }
}
