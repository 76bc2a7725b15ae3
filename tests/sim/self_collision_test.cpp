// Self-collision (selfCollision="1", collision_model.hpp): which model pairs exist, the narrow
// phase of a model against itself and of two models of one node against a brute-force double
// loop with adjacency rules written here from the mesh alone, objects that land on another part
// of themselves (and fall through with the flag off), and the same bits for every executor,
// worker count, strategy and broad phase.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "settee/runtime/graph.hpp"
#include "settee/runtime/strategy.hpp"
#include "settee/scheduler/scheduler.hpp"
#include "settee/sim/collision/collision_model.hpp"
#include "settee/sim/collision/collision_pipeline.hpp"
#include "settee/sim/collision/proximity.hpp"
#include "settee/sim/core/node.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/simulation.hpp"
#include "sim_test_support.hpp"

using namespace settee;
using namespace settee::sim;
using settee::sim::test::build;
using settee::sim::test::executor;
using settee::sim::test::kSlowBuild;
using settee::sim::test::points_text;
using settee::sim::test::run_alone;

namespace {

std::string pipeline(const std::string& broad, const std::string& intersection, double alarm, double contact) {
    std::ostringstream o;
    o << "<CollisionPipeline/>" << broad << "<BVHNarrowPhase/><" << intersection << " alarmDistance=\"" << alarm
      << "\" contactDistance=\"" << contact << "\"/><CollisionResponse response=\"PenalityContactForceField\"/>";
    return o.str();
}

std::size_t count_pairs(const std::string& models_a, const std::string& models_b = "") {
    std::string text = "<Node>" + pipeline("<BruteForceBroadPhase/>", "MinProximityIntersection", 0.2, 0.05) +
                       "<Node name=\"a\"><MechanicalObject position=\"0 0 0  1 0 0  0 1 0\"/>"
                       "<MeshTopology triangles=\"0 1 2\"/>" + models_a + "</Node>";
    if (!models_b.empty())
        text += "<Node name=\"b\"><MechanicalObject position=\"0 0 0  1 0 0  0 1 0\"/>"
                "<MeshTopology triangles=\"0 1 2\"/>" + models_b + "</Node>";
    Scene scene = build(text + "</Node>");
    Simulation sim(scene);
    auto exec = executor(scheduler::ExecutorKind::serial, 1);
    sim.step(*exec);
    return sim.collision()->pairs().size();
}

}  // namespace

TEST_CASE("selfCollision decides the pairs of a model with itself and with its node's models", "[sim][collision][self]") {
    // SOFA: a model with itself when simulated and flagged; two models of one node when both are
    // flagged (each is asked with its own flag), groups aside; other nodes by the group rule.
    CHECK(count_pairs("<PointCollisionModel/>") == 0);
    CHECK(count_pairs("<PointCollisionModel selfCollision=\"1\"/>") == 1);
    CHECK(count_pairs("<PointCollisionModel selfCollision=\"1\" simulated=\"0\"/>") == 0);
    CHECK(count_pairs("<TriangleCollisionModel selfCollision=\"1\"/>") == 0);  // MinProximity has no triangle-triangle
    // Triangle and point models of one node: triangle-point only with both flags.
    CHECK(count_pairs("<TriangleCollisionModel/><PointCollisionModel/>") == 0);
    CHECK(count_pairs("<TriangleCollisionModel selfCollision=\"1\"/><PointCollisionModel/>") == 0);
    CHECK(count_pairs("<TriangleCollisionModel/><PointCollisionModel selfCollision=\"1\"/>") == 1);  // points with themselves
    CHECK(count_pairs("<TriangleCollisionModel selfCollision=\"1\"/><PointCollisionModel selfCollision=\"1\"/>") == 2);
    CHECK(count_pairs("<TriangleCollisionModel selfCollision=\"1\" group=\"3\"/>"
                      "<PointCollisionModel selfCollision=\"1\" group=\"3\"/>") == 2);
    // Another node: the group rule, whatever the flags.
    CHECK(count_pairs("<PointCollisionModel/>", "<PointCollisionModel/>") == 1);
    CHECK(count_pairs("<PointCollisionModel group=\"1\"/>", "<PointCollisionModel group=\"1\"/>") == 0);
    CHECK(count_pairs("<PointCollisionModel selfCollision=\"1\" group=\"1\"/>",
                      "<PointCollisionModel selfCollision=\"1\" group=\"1\"/>") == 2);  // the two self pairs
}

