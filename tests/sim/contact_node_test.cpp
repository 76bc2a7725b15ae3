// Contact nodes (collision/contact_mapping.hpp, CollisionPipeline::update_response): the nodes a
// touching pair gets under each model's node and where its force field goes, their removal when
// the pair parts, the contact states' positions against the weighted contact points computed
// here, the mapping's J^T against the transpose of its J on random vectors, the forces reaching a
// model's state against the penalty law evaluated here, and the growth of a contact state's
// capacity against a run that never needs one; and Scene::remove_node, which takes contact nodes
// out again.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>
#include <sstream>
#include <string>
#include <vector>

#include "settee/sim/collision/collision_model.hpp"
#include "settee/sim/collision/collision_pipeline.hpp"
#include "settee/sim/collision/contact_mapping.hpp"
#include "settee/sim/core/node.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/simulation.hpp"
#include "sim_test_support.hpp"

using namespace settee;
using namespace settee::sim;
using settee::sim::test::build;
using settee::sim::test::executor;
using settee::sim::test::head_on_spheres_scene;
using settee::sim::test::penalty_pipeline;
using settee::sim::test::points_text;
using settee::sim::test::run_alone;

namespace {

/// An n x n grid of points over [x0, x0 + size] x [z0, z0 + size] in the plane y, and its
/// triangles.
struct CnGrid {
    std::vector<Vec3> x;
    std::string triangles;
};
CnGrid cn_grid(int n, double x0, double size, double y, double z0) {
    CnGrid g;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) g.x.emplace_back(x0 + size * i / (n - 1), y, z0 + size * j / (n - 1));
    std::ostringstream t;
    for (int i = 0; i + 1 < n; ++i)
        for (int j = 0; j + 1 < n; ++j) {
            const int a = i * n + j, b = a + 1, c = a + n, d = c + 1;
            t << a << ' ' << b << ' ' << d << "  " << a << ' ' << d << ' ' << c << "  ";
        }
    g.triangles = t.str();
    return g;
}

// The plate scene's constants (the penalty law below is evaluated from these, not from the pair).
constexpr double kCnIntersectionContact = 0.05, kCnPlateStiffness = 10, kCnFloorStiffness = 10;

/// A spring plate (3 x 3 points) moving down at `speed` onto a floor of simulated="0" triangles
/// and points, without gravity: it touches, is pushed back and leaves. Its collision models
/// (triangles and points) are on a surface mapped from its state, in the child node "surf".
std::string cn_plate_scene(double speed, const std::string& floor_models = "") {
    // The plate's points off the floor triangles' diagonals (x - z is never 0 or 2/3): a point
    // over an edge gets no triangle contact (proximity.hpp), and the plate would tip through.
    const CnGrid plate = cn_grid(3, 0.1, 0.6, 0.3, 0.15), floor = cn_grid(4, -0.5, 2.0, 0.0, -0.5);
    std::ostringstream v;
    for (std::size_t i = 0; i < plate.x.size(); ++i) v << "0 " << -speed << " 0  ";
    const std::string k = std::to_string(kCnPlateStiffness), kf = std::to_string(kCnFloorStiffness);
    return "<Node name=\"root\" dt=\"0.002\" gravity=\"0 0 0\">" + penalty_pipeline(0.2, kCnIntersectionContact) +
           "<Node name=\"plate\"><EulerImplicitSolver rayleighMass=\"0\" rayleighStiffness=\"0\"/>"
           "<CGLinearSolver iterations=\"100\" tolerance=\"1e-14\" threshold=\"1e-30\"/>"
           "<MechanicalObject position=\"" + points_text(plate.x) + "\" velocity=\"" + v.str() + "\"/>"
           "<MeshTopology triangles=\"" + plate.triangles + "\"/><UniformMass totalMass=\"1\"/>"
           "<MeshSpringForceField stiffness=\"500\"/>"
           "<Node name=\"surf\"><MechanicalObject/><MeshTopology triangles=\"" + plate.triangles + "\"/>"
           "<IdentityMapping/><TriangleCollisionModel contactStiffness=\"" + k + "\"/>"
           "<PointCollisionModel contactStiffness=\"" + k + "\"/></Node></Node>"
           "<Node name=\"floor\"><MechanicalObject position=\"" + points_text(floor.x) + "\"/>"
           "<MeshTopology triangles=\"" + floor.triangles + "\"/>" +
           (floor_models.empty() ? "<TriangleCollisionModel simulated=\"0\" moving=\"0\" contactStiffness=\"" + kf +
                                       "\"/><PointCollisionModel simulated=\"0\" moving=\"0\" contactStiffness=\"" + kf + "\"/>"
                                 : floor_models) +
           "</Node></Node>";
}

