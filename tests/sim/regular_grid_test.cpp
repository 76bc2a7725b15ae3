// RegularGridTopology and RegularGridSpringForceField against independent truths: SOFA's point,
// cell and element numbering written out by hand; element counts from the grid's sizes; a grid
// at rest has zero spring force; a stretched cube's force on a corner equals the sum of its
// line, face-diagonal and main-diagonal springs computed by hand; the emitted addDForce is the
// central difference of the emitted addForce on a deformed grid; the errors name the object.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <string>
#include <utility>

#include "settee/sim/forcefield/regular_grid_spring_force_field.hpp"
#include "settee/sim/forcefield/spring_force_field.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/topology/regular_grid_topology.hpp"
#include "sim_test_data.hpp"
#include "sim_test_support.hpp"

using namespace settee::sim;
using settee::sim::test::build;
using settee::sim::test::error_of;
using settee::sim::test::run_alone;

namespace {

/// A grid node: the topology, a state without positions, springs (attributes `grid`, `springs`).
Scene grid_scene(const std::string& grid, const std::string& springs, const std::string& state = "") {
    return build("<Node gravity=\"0 0 0\"><RegularGridTopology name=\"grid\" " + grid + "/><MechanicalObject name=\"x\" " +
                 state + "/><RegularGridSpringForceField name=\"springs\" " + springs + "/></Node>");
}

std::vector<Vec3> forces_of(Scene& scene, std::size_t block) {
    auto* ff = scene.root().find<RegularGridSpringForceField>();
    auto* x = scene.root().find<MechanicalObject<Vec3Types>>();
    run_alone([&](StepBuilder& sb) { ff->emit_add_force(sb); }, block);
    return *x->force;
}

}  // namespace

TEST_CASE("regular grid: SOFA's point order, positions and elements", "[sim][topology][grid]") {
    Scene s = grid_scene("n=\"3 4 5\" min=\"-1 0 2\" max=\"1 3 6\"", "");
    const auto& g = *s.root().find<RegularGridTopology>();
    const auto& x = *s.root().find<MechanicalObject<Vec3Types>>();
    REQUIRE(g.points().size() == 60);
    REQUIRE(x.size() == 60);  // the state took the grid's points
    for (int k = 0; k < 5; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 3; ++i) {
                const std::size_t idx = static_cast<std::size_t>(i + 3 * (j + 4 * k));
                CHECK(g.point_index(i, j, k) == idx);
                CHECK((x.position->at(idx) - Vec3(-1 + i, j, 2 + k)).norm() < 1e-15);
            }
    CHECK(g.edges().size() == 2 * 4 * 5 + 3 * 3 * 5 + 3 * 4 * 4);
    CHECK(g.quads().size() == 2 * 3 * 5 + 2 * 4 * 4 + 3 * 3 * 4);
    REQUIRE(g.hexahedra().size() == 2 * 3 * 4);
    CHECK(g.triangles().empty());
    CHECK(g.tetrahedra().empty());
    // Cell (1, 2, 3): its hexahedron, SOFA's vertex order.
    const Hexahedron h = g.hexahedra()[g.cell_index(1, 2, 3)];
    const Hexahedron expected{1u + 3 * (2 + 4 * 3), 2u + 3 * (2 + 4 * 3), 2u + 3 * (3 + 4 * 3), 1u + 3 * (3 + 4 * 3),
                              1u + 3 * (2 + 4 * 4), 2u + 3 * (2 + 4 * 4), 2u + 3 * (3 + 4 * 4), 1u + 3 * (3 + 4 * 4)};
    CHECK(h == expected);
    // Every edge joins grid neighbours, each pair once; every quad is a unit face.
    std::set<std::pair<std::uint32_t, std::uint32_t>> seen;
    for (const Edge& e : g.edges()) {
        CHECK(std::abs((g.points()[e[1]] - g.points()[e[0]]).norm() - 1.0) < 1e-15);
        CHECK(seen.insert({e[0], e[1]}).second);
    }
    for (const Quad& q : g.quads()) {
        const Vec3 a = g.points()[q[1]] - g.points()[q[0]], b = g.points()[q[3]] - g.points()[q[0]];
        CHECK(std::abs(a.norm() - 1) < 1e-15);
        CHECK(std::abs(b.norm() - 1) < 1e-15);
        CHECK(std::abs(a.dot(b)) < 1e-15);
        CHECK((g.points()[q[2]] - g.points()[q[0]] - a - b).norm() < 1e-15);
    }
}

