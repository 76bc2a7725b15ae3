// StaticSolver on FEM beams against analytic and independent answers: a cantilever's tip
// deflection under a tip load against Euler-Bernoulli (small and large methods), a hanging beam's
// equilibrium against a long, damped implicit run of the same scene, the Newton iterations of a
// nonlinear (large-deflection) case; SOFA's stopping tolerances against a linear spring chain
// (one solve is exact) and a prestressed two-spring truss whose Newton sequence is computed
// here on its one unknown; the same model with compressed springs, whose residual grows, for
// should_diverge_when_residual_is_growing; SOFA's defaults; bad values as errors naming the object.
#include <catch2/catch.hpp>

#include <cmath>
#include <memory>
#include <sstream>
#include <tuple>
#include <utility>
#include <string>
#include <vector>

#include "fem_test_mesh.hpp"
#include "settee/runtime/strategy.hpp"
#include "settee/scheduler/scheduler.hpp"
#include "settee/sim/core/node.hpp"
#include "settee/sim/simulation/simulation.hpp"
#include "settee/sim/solver/static_solver.hpp"
#include "sim_test_support.hpp"

using namespace settee;
using namespace settee::sim;

namespace {

struct Beam {
    test::TetMesh mesh;
    std::string fixed, tip;  // index lists: the x = 0 face, the x = L face
    std::vector<std::size_t> tip_points;
};

/// A beam along x of nx x n x n cubes of side h, clamped at x = 0.
Beam beam(int nx, int n, double h) {
    Beam b{test::tet_bar(nx, n, n, h), {}, {}, {}};
    for (std::size_t i = 0; i < b.mesh.points.size(); ++i) {
        if (b.mesh.points[i].x() == 0) b.fixed += std::to_string(i) + " ";
        if (std::abs(b.mesh.points[i].x() - nx * h) < 1e-12) {
            b.tip += std::to_string(i) + " ";
            b.tip_points.push_back(i);
        }
    }
    return b;
}

/// The beam's scene body: topology, state, clamp, FEM (E, nu 0, `method`), then `extra`.
std::string beam_objects(const Beam& b, double young, const std::string& method, const std::string& extra) {
    return "<MeshTopology tetrahedra=\"" + b.mesh.tets_text() + "\"/><MechanicalObject position=\"" +
           b.mesh.positions_text() + "\"/><FixedProjectiveConstraint indices=\"" + b.fixed +
           "\"/><TetrahedronFEMForceField youngModulus=\"" + std::to_string(young) + "\" poissonRatio=\"0\" method=\"" +
           method + "\"/>" + extra;
}

const std::vector<Vec3>& positions(Scene& s) { return *s.root().find<MechanicalObject<Vec3Types>>()->position; }

/// The serial executor: these tests check physics, the determinism test below the parallel runs.
std::unique_ptr<scheduler::Executor> serial() {
    scheduler::Options o;
    o.kind = scheduler::ExecutorKind::serial;
    return scheduler::make_executor(o);
}

/// The cantilever below with `method`: its mean tip deflection over Euler-Bernoulli's, and the
/// solver's last Newton state.
std::pair<double, StaticSolver::NewtonState> cantilever(const std::string& method, unsigned newton_iterations) {
    // L = 6, a section of height t = 1 (along the load) and width 0.125, E = 1e5, nu = 0, a tip
    // load P = 1 spread over the tip face: P L^3 / (3 E I) = 0.069, 1.2% of L (the large
    // method is then linear to ~1e-4). A 3D beam's shear adds 0.6 (t / L)^2 = 1.7% to the
    // deflection; linear tetrahedra are too stiff in bending, less so on a finer mesh: 8 layers
    // of cubes through the height (48 x 8 x 1 cubes, 2304 tetrahedra) come within 5%.
    const int nx = 48, ny = 8, nz = 1;
    const double h = 1.0 / ny, length = nx * h, width = nz * h, young = 1e5, load = 1;
    Beam b{test::tet_bar(nx, ny, nz, h), {}, {}, {}};
    for (std::size_t i = 0; i < b.mesh.points.size(); ++i) {
        if (b.mesh.points[i].x() == 0) b.fixed += std::to_string(i) + " ";
        if (std::abs(b.mesh.points[i].x() - length) < 1e-12) {
            b.tip += std::to_string(i) + " ";
            b.tip_points.push_back(i);
        }
    }
    const double expected = load * std::pow(length, 3) / (3 * young * (width / 12));
    // Only the correction criteria (the residual ones off): the second iteration is then the
    // geometric correction whatever the CG's own tolerance leaves in the first residual.
    Scene s = test::build("<Node gravity=\"0 0 0\"><StaticSolver newton_iterations=\"" +
                          std::to_string(newton_iterations) +
                          "\" absolute_residual_tolerance_threshold=\"0\" relative_residual_tolerance_threshold=\"0\"/><CGLinearSolver iterations=\"3000\" tolerance=\"1e-6\" threshold=\"1e-300\"/>" +
                          beam_objects(b, young, method,
                                       "<ConstantForceField indices=\"" + b.tip + "\" totalForce=\"0 -" +
                                           std::to_string(load) + " 0\"/>") +
                          "</Node>");
    Simulation sim(s);
    sim.step(*serial());
    double tip = 0;
    for (const std::size_t i : b.tip_points) tip += b.mesh.points[i].y() - positions(s)[i].y();
    tip /= static_cast<double>(b.tip_points.size());
    return {tip / expected, s.root().find<StaticSolver>()->last_newton()};
}

/// The cantilever's 2304 tetrahedra solved to 1e-6 are an accuracy check: the sanitizer builds
/// (20-45 s each there beside load) skip it, and check the same Newton and CG code on the
/// smaller beams of this file.
bool skip_accuracy_run() {
    if (!test::kSanitizedBuild) return false;
    WARN("skipped in the sanitizer and perturbation builds: an accuracy check, run by the release build");
    return true;
}

}  // namespace

