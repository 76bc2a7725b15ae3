// Force derivatives (addDForce) against central finite differences of the forces (addForce).
#include <catch2/catch.hpp>

#include <random>
#include <vector>

#include "settee/sim/forcefield/spring_force_field.hpp"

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