namespace {

/// A sheet folded over on itself (a strip of 9 x 17 points bent around a half circle of radius
/// 0.08, so its two halves are 0.16 apart, shaken by up to 0.01), with triangle, line, point
/// and sphere models in its node, all with selfCollision="1".
struct FoldedSheet {
    std::vector<Vec3> x;
    std::vector<std::array<std::uint32_t, 3>> triangles;
};

/// The point at arc length t of a fold's centre line: `flat` along z, a half circle of radius
/// r up in y, then `flat` back along z at height 2r.
Vec3 fold_point(double t, double r, double flat) {
    if (t <= flat) return Vec3(0, 0, t);
    if (t <= flat + std::numbers::pi * r) {
        const double a = (t - flat) / r;
        return Vec3(0, r - r * std::cos(a), flat + r * std::sin(a));
    }
    return Vec3(0, 2 * r, flat - (t - flat - std::numbers::pi * r));
}

FoldedSheet folded_sheet() {
    FoldedSheet s;
    constexpr int nu = 9, nv = 17;
    const double r = 0.08, flat = 0.8, length = 2 * flat + std::numbers::pi * r;
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> jitter(-0.01, 0.01);
    for (int j = 0; j < nv; ++j) {
        const double t = length * j / (nv - 1);
        const Vec3 c = fold_point(t, r, flat);
        for (int i = 0; i < nu; ++i) s.x.push_back(c + Vec3(i * 0.1, 0, 0) + Vec3(jitter(rng), jitter(rng), jitter(rng)));
    }
    for (int j = 0; j + 1 < nv; ++j)
        for (int i = 0; i + 1 < nu; ++i) {
            const std::uint32_t a = j * nu + i, b = a + 1, c = a + nu + 1, d = a + nu;
            s.triangles.push_back({a, b, c});
            s.triangles.push_back({a, c, d});
        }
    return s;
}

/// The mesh's adjacency, from its triangles alone.
struct Adjacency {
    std::set<std::pair<std::uint32_t, std::uint32_t>> edges;

    explicit Adjacency(const FoldedSheet& s) {
        for (const auto& t : s.triangles)
            for (int k = 0; k < 3; ++k) edges.insert(std::minmax(t[k], t[(k + 1) % 3]));
    }
    [[nodiscard]] bool joined(std::uint32_t a, std::uint32_t b) const { return edges.count(std::minmax(a, b)) > 0; }
    [[nodiscard]] bool common_neighbour(std::uint32_t a, std::uint32_t b, std::size_t n) const {
        for (std::uint32_t c = 0; c < n; ++c)
            if (c != a && c != b && joined(a, c) && joined(b, c)) return true;
        return false;
    }
};

/// The element pairs the narrow phase must test, written from the rule: for a model against
/// itself j < i only; never two elements with a vertex in common; point-point also not joined
/// by an edge nor with a common neighbour; line-line not joined end to end by an edge;
/// line-point not the point at the far end of an edge from one of the line's ends.
bool tested(ElementKind k1, const CollisionElement& a, std::uint32_t i, ElementKind k2, const CollisionElement& b,
            std::uint32_t j, bool self, const Adjacency& adj, std::size_t n) {
    if (self && j >= i) return false;
    for (int x = 0; x < a.count; ++x)
        for (int y = 0; y < b.count; ++y)
            if (a.v[x] == b.v[y]) return false;
    using K = ElementKind;
    if (k1 == K::point && k2 == K::point) return !adj.joined(a.v[0], b.v[0]) && !adj.common_neighbour(a.v[0], b.v[0], n);
    if (k1 == K::line && k2 == K::line)
        return !adj.joined(a.v[0], b.v[0]) && !adj.joined(a.v[0], b.v[1]) && !adj.joined(a.v[1], b.v[0]) &&
               !adj.joined(a.v[1], b.v[1]);
    if (k1 == K::line && k2 == K::point) return !adj.joined(a.v[0], b.v[0]) && !adj.joined(a.v[1], b.v[0]);
    return true;
}

}  // namespace