TEST_CASE("regular grid: nx..zmax override n, min and max; a flat grid has no cells", "[sim][topology][grid]") {
    Scene s = grid_scene("n=\"9 9 9\" nx=\"6\" ny=\"2\" nz=\"5\" xmin=\"-2.5\" xmax=\"2.5\" ymin=\"-0.5\" ymax=\"0.5\" "
                         "zmin=\"-2\" zmax=\"2\"",
                         "");
    const auto& g = *s.root().find<RegularGridTopology>();
    CHECK(g.size() == std::array<int, 3>{6, 2, 5});
    CHECK((g.origin() - Vec3(-2.5, -0.5, -2)).norm() == 0);
    CHECK((g.spacing() - Vec3(1, 1, 1)).norm() < 1e-15);
    CHECK((g.points().back() - Vec3(2.5, 0.5, 2)).norm() < 1e-15);
    Scene flat = grid_scene("n=\"4 3 1\"", "");
    const auto& f = *flat.root().find<RegularGridTopology>();
    CHECK(f.points().size() == 12);
    CHECK(f.hexahedra().empty());
    CHECK(f.quads().size() == 3 * 2);
    CHECK(f.edges().size() == 3 * 3 + 4 * 2);
    // An axis of one point over [min, max]: SOFA puts it in the middle along x and y, at zmin
    // along z.
    struct OnePoint {
        const char* grid;
        Vec3 first, last;
    };
    for (const OnePoint& c : {OnePoint{"n=\"1 3 2\" min=\"2 0 0\" max=\"4 1 1\"", Vec3(3, 0, 0), Vec3(3, 1, 1)},
                              OnePoint{"n=\"3 1 2\" min=\"0 -1 0\" max=\"1 3 1\"", Vec3(0, 1, 0), Vec3(1, 1, 1)},
                              OnePoint{"n=\"3 2 1\" min=\"0 0 -2\" max=\"1 1 5\"", Vec3(0, 0, -2), Vec3(1, 1, -2)}}) {
        INFO(c.grid);
        Scene one = grid_scene(c.grid, "");
        const auto& t = *one.root().find<RegularGridTopology>();
        CHECK((t.points().front() - c.first).norm() < 1e-15);
        CHECK((t.origin() - c.first).norm() < 1e-15);
        CHECK((t.points().back() - c.last).norm() < 1e-15);
    }
}

TEST_CASE("regular grid: bad sizes and boxes are errors naming the grid", "[sim][topology][grid]") {
    const auto message = [](const std::string& attrs) {
        const settee::sim::io::SceneError e = error_of([&] { (void)grid_scene(attrs, ""); });
        CHECK(e.element() == "<RegularGridTopology name=\"grid\">");
        return e.message();
    };
    CHECK(message("n=\"2 0 2\"").find("at least 1 point") != std::string::npos);
    CHECK(message("nz=\"-3\"").find("nz = -3") != std::string::npos);
    CHECK(message("n=\"2 2\"").find("expected 3") != std::string::npos);
    CHECK(message("n=\"2000 2000 1000\"").find("too large a grid") != std::string::npos);
    CHECK(message("min=\"0 2 0\" max=\"1 1 1\"").find("ymin = 2.000000 is above ymax") != std::string::npos);
    CHECK(message("xmin=\"3\"").find("xmin = 3.000000 is above xmax") != std::string::npos);
    CHECK(message("min=\"0 0 1\" max=\"1 1 1\"").find("coincident") != std::string::npos);
    const settee::sim::io::SceneError e = error_of([] {
        (void)build("<Node><MeshTopology/><MechanicalObject position=\"0 0 0\"/><RegularGridSpringForceField name=\"s\"/></Node>");
    });
    CHECK(e.element() == "<RegularGridSpringForceField name=\"s\">");
    CHECK(e.message().find("needs a RegularGridTopology") != std::string::npos);
}