TEST_CASE("StaticSolver: cantilever tip deflection within 5% of Euler-Bernoulli, small", "[sim][solver][static][fem]") {
    if (skip_accuracy_run()) return;
    const auto [ratio, newton] = cantilever("small", 1);
    INFO("tip / Euler-Bernoulli " << ratio << ", CG iterations " << newton.cg_iterations);
    CHECK(std::abs(ratio - 1) <= 0.05);
    CHECK(ratio < 1.0 + 0.017 + 0.005);  // never softer than beam theory with its shear term
    CHECK(newton.iterations == 1);
}

TEST_CASE("StaticSolver: cantilever tip deflection within 5% of Euler-Bernoulli, large", "[sim][solver][static][fem]") {
    if (skip_accuracy_run()) return;
    const auto [ratio, newton] = cantilever("large", 2);
    INFO("tip / Euler-Bernoulli " << ratio << ", CG iterations " << newton.cg_iterations);
    CHECK(std::abs(ratio - 1) <= 0.05);
    CHECK(ratio < 1.0 + 0.017 + 0.005);
    // The second Newton correction is the small geometric nonlinearity of a 1% deflection.
    CHECK(newton.iterations == 2);
    CHECK(newton.correction <= 1e-2 * newton.displacement);
}

namespace {

/// A beam 2 x 0.5 x 0.5 hanging from its x = 0 end under gravity with a DiagonalMass.
std::string hanging_beam(const std::string& solver, const std::string& method) {
    const Beam b = beam(8, 2, 0.25);
    return "<Node dt=\"0.5\" gravity=\"0 -10 0\">" + solver + beam_objects(b, 5e5, method, "<DiagonalMass massDensity=\"100\"/>") +
           "</Node>";
}

double max_distance(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
    double d = 0;
    for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, (a[i] - b[i]).norm());
    return d;
}

}  // namespace

