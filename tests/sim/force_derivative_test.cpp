// Force derivatives (addDForce) against central finite differences of the forces (addForce):
// springs, and the FEM tetrahedra (small exactly; large and polar, whose stiffness omits the
// change of the rotation, exactly at a rotated rest shape).
#include <catch2/catch.hpp>

#include <random>
#include <tuple>
#include <vector>

#include "fem_test_mesh.hpp"
#include "settee/sim/forcefield/spring_force_field.hpp"
#include "settee/sim/forcefield/tetrahedron_fem_force_field.hpp"

using namespace settee::sim;

TEST_CASE("spring stiffness is the derivative of the spring forces", "[sim][forcefield]") {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    const int n = 6;
    std::vector<Vec3> x(n), v(n, Vec3::Zero()), dx(n);
    for (auto& p : x) p = Vec3(u(rng), u(rng), u(rng)) * 2;
    for (auto& p : dx) p = Vec3(u(rng), u(rng), u(rng));
    std::vector<SpringForceField::Spring> springs;
    for (std::uint32_t i = 0; i < n; ++i)
        for (std::uint32_t j = i + 1; j < n; j += 2) springs.push_back({i, j, 50.0 + 10 * i, 0.0, 0.5 + 0.1 * j});
    // Analytic: df = K dx with k = 1.
    std::vector<Vec3> df(n, Vec3::Zero());
    SpringForceField::add_dforces(springs, x, v, x, v, dx, dx, df, df, 1.0);
    // Finite differences: (f(x + e dx) - f(x - e dx)) / 2e.
    const double e = 1e-6;
    std::vector<Vec3> xp(n), xm(n), fp(n, Vec3::Zero()), fm(n, Vec3::Zero());
    for (int i = 0; i < n; ++i) {
        xp[i] = x[i] + e * dx[i];
        xm[i] = x[i] - e * dx[i];
    }
    SpringForceField::add_forces(springs, xp, v, xp, v, fp, fp);
    SpringForceField::add_forces(springs, xm, v, xm, v, fm, fm);
    for (int i = 0; i < n; ++i) {
        const Vec3 fd = (fp[i] - fm[i]) / (2 * e);
        INFO("point " << i);
        CHECK((df[i] - fd).norm() <= 1e-5 * (1 + fd.norm()));
    }
    // The factor scales linearly.
    std::vector<Vec3> df2(n, Vec3::Zero());
    SpringForceField::add_dforces(springs, x, v, x, v, dx, dx, df2, df2, -0.25);
    for (int i = 0; i < n; ++i) CHECK((df2[i] + 0.25 * df[i]).norm() <= 1e-12 * (1 + df[i].norm()));
}

TEST_CASE("FEM stiffness is the derivative of the FEM forces", "[sim][forcefield][fem]") {
    using Fem = TetrahedronFEMForceField;
    const test::TetMesh m = test::tet_bar(2, 2, 1, 0.5);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<Vec3> dx(m.points.size());
    for (auto& p : dx) p = Vec3(u(rng), u(rng), u(rng));
    const Mat3 r = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
    // The corotational stiffness R K R^T leaves out the change of R, which multiplies the
    // element's stress: exact at a rotated rest shape, O(strain) relative error otherwise. The
    // small method is linear: exact at any deformation.
    for (const auto& [method, strain, tol] : {std::tuple{Fem::Method::small, 0.2, 1e-7},
                                              std::tuple{Fem::Method::large, 0.0, 1e-7},
                                              std::tuple{Fem::Method::polar, 0.0, 1e-7},
                                              std::tuple{Fem::Method::large, 1e-3, 2e-2},
                                              std::tuple{Fem::Method::polar, 1e-3, 2e-2}}) {
        std::vector<Fem::Element> es;
        std::vector<Fem::Frame> frames;
        for (const Tetrahedron& t : m.tets) {
            Fem::Frame f;
            es.push_back(Fem::make_element(t, m.points, 5000, 0.45, method, f));
            frames.push_back(f);
        }
        std::vector<Vec3> x;
        for (const Vec3& p : m.points) x.push_back(r * (p + strain * Vec3(u(rng), u(rng), u(rng))) + Vec3(1, 0, 2));
        std::vector<Vec3> f(x.size(), Vec3::Zero()), df(x.size(), Vec3::Zero());
        Fem::add_forces(es, method, false, x, frames, f);  // the frames addDForce uses
        Fem::add_dforces(es, frames, dx, 1.0, df);
        const double e = 1e-6;
        std::vector<Vec3> xp(x.size()), xm(x.size()), fp(x.size(), Vec3::Zero()), fm(x.size(), Vec3::Zero());
        for (std::size_t i = 0; i < x.size(); ++i) {
            xp[i] = x[i] + e * dx[i];
            xm[i] = x[i] - e * dx[i];
        }
        std::vector<Fem::Frame> scratch = frames;
        Fem::add_forces(es, method, false, xp, scratch, fp);
        Fem::add_forces(es, method, false, xm, scratch, fm);
        double worst = 0, scale = 0;
        for (std::size_t i = 0; i < x.size(); ++i) {
            worst = std::max(worst, (df[i] - (fp[i] - fm[i]) / (2 * e)).norm());
            scale = std::max(scale, df[i].norm());
        }
        INFO("method " << static_cast<int>(method) << " strain " << strain);
        REQUIRE(scale > 100);
        CHECK(worst <= tol * scale);
    }
}

TEST_CASE("spring_dforce has the bits of its formula written with Eigen's vectors", "[sim][forcefield][determinism]") {
    // spring_dforce spells out k ((ks - F/d) n.(dxb - dxa) n + F/d (dxb - dxa)) in scalars; the
    // same formula as Eigen expressions (how it was written first, and the bits SOFA scenes'
    // recorded hashes come from) is the reference, on random springs, states and factors.
    std::mt19937 rng(17);
    std::uniform_real_distribution<double> u(-1, 1);
    int live = 0;
    for (int t = 0; t < 2000; ++t) {
        const Spring s{0, 1, 100 * (1 + u(rng)), 5 * (1 + u(rng)), 1 + 0.5 * u(rng)};
        const Vec3 xa(u(rng), u(rng), u(rng)), xb(u(rng), u(rng), u(rng)), va(u(rng), u(rng), u(rng)),
            vb(u(rng), u(rng), u(rng)), dxa(u(rng), u(rng), u(rng)), dxb(u(rng), u(rng), u(rng));
        const double k = 3 * u(rng);
        const Vec3 got = spring_dforce(s, xa, va, xb, vb, dxa, dxb, k);
        const Vec3 uu = xb - xa;
        const double d = uu.norm();
        Vec3 expected = Vec3::Zero();
        if (d >= 1e-9) {
            ++live;
            const Vec3 n = uu / d;
            const double f_over_d = (s.ks * (d - s.rest) + s.kd * (vb - va).dot(n)) / d;
            const Vec3 ddx = dxb - dxa;
            expected = k * ((s.ks - f_over_d) * n.dot(ddx) * n + f_over_d * ddx);
        }
        INFO("spring " << t);
        CHECK(got.x() == expected.x());
        CHECK(got.y() == expected.y());
        CHECK(got.z() == expected.z());
    }
    CHECK(live > 1900);
}