TEST_CASE("grid springs: counts per kind, zero force at rest", "[sim][forcefield][grid]") {
    Scene s = grid_scene("n=\"3 4 5\" max=\"2 1.5 4\"", "stiffness=\"300\" damping=\"2\"");
    const auto& ff = *s.root().find<RegularGridSpringForceField>();
    CHECK(ff.springs().size() == 133 + 2 * 98 + 4 * 24);
    for (const auto& sp : ff.springs()) {
        CHECK(sp.ks * sp.rest == Approx(300));  // ks = stiffness / L0
        CHECK(sp.kd * sp.rest == Approx(2));
    }
    for (std::size_t block : {std::size_t{7}, std::size_t{4096}})
        for (const Vec3& f : forces_of(s, block)) CHECK(f.norm() < 1e-12);
    Scene lines_only = grid_scene("n=\"3 4 5\"", "quadsStiffness=\"0\" quadsDamping=\"0\" cubesStiffness=\"0\" cubesDamping=\"0\"");
    CHECK(lines_only.root().find<RegularGridSpringForceField>()->springs().size() == 133);
}

TEST_CASE("grid springs on flat grids: none across a flat axis, finite forces", "[sim][forcefield][grid]") {
    // A sheet (one n = 1) has its lines and the diagonals of its in-plane quads; a line (two) its
    // lines alone; one point none. Every rest length is a spacing or a diagonal of two, so no
    // spring divides by a zero length.
    struct Case {
        const char* grid;
        std::size_t springs;
        double shortest;
    };
    for (const Case& c : {Case{"n=\"4 3 1\" max=\"3 1 1\"", (3 * 3 + 4 * 2) + 2 * (3 * 2), 0.5},
                          Case{"n=\"1 4 3\" max=\"1 3 1\"", (3 * 3 + 4 * 2) + 2 * (3 * 2), 0.5},
                          Case{"n=\"5 1 1\" max=\"2 1 1\"", 4, 0.5},
                          Case{"n=\"1 1 1\"", 0, 0}}) {
        INFO(c.grid);
        Scene s = grid_scene(c.grid, "stiffness=\"300\" damping=\"2\"", "sx=\"1.1\" sy=\"0.9\"");
        const auto& ff = *s.root().find<RegularGridSpringForceField>();
        CHECK(ff.springs().size() == c.springs);
        for (const auto& sp : ff.springs()) {
            CHECK(sp.rest >= c.shortest - 1e-15);
            CHECK(sp.ks * sp.rest == Approx(300));
        }
        // Stretched along x and squeezed along y: finite forces that sum to zero.
        Vec3 total = Vec3::Zero();
        double largest = 0;
        for (const Vec3& f : forces_of(s, 4096)) {
            CHECK(f.allFinite());
            total += f;
            largest = std::max(largest, f.norm());
        }
        CHECK(total.norm() < 1e-12);
        if (c.springs > 0) CHECK(largest > 1);
    }
}

TEST_CASE("grid springs: a stretched cube's corner force is the hand-computed sum", "[sim][forcefield][grid]") {
    // One unit cell stretched by 1 + e along x (the state's sx; the rest lengths stay the grid's).
    const double e = 0.1, kl = 100, kq = 200, kc = 300;
    Scene s = grid_scene("n=\"2 2 2\"",
                         "linesStiffness=\"100\" quadsStiffness=\"200\" cubesStiffness=\"300\" damping=\"0\"", "sx=\"1.1\"");
    const std::vector<Vec3> f = forces_of(s, 4096);
    // Corner 0 at the origin: its x edge (length 1 + e), the diagonals of its xy and xz faces
    // (to (1 + e, 1, 0) and (1 + e, 0, 1)) and its main diagonal (to (1 + e, 1, 1)) are
    // stretched; its y and z edges and yz face diagonal are not.
    const auto pull = [](double k_over_l0_times_l0, double l0, const Vec3& u) {
        const double d = u.norm();
        return (k_over_l0_times_l0 / l0) * (d - l0) * u / d;
    };
    const Vec3 expected = pull(kl, 1, Vec3(1 + e, 0, 0)) + pull(kq, std::sqrt(2.0), Vec3(1 + e, 1, 0)) +
                          pull(kq, std::sqrt(2.0), Vec3(1 + e, 0, 1)) + pull(kc, std::sqrt(3.0), Vec3(1 + e, 1, 1));
    CHECK((f[0] - expected).norm() < 1e-12 * expected.norm());
    CHECK(expected.x() > 10);  // 100 * 0.1 from the edge alone
    // By symmetry the x = 1 corners get the mirror image, and the forces sum to zero.
    Vec3 total = Vec3::Zero();
    for (const Vec3& fi : f) total += fi;
    CHECK(total.norm() < 1e-12);
    CHECK((f[1] - Vec3(-expected.x(), expected.y(), expected.z())).norm() < 1e-12);
}

