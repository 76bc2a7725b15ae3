// BarycentricMapping over a RegularGridTopology against independent truths: a point inside a
// cell follows the trilinear interpolation of that cell's corners (found by a search over the
// grid's coordinates and interpolated by nested linear interpolation), on 3D grids and on flat
// ones (some n = 1: bilinear or linear, a point off the plane taken onto it); an affine motion is
// reproduced at points outside the grid too; dot(J dx, f) = dot(dx, J^T f) on random vectors;
// a visual surface follows the grid in the grid's own geometry (SOFA's TorusFFD with dx); the
// errors.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <functional>
#include <random>
#include <string>

#include "settee/sim/forcefield/regular_grid_spring_force_field.hpp"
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
std::vector<Vec3> random_points_6dp(int n, const Vec3& lo, const Vec3& hi, unsigned seed) {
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

/// A grid: points per axis and its box.
struct GridSpec {
    std::array<int, 3> n;
    Vec3 lo, hi;
    /// The coordinates of the grid points along axis a.
    [[nodiscard]] std::vector<double> coords(int a) const {
        std::vector<double> c;
        // One point: SOFA puts it in the middle of the box along x or y, at its bottom along z.
        for (int i = 0; i < n[a]; ++i)
            c.push_back(n[a] == 1 ? (a < 2 ? (lo[a] + hi[a]) / 2 : lo[a]) : lo[a] + i * (hi[a] - lo[a]) / (n[a] - 1));
        return c;
    }
    [[nodiscard]] std::size_t index(int i, int j, int k) const { return static_cast<std::size_t>(i + n[0] * (j + n[1] * k)); }
    [[nodiscard]] std::string attributes() const {
        return "n=\"" + std::to_string(n[0]) + " " + std::to_string(n[1]) + " " + std::to_string(n[2]) + "\" min=\"" +
               str({lo}) + "\" max=\"" + str({hi}) + "\"";
    }
};

const GridSpec kCube{{4, 3, 3}, Vec3(-1, 0, 1), Vec3(2, 1, 3)};
/// Flat grids as SOFA accepts them: a sheet normal to each axis, and lines.
const std::vector<GridSpec> kFlat{{{5, 5, 1}, Vec3(-1, 0, 0.5), Vec3(2, 1, 0.5)},
                                  {{4, 1, 3}, Vec3(-1, 0.25, 1), Vec3(2, 1, 3)},
                                  {{1, 3, 4}, Vec3(0, 0, 1), Vec3(1, 1, 3)},
                                  {{5, 1, 1}, Vec3(-1, 0, 0), Vec3(2, 0, 0)},
                                  {{1, 1, 4}, Vec3(0.5, 0.5, 1), Vec3(0.5, 0.5, 3)}};

/// A grid carrying `pts` through a mechanical mapping.
struct GridScene {
    Scene scene;
    MechanicalObject<Vec3Types>* grid;
    MechanicalObject<Vec3Types>* points;
    BarycentricMapping* map;
    explicit GridScene(const std::vector<Vec3>& pts, const GridSpec& spec = kCube)
        : scene(build("<Node gravity=\"0 0 0\"><EulerImplicitSolver/><CGLinearSolver/>"
                      "<RegularGridTopology " + spec.attributes() + "/><MechanicalObject name=\"grid\"/>"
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

/// What the grid points `moved` interpolate at rest point p by nested linear interpolation:
/// along x, then y, then z, each axis of one point contributing that point alone.
Vec3 interpolate(const GridSpec& spec, const std::function<Vec3(int, int, int)>& moved, const Vec3& p) {
    int c[3];
    double t[3];
    for (int a = 0; a < 3; ++a) {
        const std::vector<double> co = spec.coords(a);
        if (co.size() == 1) {
            c[a] = 0;
            t[a] = 0;
            continue;
        }
        c[a] = interval(co, p[a]);
        t[a] = (p[a] - co[static_cast<std::size_t>(c[a])]) / (co[static_cast<std::size_t>(c[a]) + 1] - co[static_cast<std::size_t>(c[a])]);
    }
    const auto lerp = [](const Vec3& a, const Vec3& b, double s) -> Vec3 { return a + s * (b - a); };
    const auto along_x = [&](int j, int k) {
        return spec.n[0] == 1 ? moved(0, j, k) : lerp(moved(c[0], j, k), moved(c[0] + 1, j, k), t[0]);
    };
    const auto along_y = [&](int k) {
        return spec.n[1] == 1 ? along_x(0, k) : lerp(along_x(c[1], k), along_x(c[1] + 1, k), t[1]);
    };
    return spec.n[2] == 1 ? along_y(0) : lerp(along_y(c[2]), along_y(c[2] + 1), t[2]);
}

/// Checks that every mapped point of `g` is the interpolation of its moved grid (after a
/// smooth non-affine displacement of the grid points and the mapping's apply).
void check_interpolation(GridScene& g, const GridSpec& spec, const std::vector<Vec3>& pts, std::size_t block) {
    for (Vec3& x : g.grid->position.value())
        x += Vec3(0.3 * std::sin(2 * x.y()) * x.z() + 0.1 * x.y() * x.y(), 0.2 * x.x() * x.x() + 0.1 * std::cos(x.z()),
                  -0.1 * x.x() * x.y() * x.z() + 0.05 * x.y() * x.y());
    run_alone([&](StepBuilder& sb) { g.map->emit_apply(sb); }, block);
    const auto moved = [&](int i, int j, int k) { return g.grid->position->at(spec.index(i, j, k)); };
    for (std::size_t n = 0; n < pts.size(); ++n) {
        INFO("point " << n << " at " << pts[n].transpose());
        CHECK((g.points->position->at(n) - interpolate(spec, moved, pts[n])).norm() < 1e-12);
    }
}

}  // namespace

TEST_CASE("grid mapping: a point in a cell follows the trilinear interpolation of its corners", "[sim][mapping][grid]") {
    const std::vector<Vec3> pts = random_points_6dp(50, kCube.lo, kCube.hi, 11);
    for (const std::size_t block : {std::size_t{4}, std::size_t{256}}) {
        INFO("block size " << block);
        GridScene g(pts);
        CHECK(g.grid->size() == 36);
        check_interpolation(g, kCube, pts, block);
    }
}

TEST_CASE("grid mapping: on a flat grid a point follows the bilinear or linear interpolation", "[sim][mapping][grid]") {
    unsigned seed = 21;
    for (const GridSpec& spec : kFlat) {
        INFO("grid " << spec.attributes());
        // Points over the box, and off it by up to 0.3 along the flat axes: they map onto the
        // plane or line (the expected value ignores their flat coordinates).
        Vec3 lo = spec.lo, hi = spec.hi;
        for (int a = 0; a < 3; ++a)
            if (spec.n[a] == 1) lo[a] -= 0.3, hi[a] += 0.3;
        const std::vector<Vec3> pts = random_points_6dp(40, lo, hi, seed++);
        for (const std::size_t block : {std::size_t{3}, std::size_t{256}}) {
            INFO("block size " << block);
            GridScene g(pts, spec);
            // 2 corners per axis of more than one point: 4 terms on a sheet, 2 on a line.
            const std::size_t expected_terms = std::size_t{1} << ((spec.n[0] > 1) + (spec.n[1] > 1) + (spec.n[2] > 1));
            for (std::size_t i = 0; i < pts.size(); ++i) CHECK(g.map->grid_mapper().terms(i).size() == expected_terms);
            // At init, before any motion, the points lie on the grid's plane or line.
            const auto rest = [&](int i, int j, int k) { return g.grid->position->at(spec.index(i, j, k)); };
            for (std::size_t n = 0; n < pts.size(); ++n) {
                const Vec3 on_grid = interpolate(spec, rest, pts[n]);
                CHECK((g.points->position->at(n) - on_grid).norm() < 1e-12);
                for (int a = 0; a < 3; ++a)
                    if (spec.n[a] == 1) CHECK(std::abs(g.points->position->at(n)[a] - spec.coords(a)[0]) < 1e-15);
            }
            check_interpolation(g, spec, pts, block);
        }
    }
}

TEST_CASE("grid mapping: an affine motion is reproduced inside and outside the grid", "[sim][mapping][grid]") {
    std::vector<Vec3> pts = random_points_6dp(10, Vec3(-1, 0, 1), Vec3(2, 1, 3), 12);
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
    std::vector<GridSpec> specs{kCube};
    specs.insert(specs.end(), kFlat.begin(), kFlat.end());
    unsigned seed = 13;
    for (const GridSpec& spec : specs) {
        for (const std::size_t block : {std::size_t{3}, std::size_t{256}}) {
            INFO("grid " << spec.attributes() << ", block size " << block);
            // Points a little beyond the box on every axis (beyond the plane on a flat one).
            GridScene g(random_points_6dp(60, spec.lo - Vec3(0.2, 0.1, 0.1), spec.hi + Vec3(0.1, 0.1, 0.1), seed++), spec);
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
}

TEST_CASE("grid mapping: a sheet hanging from two corners sags smoothly, its mapped points with it", "[sim][mapping][grid]") {
    // A 5 x 5 x 1 spring sheet in the xy plane, fixed at (0, 0) and (1, 0), under gravity along
    // -z (across the flat axis): no spring lies along z, the implicit solve stays finite, the
    // free corners go down, and the mapped points stay the bilinear interpolation of the grid.
    const GridSpec sheet{{5, 5, 1}, Vec3(0, 0, 0), Vec3(1, 1, 0)};
    const std::vector<Vec3> pts = random_points_6dp(12, Vec3(0, 0, -0.2), Vec3(1, 1, 0.2), 31);
    Scene s = build("<Node gravity=\"0 0 -9.81\" dt=\"0.01\"><EulerImplicitSolver rayleighStiffness=\"0.1\"/>"
                    "<CGLinearSolver iterations=\"100\" tolerance=\"1e-12\" threshold=\"1e-18\"/>"
                    "<RegularGridTopology " + sheet.attributes() + "/><MechanicalObject name=\"grid\"/>"
                    "<UniformMass totalMass=\"1\"/><FixedConstraint indices=\"0 4\"/>"
                    "<RegularGridSpringForceField stiffness=\"500\" damping=\"1\"/>"
                    "<Node name=\"c\"><MechanicalObject name=\"p\" position=\"" + str(pts) +
                    "\"/><BarycentricMapping/></Node></Node>");
    const auto& grid = dynamic_cast<MechanicalObject<Vec3Types>&>(*s.root().object("grid"));
    const auto& mapped = dynamic_cast<MechanicalObject<Vec3Types>&>(*s.root().child("c")->object("p"));
    for (const auto& sp : s.root().find<RegularGridSpringForceField>()->springs()) {
        CHECK(sp.rest > 0.2);  // edges of 0.25 and diagonals of 0.35: nothing across the flat axis
        CHECK(std::isfinite(sp.ks));
    }
    Simulation sim(s);
    auto exec = settee::sim::test::executor();
    for (int i = 0; i < 20; ++i) sim.step(*exec);
    for (const Vec3& x : *grid.position) CHECK(x.allFinite());
    CHECK((grid.position->at(0) - Vec3(0, 0, 0)).norm() == 0);
    CHECK((grid.position->at(4) - Vec3(1, 0, 0)).norm() == 0);
    CHECK(grid.position->at(sheet.index(0, 4, 0)).z() < -0.01);
    CHECK(grid.position->at(sheet.index(4, 4, 0)).z() < -0.01);
    const auto moved = [&](int i, int j, int k) { return grid.position->at(sheet.index(i, j, k)); };
    for (std::size_t n = 0; n < pts.size(); ++n) {
        INFO("point " << n);
        CHECK((mapped.position->at(n) - interpolate(sheet, moved, pts[n])).norm() < 1e-12);
    }
}

TEST_CASE("grid mapping: a visual surface follows a translated grid", "[sim][mapping][grid][visual]") {
    // As SOFA's Objects/TorusFFD.xml under <include dx="7.5">: the state moves, the surface is
    // written around the untransformed grid, and the weights come from the grid's geometry.
    const std::vector<Vec3> pts = random_points_6dp(8, Vec3(0, 0, 0), Vec3(1, 1, 1), 14);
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
    SECTION("a state that is not the grid's size") {
        const settee::sim::io::SceneError e = error_of([] {
            (void)build("<Node><RegularGridTopology n=\"2 2 2\"/><MechanicalObject position=\"0 0 0 1 1 1\"/><Node name=\"c\">"
                        "<MechanicalObject position=\"0 0 0\"/><BarycentricMapping name=\"map\"/></Node></Node>");
        });
        CHECK(e.message().find("has 2 points, its grid") != std::string::npos);
    }
}