TEST_CASE("the self-collision narrow phase finds the contacts of the brute-force non-adjacent pairs",
          "[sim][collision][self]") {
    const FoldedSheet sheet = folded_sheet();
    std::ostringstream tris;
    for (const auto& t : sheet.triangles) tris << t[0] << ' ' << t[1] << ' ' << t[2] << ' ';
    const double alarm = 0.2, contact = 0.05;
    for (const char* broad : {"<BruteForceBroadPhase/>", "<DirectSAP/>"}) {
        INFO(broad);
        Scene scene = build("<Node name=\"root\" gravity=\"0 0 0\">" +
                            pipeline(broad, "NewProximityIntersection", alarm, contact) +
                            "<Node name=\"sheet\"><MechanicalObject position=\"" + points_text(sheet.x) +
                            "\"/><MeshTopology triangles=\"" + tris.str() +
                            "\"/><TriangleCollisionModel selfCollision=\"1\"/><LineCollisionModel selfCollision=\"1\"/>"
                            "<PointCollisionModel selfCollision=\"1\"/>"
                            "<SphereCollisionModel radius=\"0.02\" selfCollision=\"1\"/></Node></Node>");
        auto* pipe = scene.root().find<CollisionPipeline>();
        run_alone([pipe](StepBuilder& sb) { pipe->emit_detection(sb); }, 8);

        // Self pairs of the four models; one-node pairs triangle-point, triangle-sphere,
        // line-point, line-sphere, sphere-point (NewProximity joins no triangle-line).
        REQUIRE(pipe->pairs().size() == 9);
        const Adjacency adj(sheet);
        const std::size_t n = sheet.x.size();
        std::size_t self_pairs = 0;
        for (std::size_t k = 0; k < pipe->pairs().size(); ++k) {
            const ModelPair& p = *pipe->pairs()[k];
            const bool self = p.first == p.second;
            self_pairs += self ? 1 : 0;
            const ElementKind k1 = p.first->element_kind(), k2 = p.second->element_kind();
            INFO("pair " << k << ": " << p.first->kind_name() << " " << p.second->kind_name());
            const auto e1 = p.first->elements(), e2 = p.second->elements();
            std::vector<Contact> ref;
            std::size_t adjacent_contacts = 0;  // contacts the rule drops: the check has teeth
            for (std::uint32_t i = 0; i < e1.size(); ++i)
                for (std::uint32_t j = 0; j < e2.size(); ++j) {
                    std::vector<Contact>* into = &ref;
                    std::vector<Contact> dropped;
                    if (!tested(k1, e1[i], i, k2, e2[j], j, self, adj, n)) into = &dropped;
                    if (k1 == ElementKind::triangle && k2 == ElementKind::triangle) {
                        triangle_triangle(e1[i], p.first->triangle_flags()[i], i, e1.size(), sheet.x, e2[j],
                                          p.second->triangle_flags()[j], j, sheet.x, alarm, *into);
                    } else if (proximity(k1, e1[i], sheet.x, k2, e2[j], sheet.x, alarm, *into)) {
                        into->back().element1 = i;
                        into->back().element2 = j;
                    }
                    if (self && j >= i) continue;  // the order rule, not adjacency
                    adjacent_contacts += dropped.size();
                }
            CHECK(ref.size() > 5);  // across the fold
            // The mesh rule drops contacts where one can exist between neighbours (a point at a
            // triangle's corner or a line's end is never strictly inside it).
            using K = ElementKind;
            const bool can_touch_neighbours = !(k1 == K::triangle && k2 != K::triangle) && !(k1 == K::line && k2 == K::sphere) &&
                                              !(k1 == K::sphere && k2 == K::sphere);  // spheres: no mesh rule
            if (can_touch_neighbours) CHECK(adjacent_contacts > 0);
            // Brute force's blocks hold the narrow phase's contacts (DirectSAP's are in its
            // sweep's buffers): the same, in the same order.
            if (std::string(broad) == "<BruteForceBroadPhase/>") {
                std::vector<Contact> got;
                for (const ContactBlock& b : p.blocks) got.insert(got.end(), b.contacts.begin(), b.contacts.end());
                REQUIRE(got.size() == ref.size());
                for (std::size_t q = 0; q < ref.size(); ++q) {
                    INFO("contact " << q);
                    CHECK(got[q].element1 == ref[q].element1);
                    CHECK(got[q].element2 == ref[q].element2);
                    CHECK(got[q].distance == ref[q].distance);
                    CHECK(got[q].end1.point == ref[q].end1.point);
                    CHECK(got[q].end2.point == ref[q].end2.point);
                }
            }
            // The response keeps one contact per id (SOFA's: the sphere of sphere-point, the
            // second element of triangle- and line- pairs and of a model against itself), the
            // closest, the first of equals.
            if (!(k1 == K::triangle && k2 == K::triangle))
                for (Contact& q : ref) q.id = k1 == K::sphere && k2 == K::point ? q.element1 : q.element2;
            const auto value = [](const Contact& q) { return q.distance - q.end1.radius - q.end2.radius; };
            std::vector<Contact> closest;
            for (std::size_t a = 0; a < ref.size(); ++a) {
                bool best = true;
                for (std::size_t b = 0; b < ref.size() && best; ++b)
                    if (ref[b].id == ref[a].id && (value(ref[b]) < value(ref[a]) || (value(ref[b]) == value(ref[a]) && b < a)))
                        best = false;
                if (best) closest.push_back(ref[a]);
            }
            const std::vector<Contact>& kept = p.response_contacts();
            REQUIRE(kept.size() == closest.size());
            for (std::size_t q = 0; q < kept.size(); ++q) {
                INFO("kept " << q);
                CHECK(kept[q].element1 == closest[q].element1);
                CHECK(kept[q].element2 == closest[q].element2);
                CHECK(kept[q].id == closest[q].id);
                CHECK(kept[q].distance == closest[q].distance);
            }
        }
        CHECK(self_pairs == 4);
    }
}