TEST_CASE("StaticSolver: a loaded beam ends where a long damped implicit run ends", "[sim][solver][static][fem]") {
    // rho g A L^4 / (8 E I) with these numbers is a tip sag of ~0.2 = 10% of L: the large
    // method's rotations matter, so Newton needs several iterations.
    const std::string cg = "<CGLinearSolver iterations=\"500\" tolerance=\"1e-12\" threshold=\"1e-300\"/>";
    // The sanitizer builds take the large method only (its rotations make the longer Newton run).
    const std::vector<std::string> methods =
        test::kSanitizedBuild ? std::vector<std::string>{"large"} : std::vector<std::string>{"large", "small"};
    for (const std::string& method : methods) {
        INFO(method);
        Scene st = test::build(hanging_beam("<StaticSolver newton_iterations=\"30\" "
                                            "relative_correction_tolerance_threshold=\"1e-9\" "
                                            "absolute_correction_tolerance_threshold=\"0\" "
                                            "absolute_residual_tolerance_threshold=\"0\" "
                                            "relative_residual_tolerance_threshold=\"0\"/>" + cg,
                                            method));
        Simulation ss(st, 64);
        auto exec = serial();
        ss.step(*exec);
        const auto& newton = st.root().find<StaticSolver>()->last_newton();
        INFO("newton " << newton.iterations << " residual " << newton.residual << " correction " << newton.correction);
        CHECK(newton.converged);
        if (method == "large") CHECK(newton.iterations > 2);

        Scene dyn = test::build(hanging_beam("<EulerImplicitSolver rayleighMass=\"2\"/>" + cg, method));
        Simulation ds(dyn, 64);
        // dt = 0.5 is 4.5 / omega_1: implicit Euler damps every mode by 4 or more per step.
        for (int i = 0; i < 30; ++i) ds.step(*exec);
        // The two states agree far better than the sag itself (~0.2).
        double sag = 0;
        const std::vector<Vec3> rest = *dyn.root().find<MechanicalObject<Vec3Types>>()->rest_position;
        for (std::size_t i = 0; i < rest.size(); ++i) sag = std::max(sag, (positions(st)[i] - rest[i]).norm());
        INFO("sag " << sag << " static vs implicit " << max_distance(positions(st), positions(dyn)));
        CHECK(sag > 0.05);
        CHECK(max_distance(positions(st), positions(dyn)) <= 1e-6 * sag);
        // Equilibrium is a fixed point: one more static step hardly moves.
        ss.step(*exec);
        CHECK(newton.displacement <= 1e-6 * sag);
    }
}

TEST_CASE("StaticSolver: bad values are errors naming the object", "[sim][solver][static]") {
    const Beam b = beam(2, 1, 0.5);
    const std::string objects = beam_objects(b, 1000, "large", "");
    const auto error_of = [&](const std::string& solver) -> std::string {
        try {
            (void)test::build("<Node>" + solver + objects + "</Node>");
        } catch (const io::SceneError& e) {
            return e.what();
        }
        return "no error";
    };
    const std::string cg = "<CGLinearSolver/>";
    CHECK(error_of("<StaticSolver name=\"s\" newton_iterations=\"0\"/>" + cg).find("<StaticSolver name=\"s\">") !=
          std::string::npos);
    CHECK(error_of("<StaticSolver name=\"s\" newton_iterations=\"0\"/>" + cg).find("newton_iterations") !=
          std::string::npos);
    // A negative tolerance turns its criterion off (SOFA): no error. A non-finite one is refused.
    CHECK(error_of("<StaticSolver name=\"s\" absolute_residual_tolerance_threshold=\"-1\"/>" + cg) == "no error");
    const std::string inf = error_of("<StaticSolver name=\"s\" relative_correction_tolerance_threshold=\"inf\"/>" + cg);
    CHECK(inf.find("<StaticSolver name=\"s\">") != std::string::npos);
    CHECK(inf.find("relative_correction_tolerance_threshold") != std::string::npos);
    CHECK(error_of("<StaticSolver name=\"s\" newton_iterations=\"-2\"/>" + cg).find("newton_iterations") !=
          std::string::npos);
    CHECK(error_of("<StaticSolver name=\"s\" newton_iterations=\"many\"/>" + cg).find("<StaticSolver name=\"s\">") !=
          std::string::npos);
    CHECK(error_of("<StaticSolver name=\"s\"/>").find("needs a CGLinearSolver") != std::string::npos);
}

namespace {

/// The tolerances of a StaticSolver element (0 turns a criterion off).
struct Tolerances {
    double abs_cor = 1e-5, rel_cor = 1e-5, abs_res = 1e-5, rel_res = 1e-5;
    [[nodiscard]] std::string attributes() const {
        const auto f = [](double v) {
            std::ostringstream o;
            o.precision(17);
            o << v;
            return o.str();
        };
        return " absolute_correction_tolerance_threshold=\"" + f(abs_cor) + "\" relative_correction_tolerance_threshold=\"" +
               f(rel_cor) + "\" absolute_residual_tolerance_threshold=\"" + f(abs_res) +
               "\" relative_residual_tolerance_threshold=\"" + f(rel_res) + "\"";
    }
};

/// A vertical chain of 5 points 1 apart hanging from point 0 (fixed) by springs of stiffness
/// 1000, a unit mass on each point, gravity g along y: linear in the points' heights.
std::string chain_scene(const std::string& solver, double g = -10) {
    return "<Node gravity=\"0 " + std::to_string(g) + " 0\">" + solver +
           "<CGLinearSolver iterations=\"50\" tolerance=\"1e-13\" threshold=\"1e-30\"/>"
           "<MechanicalObject position=\"0 0 0  0 -1 0  0 -2 0  0 -3 0  0 -4 0\"/><UniformMass totalMass=\"5\"/>"
           "<FixedConstraint indices=\"0\"/>"
           "<SpringForceField spring=\"0 1 1000 0 1  1 2 1000 0 1  2 3 1000 0 1  3 4 1000 0 1\"/></Node>";
}

}  // namespace