MechanicalObject<Vec3Types>& cn_state_of(Node& n) { return *n.find<MechanicalObject<Vec3Types>>(); }

/// The pairs with a response.
std::vector<const ModelPair*> cn_responding(const CollisionPipeline& pipe) {
    std::vector<const ModelPair*> out;
    for (const auto& p : pipe.pairs())
        if (p->response) out.push_back(p.get());
    return out;
}

/// The ContactMapping objects anywhere in the scene.
std::size_t cn_contact_mappings_in(const Scene& scene) {
    std::size_t n = 0;
    for (const Object* o : scene.objects_in_order()) n += dynamic_cast<const ContactMapping*>(o) ? 1 : 0;
    return n;
}

/// Checks pair `p`'s contact nodes: one under each model's node, holding a state and the mapping
/// from the model's state into it.
void cn_check_nodes(const ModelPair& p) {
    for (int side = 0; side < 2; ++side) {
        const CollisionModel& m = side == 0 ? *p.first : *p.second;
        const Node* n = p.contact_node[side];
        REQUIRE(n);
        CHECK(n->parent() == m.node());
        const auto* state = n->find<MechanicalObject<Vec3Types>>();
        const auto* map = n->find<ContactMapping>();
        REQUIRE(state);
        REQUIRE(map);
        CHECK(state == p.contact_state[side]);
        CHECK(&map->input() == &m.state());
        CHECK(&map->output() == state);
        CHECK(is_contact_state(*state));
        CHECK_FALSE(is_contact_state(m.state()));
        CHECK(state->size() == p.capacity);
        CHECK(p.capacity >= p.contact_count());
    }
}

}  // namespace

TEST_CASE("a touching pair has a contact node under each model's node, removed when the pair parts",
          "[sim][collision][contact-node]") {
    SECTION("against a simulated=\"0\" floor: the force field in the simulated model's node") {
        Scene scene = build(cn_plate_scene(1.0));
        Node& surf = *scene.root().child("plate")->child("surf");
        Node& floor = *scene.root().child("floor");
        const std::size_t surf_children = surf.children().size(), floor_children = floor.children().size();
        Simulation sim(scene);
        auto exec = executor();
        bool touched = false, parted = false;
        for (int i = 0; i < 600 && !parted; ++i) {
            sim.step(*exec);
            const std::vector<const ModelPair*> r = cn_responding(*sim.collision());
            if (!r.empty()) {
                touched = true;
                for (const ModelPair* p : r) {
                    cn_check_nodes(*p);
                    // The plate's model is the simulated one of every pair.
                    const CollisionModel& plate_model = *p->first->simulated ? *p->first : *p->second;
                    CHECK(plate_model.node() == &surf);
                    CHECK(p->response->node() == &surf);
                }
                CHECK(surf.children().size() == surf_children + r.size());
                CHECK(floor.children().size() == floor_children + r.size());
                CHECK(cn_contact_mappings_in(scene) == 2 * r.size());
            } else if (touched) {
                parted = true;
            }
        }
        REQUIRE(touched);
        REQUIRE(parted);  // it bounced off beyond the alarm distance
        CHECK(cn_state_of(*scene.root().child("plate")).velocity->at(0).y() > 0);
        CHECK(surf.children().size() == surf_children);
        CHECK(floor.children().size() == floor_children);
        CHECK(cn_contact_mappings_in(scene) == 0);
        CHECK(sim.collision()->contacts_ended() >= 1);
    }
    SECTION("two objects of their own solvers: the force field at their common ancestor") {
        Scene scene = build(head_on_spheres_scene());
        Simulation sim(scene);
        auto exec = executor();
        bool touched = false, parted = false;
        for (int i = 0; i < 1500; ++i) {
            sim.step(*exec);
            const ModelPair& p = *sim.collision()->pairs().front();
            if (p.response) {
                touched = true;
                cn_check_nodes(p);
                CHECK(p.response->node() == &scene.root());
                CHECK(p.capacity == 1);  // a pair of spheres keeps one contact
                CHECK(scene.root().child("a")->children().size() == 1);
                CHECK(scene.root().child("b")->children().size() == 1);
            } else if (touched) {
                parted = true;
            }
        }
        REQUIRE(touched);
        REQUIRE(parted);
        CHECK(scene.root().child("a")->children().empty());
        CHECK(scene.root().child("b")->children().empty());
        CHECK(cn_contact_mappings_in(scene) == 0);
    }
}