namespace {

/// One node, one state: a row of 11 spheres 0.12 apart at y = 0 held by a FixedConstraint,
/// and a chain of 5 spheres joined by springs 0.3 above it, each over every other gap of the
/// row, falling onto it; and a second node whose state has a fixed square of two triangles at
/// y = 0 and 5 free points 0.3 above it, with triangle and point models.
std::string landing_scene(const std::string& broad, bool spheres_self, const std::string& tri_flag,
                          const std::string& point_flag) {
    std::vector<Vec3> row;
    for (int i = 0; i <= 10; ++i) row.emplace_back(0.12 * i, 0, 0);
    for (int i = 0; i < 5; ++i) row.emplace_back(0.06 + 0.24 * i, 0.3, 0);
    std::ostringstream springs;
    for (int i = 11; i < 15; ++i) springs << i << ' ' << i + 1 << " 200 0.5 0.24 ";
    std::vector<Vec3> sheet{Vec3(3, 0, -1), Vec3(5, 0, -1), Vec3(5, 0, 1), Vec3(3, 0, 1)};
    for (int i = 0; i < 5; ++i) sheet.emplace_back(3.3 + 0.35 * i, 0.3 + 0.03 * i, 0.1 * i - 0.25);  // off the diagonal
    const std::string solver = "<EulerImplicitSolver rayleighStiffness=\"0.1\" rayleighMass=\"0.1\"/>"
                               "<CGLinearSolver iterations=\"40\" tolerance=\"1e-10\" threshold=\"1e-12\"/>";
    return "<Node name=\"root\" dt=\"0.01\" gravity=\"0 -10 0\">" +
           pipeline(broad, "MinProximityIntersection", 0.1, 0.04) + "<Node name=\"chain\">" + solver +
           "<MechanicalObject position=\"" + points_text(row) +
           "\"/><UniformMass vertexMass=\"0.01\"/><FixedConstraint indices=\"0 1 2 3 4 5 6 7 8 9 10\"/>"
           "<SpringForceField spring=\"" + springs.str() + "\"/><SphereCollisionModel radius=\"0.03\" contactStiffness=\"100\"" +
           (spheres_self ? " selfCollision=\"1\"" : "") + "/></Node><Node name=\"flap\">" + solver +
           "<MechanicalObject position=\"" + points_text(sheet) +
           "\"/><UniformMass vertexMass=\"0.01\"/><FixedConstraint indices=\"0 1 2 3\"/>"
           "<MeshTopology triangles=\"0 2 1  0 3 2\"/><TriangleCollisionModel contactStiffness=\"100\" " + tri_flag +
           "/><PointCollisionModel contactStiffness=\"100\" " + point_flag + "/></Node></Node>";
}

struct Landing {
    double chain_lowest = 1e9, points_lowest = 1e9;
    std::uint64_t hash = 0, started = 0, ended = 0, recompiles = 0;
    std::size_t contacts = 0;
};

Landing land(const std::string& text, scheduler::Executor& exec, runtime::Strategy s, int steps,
             ContactSolve contacts = ContactSolve::explicit_forces) {
    Scene scene = build(text);
    Simulation sim(scene);
    sim.set_contact_solve(contacts);
    Landing out;
    const auto& chain = *scene.root().child("chain")->find<MechanicalObject<Vec3Types>>();
    const auto& flap = *scene.root().child("flap")->find<MechanicalObject<Vec3Types>>();
    for (int i = 0; i < steps; ++i) {
        sim.step(exec, s);
        for (std::size_t k = 11; k < 16; ++k) out.chain_lowest = std::min(out.chain_lowest, chain.position->at(k).y());
        for (std::size_t k = 4; k < 9; ++k) out.points_lowest = std::min(out.points_lowest, flap.position->at(k).y());
    }
    out.hash = sim.state_hash();
    out.started = sim.collision()->contacts_started();
    out.ended = sim.collision()->contacts_ended();
    out.recompiles = sim.recompiles();
    out.contacts = sim.collision()->contact_count();
    return out;
}

}  // namespace

