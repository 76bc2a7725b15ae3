// BarycentricMapping over a RegularGridTopology against independent truths: a point inside a
// cell follows the trilinear interpolation of that cell's corners (found by a search over the
// grid's coordinates and interpolated by nested linear interpolation); an affine motion is
// reproduced at points outside the grid too; dot(J dx, f) = dot(dx, J^T f) on random vectors;
// a visual surface follows the grid in the grid's own geometry (SOFA's TorusFFD with dx); the
// errors.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <string>

#include "settee/sim/mapping/barycentric_mapping.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/simulation.hpp"
#include "settee/sim/topology/regular_grid_topology.hpp"
#include "settee/sim/visual/visual_model.hpp"
#include "sim_test_data.hpp"
#include "sim_test_support.hpp"

#include <Eigen/Dense>

using namespace settee::sim;
using settee::sim::test::build;
using settee::sim::test::error_of;
using settee::sim::test::run_alone;

namespace {

std::string str(const std::vector<Vec3>& pts) {
    std::string s;
    for (const Vec3& p : pts) s += std::to_string(p.x()) + " " + std::to_string(p.y()) + " " + std::to_string(p.z()) + "  ";
    return s;
}

/// Random points in [lo, hi], rounded to the 6 decimals the scene text keeps.
std::vector<Vec3> random_points(int n, const Vec3& lo, const Vec3& hi, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<Vec3> p;
    for (int i = 0; i < n; ++i) {
        Vec3 q;
        for (int a = 0; a < 3; ++a) q[a] = std::round((lo[a] + u(rng) * (hi[a] - lo[a])) * 1e6) / 1e6;
        p.push_back(q);
    }
    return p;
}

/// A 4 x 3 x 3 grid over [-1, 2] x [0, 1] x [1, 3] carrying `pts` through a mechanical mapping.
struct GridScene {
    Scene scene;
    MechanicalObject<Vec3Types>* grid;
    MechanicalObject<Vec3Types>* points;
    BarycentricMapping* map;
    explicit GridScene(const std::vector<Vec3>& pts)
        : scene(build("<Node gravity=\"0 0 0\"><EulerImplicitSolver/><CGLinearSolver/>"
                      "<RegularGridTopology n=\"4 3 3\" min=\"-1 0 1\" max=\"2 1 3\"/><MechanicalObject name=\"grid\"/>"
                      "<UniformMass totalMass=\"1\"/><Node name=\"c\"><MechanicalObject name=\"p\" position=\"" +
                      str(pts) + "\"/><BarycentricMapping name=\"map\"/></Node></Node>")) {
        grid = dynamic_cast<MechanicalObject<Vec3Types>*>(scene.root().object("grid"));
        points = dynamic_cast<MechanicalObject<Vec3Types>*>(scene.root().child("c")->object("p"));
        map = dynamic_cast<BarycentricMapping*>(scene.root().child("c")->object("map"));
        REQUIRE(map);
    }
};

/// The index of the interval [c[i], c[i+1]] holding t (a linear search over the coordinates).
int interval(const std::vector<double>& c, double t) {
    for (int i = 0; i + 2 < static_cast<int>(c.size()); ++i)
        if (t <= c[static_cast<std::size_t>(i) + 1]) return i;
    return static_cast<int>(c.size()) - 2;
}

}  // namespace

TEST_CASE("grid mapping: a point in a cell follows the trilinear interpolation of its corners", "[sim][mapping][grid]") {
    const std::vector<Vec3> pts = random_points(50, Vec3(-1, 0, 1), Vec3(2, 1, 3), 11);
    for (const std::size_t block : {std::size_t{4}, std::size_t{256}}) {
        INFO("block size " << block);
        GridScene g(pts);
        // Move every grid point by a smooth non-affine displacement.
        std::vector<Vec3> rest = *g.grid->position;
        for (Vec3& x : g.grid->position.value())
            x += Vec3(0.3 * std::sin(2 * x.y()) * x.z(), 0.2 * x.x() * x.x(), -0.1 * x.x() * x.y() * x.z());
        run_alone([&](StepBuilder& sb) { g.map->emit_apply(sb); }, block);
        const std::vector<double> cx{-1, 0, 1, 2}, cy{0, 0.5, 1}, cz{1, 2, 3};
        const auto moved = [&](int i, int j, int k) { return g.grid->position->at(static_cast<std::size_t>(i + 4 * (j + 3 * k))); };
        for (std::size_t n = 0; n < pts.size(); ++n) {
            const Vec3& p = pts[n];
            const int i = interval(cx, p.x()), j = interval(cy, p.y()), k = interval(cz, p.z());
            const double tx = (p.x() - cx[i]) / (cx[i + 1] - cx[i]), ty = (p.y() - cy[j]) / (cy[j + 1] - cy[j]),
                         tz = (p.z() - cz[k]) / (cz[k + 1] - cz[k]);
            const auto lerp = [](const Vec3& a, const Vec3& b, double t) -> Vec3 { return a + t * (b - a); };
            const auto plane = [&](int kk) {
                return lerp(lerp(moved(i, j, kk), moved(i + 1, j, kk), tx), lerp(moved(i, j + 1, kk), moved(i + 1, j + 1, kk), tx), ty);
            };
            const Vec3 expected = lerp(plane(k), plane(k + 1), tz);
            INFO("point " << n);
            CHECK((g.points->position->at(n) - expected).norm() < 1e-12);
        }
        CHECK(rest.size() == 36);
    }
}