TEST_CASE("contact states hold the weighted contact points of their pair; J^T is J's transpose",
          "[sim][collision][contact-node]") {
    Scene scene = build(cn_plate_scene(1.0));
    Simulation sim(scene);
    auto exec = executor();
    // Steps in contact without a rebuild: the contacts a step's mappings used are those the
    // detection before it left (saved here), and its solve's last propagation (the plate) or the
    // step's first (the floor, outside every solve) put them in the contact states.
    int checked = 0;
    for (int i = 0; i < 400 && checked < 10; ++i) {
        std::vector<std::vector<Contact>> before;
        for (const auto& p : sim.collision()->pairs()) before.push_back(p->response_contacts());
        const std::uint64_t recompiles = sim.recompiles();
        const bool had = !cn_responding(*sim.collision()).empty();
        sim.step(*exec);
        if (!had || sim.recompiles() != recompiles) continue;
        for (std::size_t k = 0; k < sim.collision()->pairs().size(); ++k) {
            const ModelPair& p = *sim.collision()->pairs()[k];
            if (!p.response) continue;
            for (int side = 0; side < 2; ++side) {
                const CollisionModel& m = side == 0 ? *p.first : *p.second;
                const std::vector<Vec3>& x = *m.state().position;
                const std::vector<Vec3>& v = *m.state().velocity;
                const MechanicalObject<Vec3Types>& c = *p.contact_state[side];
                REQUIRE(c.size() == p.capacity);
                for (std::size_t j = 0; j < c.size(); ++j) {
                    Vec3 px = Vec3::Zero(), pv = Vec3::Zero();
                    if (j < before[k].size()) {
                        const ContactEnd& e = side == 0 ? before[k][j].end1 : before[k][j].end2;
                        for (std::uint8_t q = 0; q < e.count; ++q) {
                            px += e.weight[q] * x[e.point[q]];
                            pv += e.weight[q] * v[e.point[q]];
                        }
                    }
                    CHECK((c.position->at(j) - px).norm() <= 1e-14 * (1 + px.norm()));
                    CHECK((c.velocity->at(j) - pv).norm() <= 1e-14 * (1 + pv.norm()));
                }
            }
        }
        ++checked;
    }
    REQUIRE(checked == 10);

    // A force field between objects of two solvers is evaluated before both solves, at the
    // step's start state: its contact states are propagated then, once, and hold the points it
    // read (those of the start state) after the step.
    {
        Scene two = build("<Node name=\"root\" dt=\"0.001\" gravity=\"0 0 0\">" + penalty_pipeline(0.2, 0.1) +
                          "<Node name=\"a\"><EulerExplicitSolver/><MechanicalObject position=\"0 0 0\" velocity=\"1 0 0\"/>"
                          "<UniformMass totalMass=\"1\"/><SphereCollisionModel radius=\"0.5\"/></Node>"
                          "<Node name=\"b\"><EulerExplicitSolver/><MechanicalObject position=\"1.2 0.1 0\"/>"
                          "<UniformMass totalMass=\"2\"/><SphereCollisionModel radius=\"0.5\"/></Node></Node>");
        Simulation s2(two);
        int seen = 0;
        for (int i = 0; i < 300 && seen < 5; ++i) {
            const ModelPair& p = *s2.collision()->pairs().front();
            const std::vector<Contact> contacts = p.response_contacts();
            const std::vector<Vec3> x1 = *p.first->state().position, x2 = *p.second->state().position;
            const std::uint64_t recompiles = s2.recompiles();
            const bool had = p.response != nullptr;
            s2.step(*exec);
            if (!had || s2.recompiles() != recompiles || contacts.empty()) continue;
            CHECK(p.response->node() == &two.root());
            CHECK(p.contact_state[0]->position->at(0) == contacts[0].end1.at(x1));
            CHECK(p.contact_state[1]->position->at(0) == contacts[0].end2.at(x2));
            CHECK(p.contact_state[1]->position->at(0) != p.second->state().position->at(0));  // a moved since
            ++seen;
        }
        CHECK(seen == 5);
    }

    // J^T against J on random vectors, through the emitted tasks: <J u, w> = <u, J^T w>, with w
    // random in the inactive slots too (J u is zero there, so J^T must ignore them).
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> r(-1, 1);
    const auto random_vector = [&](std::vector<Vec3>& out) {
        for (Vec3& p : out) p = Vec3(r(rng), r(rng), r(rng));
    };
    int mappings = 0;
    for (const ModelPair* p : cn_responding(*sim.collision()))
        for (ContactMapping* m : p->contact_mapping) {
            auto& in = static_cast<MechanicalObject<Vec3Types>&>(m->input());
            auto& out = m->contact_state();
            constexpr int u_id = vec::kFirstWork + 40, w_id = vec::kFirstWork + 41;
            random_vector(in.deriv(u_id));
            random_vector(out.deriv(u_id));  // overwritten: J u
            random_vector(out.deriv(w_id));
            std::fill(in.deriv(w_id).begin(), in.deriv(w_id).end(), Vec3::Zero());
            run_alone([&](StepBuilder& sb) { m->emit_apply_j(sb, u_id); }, 256);
            run_alone([&](StepBuilder& sb) { m->emit_apply_jt(sb, w_id); }, 256);
            double lhs = 0, rhs = 0, scale = 0;
            for (std::size_t j = 0; j < out.size(); ++j) {
                lhs += out.deriv(u_id)[j].dot(out.deriv(w_id)[j]);
                scale += out.deriv(u_id)[j].norm() * out.deriv(w_id)[j].norm();
            }
            for (std::size_t i = 0; i < in.size(); ++i) rhs += in.deriv(u_id)[i].dot(in.deriv(w_id)[i]);
            CHECK(std::abs(lhs - rhs) <= 1e-12 * scale);
            CHECK(scale > 0);
            for (std::size_t j = p->contact_count(); j < out.size(); ++j) CHECK(out.deriv(u_id)[j] == Vec3::Zero());
            ++mappings;
        }
    CHECK(mappings > 0);
}