TEST_CASE("an object landing on another part of itself stays above it only with selfCollision", "[sim][collision][self]") {
    // The chain's spheres rest where the two row spheres below are at the contact distance
    // d = 0.04 + 2 * 0.03 = 0.1 from them: y = sqrt(0.1^2 - 0.06^2) = 0.08, less the weight's
    // penetration (ks = 100 * 100 / 0.1); the flap's points at about 0.04 above its triangles.
    // (Each row sphere meets one chain sphere: the response keeps one contact per id, here the
    // row sphere's, see sim/README.md.)
    const auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    const int steps = 150;
    const Landing on = land(landing_scene("<BruteForceBroadPhase/>", true, "selfCollision=\"1\"", "selfCollision=\"1\""),
                            *exec, runtime::Strategy::fine, steps);
    CHECK(on.chain_lowest > 0.05);
    CHECK(on.chain_lowest < 0.085);
    CHECK(on.points_lowest > 0.005);  // the landing step goes 0.025 into the contact layer
    CHECK(on.points_lowest < 0.045);
    // Off: both fall through the other part of their own object (1.5 s of free fall: 11 m).
    const Landing off = land(landing_scene("<BruteForceBroadPhase/>", false, "", ""), *exec, runtime::Strategy::fine, steps);
    CHECK(off.chain_lowest < -5);
    CHECK(off.points_lowest < -5);
    CHECK(off.contacts == 0);
    // Triangle and point models of one node collide only when both have the flag (the points'
    // flag alone gives points against points, which do not meet here).
    const Landing one = land(landing_scene("<BruteForceBroadPhase/>", true, "", "selfCollision=\"1\""), *exec,
                             runtime::Strategy::fine, steps);
    CHECK(one.points_lowest < -5);
    CHECK(one.chain_lowest > 0.05);
}