TEST_CASE("grid springs: addDForce (the CG's product) is the derivative of addForce", "[sim][forcefield][grid]") {
    // A randomly deformed 3 x 3 x 3 grid in blocks of 5 points: the emitted df = K dx against
    // central differences of the emitted forces.
    Scene s = grid_scene("n=\"3 3 3\"", "stiffness=\"50\" damping=\"1\"");
    auto& ff = *s.root().find<RegularGridSpringForceField>();
    auto& x = *s.root().find<MechanicalObject<Vec3Types>>();
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(-0.2, 0.2);
    for (Vec3& p : x.position.value()) p += Vec3(u(rng), u(rng), u(rng));
    std::vector<Vec3>& dx = x.deriv(vec::dx);
    for (Vec3& d : dx) d = Vec3(u(rng), u(rng), u(rng)) * 5;
    const std::vector<Vec3> x0 = *x.position;
    const std::size_t block = 5;
    // addDForce linearises at the last addForce (spring_tasks.hpp), as in a solver's step.
    run_alone(
        [&](StepBuilder& sb) {
            ff.emit_add_force(sb);
            ff.emit_add_dforce(sb, vec::dx, vec::df, StepFactor{1, 0, 0});
        },
        block);
    const std::vector<Vec3> df = x.deriv(vec::df);
    const double e = 1e-6;
    const auto force_at = [&](double t) {
        for (std::size_t i = 0; i < x0.size(); ++i) x.position.value()[i] = x0[i] + t * dx[i];
        for (Vec3& f : x.force.value()) f = Vec3::Zero();
        run_alone([&](StepBuilder& sb) { ff.emit_add_force(sb); }, block);
        return *x.force;
    };
    const std::vector<Vec3> fp = force_at(e), fm = force_at(-e);
    double largest = 0;
    for (std::size_t i = 0; i < x0.size(); ++i) {
        const Vec3 fd = (fp[i] - fm[i]) / (2 * e);
        largest = std::max(largest, fd.norm());
        INFO("point " << i);
        CHECK((df[i] - fd).norm() <= 1e-5 * (1 + fd.norm()));
    }
    CHECK(largest > 1);  // the deformation is felt
}

TEST_CASE("grid springs: the one-task addDForce has the bits of the plain spring loop", "[sim][forcefield][grid]") {
    // addDForce reads the linearisation addForce kept (spring_tasks.hpp) instead of x and v: the
    // plain loop SpringForceField::add_dforces, which linearises from x and v per call, is the
    // reference (one block: the tasks' order is the spring order).
    Scene s = grid_scene("n=\"3 3 2\"", "stiffness=\"70\" damping=\"3\"");
    auto& ff = *s.root().find<RegularGridSpringForceField>();
    auto& x = *s.root().find<MechanicalObject<Vec3Types>>();
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> u(-0.2, 0.2);
    for (Vec3& p : x.position.value()) p += Vec3(u(rng), u(rng), u(rng));
    for (Vec3& v : x.velocity.value()) v = Vec3(u(rng), u(rng), u(rng));
    std::vector<Vec3>& dx = x.deriv(vec::dx);
    for (Vec3& d : dx) d = Vec3(u(rng), u(rng), u(rng));
    const double k = -0.7;
    run_alone(
        [&](StepBuilder& sb) {
            ff.emit_add_force(sb);
            ff.emit_add_dforce(sb, vec::dx, vec::df, StepFactor{k, 0, 0});
        },
        4096);
    std::vector<Vec3> expected(x.size(), Vec3::Zero());
    SpringForceField::add_dforces(ff.springs(), *x.position, *x.velocity, *x.position, *x.velocity, dx, dx, expected,
                                  expected, k);
    const std::vector<Vec3>& df = x.deriv(vec::df);
    REQUIRE(df.size() == expected.size());
    double largest = 0;
    for (std::size_t i = 0; i < df.size(); ++i) {
        INFO("point " << i);
        CHECK(df[i].x() == expected[i].x());
        CHECK(df[i].y() == expected[i].y());
        CHECK(df[i].z() == expected[i].z());
        largest = std::max(largest, expected[i].norm());
    }
    CHECK(largest > 1);
}