TEST_CASE("the forces reaching a collision model's state are the penalty law's, spread by the contact weights",
          "[sim][collision][contact-node]") {
    Scene scene = build(cn_plate_scene(1.0));
    Node& surf_node = *scene.root().child("plate")->child("surf");
    MechanicalObject<Vec3Types>& surf = cn_state_of(surf_node);
    Simulation sim(scene);
    auto exec = executor();
    // Penalty law (sofa-semantics.md): d = the contact distances summed (the intersection's;
    // the models add none, points and triangles no radius), ks = k1 k2 / d, pen = d - (p2 -
    // p1).n; for pen > 0, F1 = -ks pen n, F2 = +ks pen n, each spread by its end's weights.
    const double d = kCnIntersectionContact, ks = kCnPlateStiffness * kCnFloorStiffness / d;
    int pressed = 0;
    for (int i = 0; i < 400; ++i) {
        // The step's forces are those of its start: this state and these contacts.
        std::vector<Vec3> expected(surf.size(), Vec3::Zero());
        bool penetrating = false;
        for (const auto& pp : sim.collision()->pairs()) {
            const ModelPair& p = *pp;
            if (!p.response) continue;
            for (const Contact& c : p.response_contacts()) {
                const Vec3 p1 = c.end1.at(*p.first->state().position), p2 = c.end2.at(*p.second->state().position);
                const double pen = d - (p2 - p1).dot(c.normal);
                if (!(pen > 0)) continue;
                penetrating = true;
                const Vec3 f = ks * pen * c.normal;
                for (int side = 0; side < 2; ++side) {
                    const CollisionModel& m = side == 0 ? *p.first : *p.second;
                    if (&m.state() != &surf) continue;
                    const ContactEnd& e = side == 0 ? c.end1 : c.end2;
                    for (std::uint8_t q = 0; q < e.count; ++q) expected[e.point[q]] += e.weight[q] * (side == 0 ? -f : f);
                }
            }
        }
        const std::uint64_t recompiles = sim.recompiles();
        sim.step(*exec);
        if (!penetrating || sim.recompiles() != recompiles) continue;
        // The surface has no other force: its force vector is what the contact mappings carried up.
        double top = 0;
        for (const Vec3& f : expected) top = std::max(top, f.norm());
        REQUIRE(top > 0);
        for (std::size_t k = 0; k < surf.size(); ++k)
            CHECK((surf.force->at(k) - expected[k]).norm() <= 1e-12 * top);
        ++pressed;
    }
    CHECK(pressed >= 3);
    // The floor is not simulated: its state gets nothing.
    for (const Vec3& f : *cn_state_of(*scene.root().child("floor")).force) CHECK(f == Vec3::Zero());
}