TEST_CASE("self-collision gives the same bits on every executor, worker count, strategy and broad phase",
          "[sim][collision][self][determinism]") {
    const int steps = kSlowBuild ? 45 : 80;
    const std::string brute = landing_scene("<BruteForceBroadPhase/>", true, "selfCollision=\"1\"", "selfCollision=\"1\"");
    const std::string sap = landing_scene("<DirectSAP/>", true, "selfCollision=\"1\"", "selfCollision=\"1\"");
    const auto serial = executor(scheduler::ExecutorKind::serial, 1);
    const Landing ref = land(brute, *serial, runtime::Strategy::fine, steps);
    // Contacts began on both objects (at different steps), so the structure changed.
    REQUIRE(ref.started >= 2);
    REQUIRE(ref.recompiles >= 2);
    REQUIRE(ref.contacts > 0);
    std::vector<unsigned> threads{1, 2, 4};
    if (kSlowBuild) threads = {2};
    for (const auto kind : {scheduler::ExecutorKind::work_stealing, scheduler::ExecutorKind::central_queue})
        for (const unsigned t : threads) {
            const auto exec = executor(kind, t);
            for (const auto s : runtime::all_strategies)
                for (const std::string* text : {&brute, &sap}) {
                    INFO(scheduler::to_string(kind) << "/" << t << " " << runtime::to_string(s) << " "
                                                    << (text == &sap ? "DirectSAP" : "BruteForceBroadPhase"));
                    const Landing r = land(*text, *exec, s, steps);
                    CHECK(r.hash == ref.hash);
                    CHECK(r.started == ref.started);
                    CHECK(r.ended == ref.ended);
                    CHECK(r.recompiles == ref.recompiles);
                    CHECK(r.contacts == ref.contacts);
                }
        }
    CHECK(land(sap, *serial, runtime::Strategy::fine, steps).hash == ref.hash);
    // A self pair is under one solver: integration groups leave it in that solve, the same bits.
    const Landing groups = land(brute, *serial, runtime::Strategy::fine, steps, ContactSolve::integration_groups);
    CHECK(groups.hash == ref.hash);
    CHECK(groups.contacts == ref.contacts);
}

namespace {

/// A strip of 5 x 21 points, its first half flat at y = 0 and held, bent around a half circle
/// of radius 0.15 so that its second half starts 0.3 above the first: a cloth folded over,
/// whose free half falls onto its held half. Triangle and point models, springs on every edge.
std::string folding_strip(const std::string& flag) {
    constexpr int nu = 5, nv = 21;
    const double r = 0.15, flat = 0.8, length = 2 * flat + std::numbers::pi * r;
    std::vector<Vec3> x;
    std::ostringstream fixed, tris;
    for (int j = 0; j < nv; ++j) {
        const double t = length * j / (nv - 1);
        const Vec3 c = fold_point(t, r, flat);
        for (int i = 0; i < nu; ++i) {
            if (t <= flat) fixed << j * nu + i << ' ';
            x.push_back(c + Vec3(i * 0.1, 0, 0));
        }
    }
    for (int j = 0; j + 1 < nv; ++j)
        for (int i = 0; i + 1 < nu; ++i) {
            const int a = j * nu + i, b = a + 1, c = a + nu + 1, d = a + nu;
            tris << a << ' ' << b << ' ' << c << ' ' << a << ' ' << c << ' ' << d << ' ';
        }
    return "<Node name=\"root\" dt=\"0.01\" gravity=\"0 -10 0\">" +
           pipeline("<BruteForceBroadPhase/>", "MinProximityIntersection", 0.1, 0.04) +
           "<Node name=\"strip\"><EulerImplicitSolver rayleighStiffness=\"0.1\" rayleighMass=\"0.1\"/>"
           "<CGLinearSolver iterations=\"60\" tolerance=\"1e-10\" threshold=\"1e-12\"/>"
           "<MechanicalObject position=\"" + points_text(x) + "\"/><MeshTopology triangles=\"" + tris.str() +
           "\"/><UniformMass totalMass=\"0.2\"/><FixedConstraint indices=\"" + fixed.str() +
           "\"/><MeshSpringForceField stiffness=\"100\" damping=\"0.5\"/>"
           "<TriangleCollisionModel contactStiffness=\"100\" " + flag + "/><PointCollisionModel contactStiffness=\"100\" " +
           flag + "/></Node></Node>";
}

}  // namespace