TEST_CASE("grid mapping: an affine motion is reproduced inside and outside the grid", "[sim][mapping][grid]") {
    std::vector<Vec3> pts = random_points(10, Vec3(-1, 0, 1), Vec3(2, 1, 3), 12);
    for (const Vec3& q : {Vec3(-2, 0.5, 2), Vec3(3, -1, 0), Vec3(0.5, 2.5, 4.5)}) pts.push_back(q);
    GridScene g(pts);
    Eigen::Matrix3d a;
    a << 1.1, 0.2, -0.3, 0.1, 0.8, 0.5, -0.2, 0.3, 1.2;
    const Vec3 s(0.5, -2, 1);
    for (Vec3& x : g.grid->position.value()) x = a * x + s;
    for (Vec3& v : g.grid->velocity.value()) v = Vec3(1, 2, 3);
    run_alone([&](StepBuilder& sb) { g.map->emit_apply(sb); }, 256);
    for (std::size_t n = 0; n < pts.size(); ++n) {
        INFO("point " << n);
        CHECK((g.points->position->at(n) - (a * pts[n] + s)).norm() < 1e-12);
        CHECK((g.points->velocity->at(n) - Vec3(1, 2, 3)).norm() < 1e-12);
    }
    const auto& e = g.map->grid_mapper().entries();
    CHECK(e[10].local.x() < 0);  // outside: the nearest cell's map extended
    CHECK_THROWS_AS(g.map->mapper(), std::logic_error);
}

TEST_CASE("grid mapping: applyJT is the transpose of applyJ on random vectors", "[sim][mapping][grid]") {
    for (const std::size_t block : {std::size_t{3}, std::size_t{256}}) {
        INFO("block size " << block);
        GridScene g(random_points(60, Vec3(-1.2, -0.1, 0.9), Vec3(2.1, 1.1, 3.1), 13));
        std::mt19937 rng(5);
        std::uniform_real_distribution<double> u(-1, 1);
        std::vector<Vec3>& dx = g.grid->deriv(vec::dx);
        for (Vec3& v : dx) v = Vec3(u(rng), u(rng), u(rng));
        std::vector<Vec3>& f = g.points->deriv(vec::df);
        for (Vec3& v : f) v = Vec3(u(rng), u(rng), u(rng));
        const Vec3 before(0.5, -0.25, 1);  // applyJT adds to what is there
        for (Vec3& v : g.grid->deriv(vec::df)) v = before;
        run_alone(
            [&](StepBuilder& sb) {
                g.map->emit_apply_j(sb, vec::dx);
                g.map->emit_apply_jt(sb, vec::df);
            },
            block);
        double lhs = 0, rhs = 0;
        for (std::size_t i = 0; i < f.size(); ++i) lhs += g.points->deriv(vec::dx)[i].dot(f[i]);
        Vec3 total = Vec3::Zero(), total_up = Vec3::Zero();
        for (std::size_t k = 0; k < dx.size(); ++k) {
            rhs += dx[k].dot(g.grid->deriv(vec::df)[k] - before);
            total_up += g.grid->deriv(vec::df)[k] - before;
        }
        for (const Vec3& v : f) total += v;
        CHECK(std::abs(lhs - rhs) <= 1e-12 * std::abs(lhs));
        CHECK((total_up - total).norm() < 1e-12);  // the weights sum to one
    }
}

TEST_CASE("grid mapping: a visual surface follows a translated grid", "[sim][mapping][grid][visual]") {
    // As SOFA's Objects/TorusFFD.xml under <include dx="7.5">: the state moves, the surface is
    // written around the untransformed grid, and the weights come from the grid's geometry.
    const std::vector<Vec3> pts = random_points(8, Vec3(0, 0, 0), Vec3(1, 1, 1), 14);
    Scene s = build("<Node gravity=\"0 -10 0\"><EulerImplicitSolver/><CGLinearSolver/>"
                    "<RegularGridTopology n=\"3 3 3\"/><MechanicalObject dx=\"7.5\"/><UniformMass totalMass=\"1\"/>"
                    "<RegularGridSpringForceField/><Node name=\"v\"><OglModel name=\"surf\" position=\"" +
                    str(pts) + "\"/><BarycentricMapping/></Node></Node>");
    const auto& surf = dynamic_cast<VisualModel&>(*s.root().child("v")->object("surf"));
    for (std::size_t i = 0; i < pts.size(); ++i) CHECK((surf.position->at(i) - pts[i] - Vec3(7.5, 0, 0)).norm() < 1e-12);
    Simulation sim(s);
    auto exec = settee::sim::test::executor();
    for (int i = 0; i < 5; ++i) sim.step(*exec);
    // No constraint and springs at rest: the grid falls as one body, by implicit Euler's
    // x_n = -g h^2 n (n + 1) / 2 (the CG solves the uniform dv = h g in one iteration); the
    // surface with it.
    const auto& x = *s.root().find<MechanicalObject<Vec3Types>>();
    const double fall = x.position->at(0).y() - 0.0;
    CHECK(fall == Approx(-10 * 0.01 * 0.01 * 15).epsilon(1e-9));
    for (std::size_t i = 0; i < pts.size(); ++i) CHECK((surf.position->at(i) - pts[i] - Vec3(7.5, fall, 0)).norm() < 1e-9);
}