TEST_CASE("a contact state that fills up grows in a rebuild, with the forces of one that never has to",
          "[sim][collision][contact-node]") {
    // A 5 x 5 point plate tilted by 20 degrees falls on a floor: its low edge touches first, then
    // more points as it lies down (a pair of floor triangles and plate points keeps up to 25).
    const CnGrid plate = cn_grid(5, 0, 1, 0, 0.1);
    const CnGrid floor = cn_grid(2, -2, 5, 0, -2.3);
    const std::string text =
        "<Node name=\"root\" dt=\"0.005\" gravity=\"0 -10 0\">" + penalty_pipeline(0.1, 0.02) +
        "<Node name=\"plate\"><EulerImplicitSolver rayleighMass=\"0.1\" rayleighStiffness=\"0.1\"/>"
        "<CGLinearSolver iterations=\"50\" tolerance=\"1e-12\" threshold=\"1e-30\"/>"
        "<MechanicalObject position=\"" + points_text(plate.x) + "\" rx=\"20\" translation=\"0 0.5 0\"/>"
        "<MeshTopology triangles=\"" + plate.triangles + "\"/><UniformMass totalMass=\"1\"/>"
        "<MeshSpringForceField stiffness=\"300\"/><PointCollisionModel contactStiffness=\"30\"/></Node>"
        "<Node name=\"floor\"><MechanicalObject position=\"" + points_text(floor.x) + "\"/>"
        "<MeshTopology triangles=\"" + floor.triangles + "\"/>"
        "<TriangleCollisionModel simulated=\"0\" moving=\"0\" contactStiffness=\"30\"/></Node></Node>";
    struct Run {
        std::vector<std::uint64_t> hashes;
        std::vector<std::vector<Vec3>> forces;
        std::vector<std::uint32_t> capacities;  // of the pair, per step (0: no response)
        std::uint64_t recompiles = 0;
    };
    const auto run = [&](std::uint32_t min_capacity) {
        Scene scene = build(text);
        Simulation sim(scene);
        sim.collision()->set_min_contact_capacity(min_capacity);
        auto exec = executor();
        Run out;
        for (int i = 0; i < 160; ++i) {
            sim.step(*exec);
            out.hashes.push_back(sim.state_hash());
            out.forces.push_back(*cn_state_of(*scene.root().child("plate")).force);
            const ModelPair& p = *sim.collision()->pairs().front();
            out.capacities.push_back(p.response ? p.capacity : 0);
        }
        out.recompiles = sim.recompiles();
        return out;
    };
    const Run small = run(1), large = run(1000);
    // The large run never grows: its capacity is the most the pair can keep from the start.
    std::uint32_t large_max = 0;
    for (const std::uint32_t c : large.capacities) large_max = std::max(large_max, c);
    CHECK(large_max == 25);
    // The small run grew while its pair stayed in contact, and rebuilt for it.
    bool grew = false;
    for (std::size_t i = 1; i < small.capacities.size(); ++i)
        grew = grew || (small.capacities[i - 1] != 0 && small.capacities[i] > small.capacities[i - 1]);
    CHECK(grew);
    CHECK(small.recompiles > large.recompiles);
    // The same forces and states, to the bit, at every step.
    REQUIRE(small.hashes.size() == large.hashes.size());
    for (std::size_t i = 0; i < small.hashes.size(); ++i) {
        INFO("step " << i + 1);
        CHECK(small.hashes[i] == large.hashes[i]);
        CHECK(small.forces[i] == large.forces[i]);
    }
}