TEST_CASE("a folded cloth falls onto its own held half and stays on it only with selfCollision", "[sim][collision][self]") {
    const auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    const auto lowest_free = [&](const std::string& flag, std::size_t& contacts) {
        Scene scene = build(folding_strip(flag));
        Simulation sim(scene);
        const auto& s = *scene.root().child("strip")->find<MechanicalObject<Vec3Types>>();
        double lowest = 1e9;
        for (int i = 0; i < 150; ++i) {
            sim.step(*exec);
            // The free half's flat part (the last 7 rows; the bend is free too but hangs above).
            for (std::size_t k = 14 * 5; k < s.size(); ++k) lowest = std::min(lowest, s.position->at(k).y());
        }
        contacts = sim.collision()->contact_count();
        return lowest;
    };
    std::size_t contacts_on = 0, contacts_off = 0;
    const double on = lowest_free("selfCollision=\"1\"", contacts_on);
    const double off = lowest_free("", contacts_off);
    // On: the free half rests on the held one at about the contact distance (0.04); it may
    // sink into that layer, never through the held half (y = 0).
    CHECK(on > 0.005);
    CHECK(on < 0.05);
    CHECK(contacts_on > 10);
    // Off: it swings down through the held half, hanging from the bend.
    CHECK(off < -0.2);
    CHECK(contacts_off == 0);
}

TEST_CASE("a mesh at rest whose neighbours are closer than the contact distance stays at rest", "[sim][collision][self]") {
    // A flat 6 x 6 grid of triangles 0.05 apart, springs at rest, no gravity, point and triangle
    // models with selfCollision and a contact distance of 0.08: every pair of points closer than
    // that is within two edges of each other, which the mesh rule skips, and no point is strictly
    // inside a triangle of its flat mesh, so nothing moves, to the bit. Without the rule the
    // points would push their neighbours apart.
    std::vector<Vec3> x;
    std::ostringstream tris;
    for (int j = 0; j <= 6; ++j)
        for (int i = 0; i <= 6; ++i) x.emplace_back(0.05 * i, 0, 0.05 * j);
    for (int j = 0; j < 6; ++j)
        for (int i = 0; i < 6; ++i) {
            const int a = j * 7 + i, b = a + 1, c = a + 8, d = a + 7;
            tris << a << ' ' << b << ' ' << c << ' ' << a << ' ' << c << ' ' << d << ' ';
        }
    Scene scene = build("<Node name=\"root\" dt=\"0.01\" gravity=\"0 0 0\">" +
                        pipeline("<BruteForceBroadPhase/>", "MinProximityIntersection", 0.15, 0.08) +
                        "<Node name=\"grid\"><EulerImplicitSolver/><CGLinearSolver iterations=\"25\" tolerance=\"1e-12\" "
                        "threshold=\"1e-20\"/><MechanicalObject position=\"" + points_text(x) +
                        "\"/><MeshTopology triangles=\"" + tris.str() +
                        "\"/><UniformMass totalMass=\"1\"/><MeshSpringForceField stiffness=\"100\"/>"
                        "<TriangleCollisionModel selfCollision=\"1\"/><PointCollisionModel selfCollision=\"1\"/></Node></Node>");
    Simulation sim(scene);
    auto exec = executor(scheduler::ExecutorKind::work_stealing, 2);
    for (int i = 0; i < 20; ++i) sim.step(*exec);
    const auto& s = *scene.root().child("grid")->find<MechanicalObject<Vec3Types>>();
    double moved = 0;
    for (std::size_t k = 0; k < x.size(); ++k) moved = std::max(moved, (s.position->at(k) - x[k]).norm());
    CHECK(moved == 0);
    // Points three edges apart (0.112 and more) are within the alarm distance (0.15), so the self
    // pair has contacts, all farther than the contact distance.
    CHECK(sim.collision()->contact_count() > 0);
}