TEST_CASE("a visual model's own transform places its points before its mapping reads them", "[sim][mapping][visual]") {
    // As SOFA's Demos/chainAll.scn does for its FEM tori: the OglModel carries the same dx / rz /
    // scale as the tetrahedral state it is mapped on (its FFD grid's OglModel carries none: a
    // grid mapping locates points in the grid's own, unplaced geometry, the test above). Applied
    // as scale, rotate, translate: (x, y, z) -> (-2y + 7.5, 2x, 2z) for scale 2, rz 90, dx 7.5.
    // The placed surface lies in the placed tetrahedron where the unplaced one lay in the unit
    // one, so the mapping reproduces it at init and carries it as the body falls.
    std::mt19937 rng(15);
    std::uniform_real_distribution<double> u(0.05, 1);
    std::vector<Vec3> pts;
    for (int i = 0; i < 8; ++i) {
        Vec3 w(u(rng), u(rng), u(rng));
        w /= (w.sum() + u(rng));  // inside the unit tetrahedron: positive, sum below 1
        pts.push_back(w);
    }
    const std::string placement = " dx=\"7.5\" rz=\"90\" scale=\"2\"";
    Scene s = build("<Node gravity=\"0 -10 0\"><EulerImplicitSolver/><CGLinearSolver/>"
                    "<MeshTopology position=\"0 0 0  1 0 0  0 1 0  0 0 1\" tetrahedra=\"0 1 2 3\"/>"
                    "<MechanicalObject" + placement + "/><UniformMass totalMass=\"1\"/>"
                    "<Node name=\"v\"><OglModel name=\"surf\"" + placement + " position=\"" + str(pts) +
                    "\"/><BarycentricMapping/></Node></Node>");
    const auto& surf = dynamic_cast<VisualModel&>(*s.root().child("v")->object("surf"));
    const auto placed = [](const Vec3& p) { return Vec3(-2 * p.y() + 7.5, 2 * p.x(), 2 * p.z()); };
    // The points went through the scene text (str()'s digits): compare with what was parsed.
    std::vector<Vec3> parsed = pts;
    for (std::size_t i = 0; i < pts.size(); ++i) CHECK((surf.position->at(i) - placed(pts[i])).norm() < 1e-5);  // str() writes 6 digits, scaled by 2
    for (std::size_t i = 0; i < pts.size(); ++i) parsed[i] = surf.position->at(i);
    Simulation sim(s);
    auto exec = settee::sim::test::executor();
    for (int i = 0; i < 5; ++i) sim.step(*exec);
    const double fall = -10 * 0.01 * 0.01 * 15;  // implicit Euler's x_n = -g h^2 n (n + 1) / 2, n = 5
    for (std::size_t i = 0; i < pts.size(); ++i)
        CHECK((surf.position->at(i) - parsed[i] - Vec3(0, fall, 0)).norm() < 1e-9);
}

TEST_CASE("grid mapping errors name the mapping", "[sim][mapping][grid]") {
    SECTION("no topology") {
        const settee::sim::io::SceneError e = error_of([] {
            (void)build("<Node><MechanicalObject position=\"0 0 0\"/><Node name=\"c\"><MechanicalObject position=\"0 0 0\"/>"
                        "<BarycentricMapping name=\"map\"/></Node></Node>");
        });
        CHECK(e.element() == "<BarycentricMapping name=\"map\">");
        CHECK(e.message().find("no topology in its context") != std::string::npos);
    }
    SECTION("a flat grid") {
        const settee::sim::io::SceneError e = error_of([] {
            (void)build("<Node><RegularGridTopology n=\"3 3 1\"/><MechanicalObject/><Node name=\"c\">"
                        "<MechanicalObject position=\"0 0 0\"/><BarycentricMapping name=\"map\"/></Node></Node>");
        });
        CHECK(e.element() == "<BarycentricMapping name=\"map\">");
        CHECK(e.message().find("has no cells") != std::string::npos);
    }
    SECTION("a state that is not the grid's size") {
        const settee::sim::io::SceneError e = error_of([] {
            (void)build("<Node><RegularGridTopology n=\"2 2 2\"/><MechanicalObject position=\"0 0 0 1 1 1\"/><Node name=\"c\">"
                        "<MechanicalObject position=\"0 0 0\"/><BarycentricMapping name=\"map\"/></Node></Node>");
        });
        CHECK(e.message().find("has 2 points, its grid") != std::string::npos);
    }
}