TEST_CASE("Scene::remove_node takes a subtree and its objects out of the scene", "[sim][scene]") {
    Scene scene = build("<Node name=\"root\"><Node name=\"a\"><MechanicalObject name=\"sa\" position=\"0 0 0\"/>"
                        "<Node name=\"a1\"><MechanicalObject name=\"sa1\" position=\"0 0 0\"/></Node></Node>"
                        "<Node name=\"b\"><MechanicalObject name=\"sb\" position=\"0 0 0\"/></Node></Node>");
    const auto names = [&] {
        std::string out;
        for (const Object* o : scene.objects_in_order()) out += o->name() + " ";
        return out;
    };
    REQUIRE(names() == "sa sa1 sb ");
    Node& a = *scene.root().child("a");
    // A node added at run time goes last among its parent's children and is found by path.
    Node& extra = scene.add_node(a, "extra");
    scene.add_object(extra, std::make_unique<MechanicalObject<Vec3Types>>(), "se", "MechanicalObject");
    CHECK(names() == "sa sa1 se sb ");
    CHECK(scene.resolve_link(scene.root(), "@/a/extra/se").object != nullptr);
    scene.remove_node(extra);
    CHECK(names() == "sa sa1 sb ");
    CHECK(a.children().size() == 1);
    CHECK(scene.resolve_link(scene.root(), "@/a/extra/se").object == nullptr);
    scene.remove_node(a);  // with its child a1
    CHECK(names() == "sb ");
    CHECK(scene.root().children().size() == 1);
    CHECK(scene.root().child("a") == nullptr);
    CHECK_THROWS_AS(scene.remove_node(scene.root()), std::invalid_argument);
}

TEST_CASE("contact nodes and force fields stay in pair order as pairs start and end", "[sim][collision][contact-node]") {
    // The contact manager edits only the pairs whose response changed. The structure must be
    // the one that putting every kept pair back in pair order would give: in every node, the
    // contact nodes after the other children, ordered by pair and side, and the contact force
    // fields after the other objects, ordered by pair; one pair of nodes per response. Checked
    // after every step of the 64-object pile, where pairs start and end all the time.
    std::ifstream in(std::filesystem::path(test::scenes_dir()) / "pile.scn");
    REQUIRE(in);
    std::stringstream text;
    text << in.rdbuf();
    Scene scene = build(text.str());
    Simulation sim(scene);
    auto exec = executor();
    const CollisionPipeline& pipe = *sim.collision();
    std::uint64_t rebuilds_checked = 0;
    for (int i = 0; i < (test::kSanitizedBuild ? 60 : 200); ++i) {
        const std::uint64_t before = sim.recompiles();
        sim.step(*exec);
        if (sim.recompiles() == before) continue;
        ++rebuilds_checked;
        std::map<const Node*, std::uint64_t> node_key;
        std::map<const Object*, std::uint64_t> field_key;
        std::size_t responses = 0;
        for (std::size_t k = 0; k < pipe.pairs().size(); ++k) {
            const ModelPair& p = *pipe.pairs()[k];
            if (!p.response) continue;
            ++responses;
            node_key[p.contact_node[0]] = 2 * k;
            node_key[p.contact_node[1]] = 2 * k + 1;
            field_key[p.response] = k;
            CHECK(p.contact_node[0]->parent() == p.first->node());
            CHECK(p.contact_node[1]->parent() == p.second->node());
        }
        std::size_t nodes_seen = 0, fields_seen = 0;
        std::vector<const Node*> stack{&scene.root()};
        while (!stack.empty()) {
            const Node* n = stack.back();
            stack.pop_back();
            bool in_contacts = false;
            std::uint64_t last = 0;
            for (const Node* c : n->children()) {
                stack.push_back(c);
                const auto it = node_key.find(c);
                if (it == node_key.end()) {
                    CHECK_FALSE(in_contacts);  // another child after a contact node
                    continue;
                }
                if (in_contacts) CHECK(it->second > last);
                in_contacts = true;
                last = it->second;
                ++nodes_seen;
            }
            in_contacts = false;
            for (const Object* o : n->objects()) {
                const auto it = field_key.find(o);
                if (it == field_key.end()) {
                    CHECK_FALSE(in_contacts);
                    continue;
                }
                if (in_contacts) CHECK(it->second > last);
                in_contacts = true;
                last = it->second;
                ++fields_seen;
            }
        }
        CHECK(nodes_seen == 2 * responses);
        CHECK(fields_seen == responses);
        CHECK(cn_contact_mappings_in(scene) == 2 * responses);
    }
    CHECK(rebuilds_checked > (test::kSanitizedBuild ? 10u : 20u));  // 18 in 60 steps, 143 in 200
}