TEST_CASE("StaticSolver: a linear spring chain is solved by the first iteration", "[sim][solver][static]") {
    // Spring i (points i, i + 1) carries the weight of the 4 - i points below it: it stretches
    // by 10 (4 - i) / 1000, and point k sits at -k minus the stretches above it.
    std::vector<double> expected{0};
    for (int k = 1; k <= 4; ++k) expected.push_back(expected.back() - 1 - 10.0 * (4 - (k - 1)) / 1000);
    struct Case {
        const char* what;
        std::string solver;
        unsigned iterations;
        bool converged;
    };
    const Tolerances defaults;
    Tolerances residual_off = defaults;
    residual_off.abs_res = residual_off.rel_res = -1;
    const Tolerances all_off{0, 0, 0, 0};
    for (const Case& c : {// SOFA's defaults: the first residual (CG-exact, ~1e-12) is below 1e-5.
                          Case{"defaults", "<StaticSolver newton_iterations=\"10\"/>", 1, true},
                          // The residual criteria off: the second correction (~1e-15) stops it.
                          Case{"residual off", "<StaticSolver newton_iterations=\"10\"" + residual_off.attributes() + "/>", 2, true},
                          // Every criterion off: newton_iterations solves.
                          Case{"all off", "<StaticSolver newton_iterations=\"4\"" + all_off.attributes() + "/>", 4, false},
                          // One iteration: one solve, no test.
                          Case{"one iteration", "<StaticSolver" + all_off.attributes() + "/>", 1, false}}) {
        INFO(c.what);
        Scene s = test::build(chain_scene(c.solver));
        Simulation sim(s);
        sim.step(*serial());
        const auto& newton = s.root().find<StaticSolver>()->last_newton();
        CHECK(newton.iterations == c.iterations);
        CHECK(newton.converged == c.converged);
        CHECK_FALSE(newton.diverged);
        for (std::size_t k = 0; k < expected.size(); ++k) {
            INFO("point " << k);
            CHECK(std::abs(positions(s)[k].y() - expected[k]) < 1e-10);
            CHECK(positions(s)[k].x() == 0);
        }
    }
    // Without load the chain is at equilibrium: no solve at all (the first residual is 0).
    Scene rest = test::build(chain_scene("<StaticSolver newton_iterations=\"10\"/>", 0));
    Simulation sim(rest);
    sim.step(*serial());
    CHECK(rest.root().find<StaticSolver>()->last_newton().iterations == 0);
    CHECK(rest.root().find<StaticSolver>()->last_newton().converged);
}

namespace {

/// The truss below as the scalar Newton iteration on its one unknown, the height y of the middle
/// point: y_k = y_{k-1} - r(y_{k-1}) / r'(y_{k-1}), stopped by the tests in the order
/// static_solver.hpp gives. Returns the iterations and the final y.
struct Truss {
    double ks = 100, rest = 0.8, load = 50;
    /// The middle point's net vertical force at height y and its derivative.
    [[nodiscard]] double r(double y) const {
        const double d = std::sqrt(1 + y * y);
        return -load - 2 * ks * (d - rest) * y / d;
    }
    [[nodiscard]] double dr(double y) const {
        const double d = std::sqrt(1 + y * y), f = ks * (d - rest), ny = y / d;
        return -2 * ((ks - f / d) * ny * ny + f / d);
    }
    struct Outcome {
        unsigned iterations;
        double y;
        bool diverged;
    };
    [[nodiscard]] std::pair<unsigned, double> newton(const Tolerances& t, unsigned max) const {
        const Outcome o = newton_outcome(t, max, false);
        return {o.iterations, o.y};
    }
    /// The same with SOFA's should_diverge_when_residual_is_growing: after the tolerance tests,
    /// an iteration whose residual is above the previous iteration's stops as diverged.
    [[nodiscard]] Outcome newton_outcome(const Tolerances& t, unsigned max, bool diverge) const {
        double y = 0, r1 = 0, previous = 0;
        if (t.abs_res > 0 && std::abs(r(y)) <= t.abs_res) return {0, y, false};
        for (unsigned k = 1; k <= max; ++k) {
            const double dy = -r(y) / dr(y);
            y += dy;
            if (max == 1) return {k, y, false};
            const double res = std::abs(r(y)), cor = std::abs(dy), u = std::abs(y);
            if (k == 1) r1 = res;
            // A criterion whose value sits within 10% of its threshold would make the count
            // depend on rounding: the cases below are chosen away from that.
            const auto below = [](double value, double threshold) {
                if (!(threshold > 0)) return false;
                REQUIRE(std::abs(value / threshold - 1) > 0.1);
                return value < threshold;
            };
            if (below(cor, t.abs_cor) || below(cor / u, t.rel_cor) || below(res, t.abs_res) || below(res / r1, t.rel_res))
                return {k, y, false};
            if (diverge && k > 1 && res > previous) return {k, y, true};
            previous = res;
        }
        return {max, y, false};
    }
};

/// The truss as a scene (the middle point between fixed points at x = -1 and 1) under `solver`.
std::string truss_scene(const Truss& t, const std::string& solver) {
    const std::string spring = std::to_string(t.ks) + " 0 " + std::to_string(t.rest);
    return "<Node gravity=\"0 0 0\">" + solver +
           "<CGLinearSolver iterations=\"10\" tolerance=\"1e-14\" threshold=\"1e-300\"/>"
           "<MechanicalObject position=\"-1 0 0  0 0 0  1 0 0\"/><FixedConstraint indices=\"0 2\"/>"
           "<SpringForceField spring=\"0 1 " + spring + "  2 1 " + spring + "\"/>"
           "<ConstantForceField indices=\"1\" force=\"0 -" + std::to_string(t.load) + " 0\"/></Node>";
}

}  // namespace

TEST_CASE("StaticSolver: the tolerances stop a nonlinear Newton sequence where its scalar model stops", "[sim][solver][static]") {
    // A point between two fixed points 2 apart, joined to each by a spring of rest length 0.8
    // (prestressed: a transverse stiffness at the start), pulled down by 50. By symmetry only its
    // height moves and the CG solve is exact (the right-hand side and K's column are vertical),
    // so settee's iterates are the scalar Newton iterates of the truss's height.
    const Truss truss;
    const auto run = [&](const Tolerances& t, unsigned max) {
        Scene s = test::build("<Node gravity=\"0 0 0\"><StaticSolver newton_iterations=\"" + std::to_string(max) + "\"" +
                              t.attributes() +
                              "/><CGLinearSolver iterations=\"10\" tolerance=\"1e-14\" threshold=\"1e-300\"/>"
                              "<MechanicalObject position=\"-1 0 0  0 0 0  1 0 0\"/><FixedConstraint indices=\"0 2\"/>"
                              "<SpringForceField spring=\"0 1 100 0 0.8  2 1 100 0 0.8\"/>"
                              "<ConstantForceField indices=\"1\" force=\"0 -50 0\"/></Node>");
        Simulation sim(s);
        sim.step(*serial());
        return std::pair{s.root().find<StaticSolver>()->last_newton(), positions(s)[1]};
    };
    // The equilibrium by bisection on r (r goes from positive at -2 to -50 at 0).
    double lo = -2, hi = 0;
    for (int i = 0; i < 200; ++i) ((truss.r(0.5 * (lo + hi)) > 0) ? lo : hi) = 0.5 * (lo + hi);
    const double equilibrium = 0.5 * (lo + hi);
    REQUIRE(equilibrium < -0.5);

    const Tolerances loose{0, 1e-2, 0, 0}, tight{0, 1e-9, 0, 0}, residual{0, 0, 1e-7, 0}, relative{0, 0, 0, 1e-6};
    std::vector<unsigned> counts;
    for (const auto& [what, t, max] : {std::tuple{"relative correction 1e-2", loose, 30u},
                                       std::tuple{"relative correction 1e-9", tight, 30u},
                                       std::tuple{"absolute residual 1e-7", residual, 30u},
                                       std::tuple{"relative residual 1e-6", relative, 30u},
                                       std::tuple{"SOFA's defaults", Tolerances{}, 30u},
                                       std::tuple{"all off, 3 iterations", Tolerances{0, 0, 0, 0}, 3u}}) {
        INFO(what);
        const auto [iterations, y] = truss.newton(t, max);
        const auto [newton, x] = run(t, max);
        INFO("model " << iterations << " iterations to y = " << y << "; settee " << newton.iterations << " to "
                      << x.y() << ", equilibrium " << equilibrium);
        CHECK(newton.iterations == iterations);
        CHECK(newton.converged == (iterations < max));
        CHECK(std::abs(x.y() - y) < 1e-9);
        CHECK(std::abs(x.x()) < 1e-12);
        counts.push_back(newton.iterations);
    }
    // The loose tolerance stops earlier than the tight one, which ends at the equilibrium.
    CHECK(counts[0] < counts[1]);
    CHECK(std::abs(run(tight, 30).second.y() - equilibrium) < 1e-9);
    CHECK(counts[5] == 3);
}

TEST_CASE("StaticSolver: should_diverge_when_residual_is_growing stops where the residual first grows", "[sim][solver][static]") {
    // Springs longer than half the span (1.3 > 1) are compressed at the start, so the first
    // tangent points the wrong way: Newton's first step goes up to y = 0.5, its second overshoots
    // below with a residual of 46 after 14 (it grew), and later steps still reach the equilibrium
    // near y = -1.12. The scalar model says where each variant stops.
    const Truss truss{100, 1.3, 30};
    const Tolerances defaults;
    const auto run = [&](bool diverge) {
        Scene s = test::build(truss_scene(truss, std::string("<StaticSolver newton_iterations=\"30\"") +
                                                     defaults.attributes() + " should_diverge_when_residual_is_growing=\"" +
                                                     (diverge ? "true" : "false") + "\"/>"));
        Simulation sim(s);
        sim.step(*serial());
        return std::pair{s.root().find<StaticSolver>()->last_newton(), positions(s)[1]};
    };
    for (const bool diverge : {true, false}) {
        INFO("should_diverge_when_residual_is_growing = " << diverge);
        const Truss::Outcome model = truss.newton_outcome(defaults, 30, diverge);
        const auto [newton, x] = run(diverge);
        INFO("model " << model.iterations << " iterations to y = " << model.y << "; settee " << newton.iterations << " to "
                      << x.y() << ", residual " << newton.residual);
        CHECK(newton.iterations == model.iterations);
        CHECK(newton.diverged == model.diverged);
        CHECK(newton.converged == !model.diverged);
        CHECK(std::abs(x.y() - model.y) < 1e-9);
    }
    // What the case is about: the flag changes the outcome, and the model's growing residual is
    // real (the second iterate's residual is above the first's).
    const Truss::Outcome stopped = truss.newton_outcome(defaults, 30, true), unstopped = truss.newton_outcome(defaults, 30, false);
    CHECK(stopped.diverged);
    CHECK(stopped.iterations == 2);
    CHECK_FALSE(unstopped.diverged);
    CHECK(unstopped.iterations > 4);
    CHECK(std::abs(truss.r(unstopped.y)) < 1e-5);
}

TEST_CASE("StaticSolver and DiagonalMass: the same bits on every executor and strategy", "[sim][solver][static][determinism]") {
    // Several blocks of points and elements (block 32), the CG loop nested in the Newton loop.
    const std::string text = hanging_beam("<StaticSolver newton_iterations=\"2\"/>"
                                          "<CGLinearSolver iterations=\"30\" tolerance=\"1e-10\" threshold=\"1e-300\"/>",
                                          "large");
    const auto hash = [&](scheduler::ExecutorKind kind, unsigned threads, runtime::Strategy gs) {
        Scene s = test::build(text);
        Simulation sim(s, 32);
        scheduler::Options o;
        o.kind = kind;
        o.threads = threads;
        auto exec = scheduler::make_executor(o);
        sim.step(*exec, gs);
        return sim.state_hash();
    };
    const std::uint64_t reference = hash(scheduler::ExecutorKind::serial, 1, runtime::Strategy::fine);
    const std::vector<unsigned> thread_counts = test::determinism_thread_counts();
    for (const unsigned t : thread_counts)
        for (const auto gs : {runtime::Strategy::fine, runtime::Strategy::coarse, runtime::Strategy::static_partition,
                              runtime::Strategy::affinity}) {
            INFO(t << " " << runtime::to_string(gs));
            CHECK(hash(scheduler::ExecutorKind::work_stealing, t, gs) == reference);
        }
}
