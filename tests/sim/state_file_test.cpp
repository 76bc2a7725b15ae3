// State files in SOFA's regression format and SOFA's regression error.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <limits>
#include <vector>

#include "settee/sim/io/scene_error.hpp"
#include "settee/sim/io/state_file.hpp"
#include "sim_test_data.hpp"

using namespace settee::sim;
using settee::sim::test::ScratchDir;

namespace {

io::StateTrajectory two_points(double offset) {
    io::StateTrajectory t;
    for (int k = 0; k < 3; ++k) {
        io::StateFrame f;
        f.time = 0.01 * k;
        for (int i = 0; i < 6; ++i) f.x.push_back(i + k + offset);
        t.frames.push_back(f);
    }
    return t;
}

}  // namespace

TEST_CASE("state files round-trip with 6 significant digits, plain and gzip", "[sim][io]") {
    ScratchDir dir;
    const std::vector<double> x{0.123456789, -1e-7, 12345678.9, 0, 1, 2};
    const std::vector<double> v{1, 2, 3, 4, 5, 6};
    for (const char* name : {"a_mstate.txt", "a_mstate.txt.gz"}) {
        INFO(name);
        {
            io::StateWriter w(dir.path() / name);
            w.write(0, x, v);
            w.write(0.01, x, {});
        }
        const io::StateTrajectory t = io::read_state_file(dir.path() / name);
        REQUIRE(t.frames.size() == 2);
        CHECK(t.frames[1].time == Approx(0.01));
        REQUIRE(t.frames[0].x.size() == 6);
        for (std::size_t i = 0; i < x.size(); ++i)
            CHECK(std::abs(t.frames[0].x[i] - x[i]) <= 5e-6 * std::abs(x[i]));
        CHECK(t.frames[0].v == v);
        CHECK(t.frames[1].v.empty());
    }
    // The gzip file really is compressed (magic bytes), the plain one is text.
    std::ifstream gz(dir.path() / "a_mstate.txt.gz", std::ios::binary);
    CHECK(gz.get() == 0x1f);
    CHECK(gz.get() == 0x8b);
    std::ifstream txt(dir.path() / "a_mstate.txt");
    std::string first;
    std::getline(txt, first);
    CHECK(first == "T= 0");
}

TEST_CASE("the regression error is the per-scalar mean over points, summed over times", "[sim][io]") {
    const io::StateTrajectory ref = two_points(0);
    CHECK(io::regression_error(ref, ref, 3) == 0);
    // Every scalar off by 0.01: per time 0.01 (mean) / 2 points = 0.005; three times: 0.015.
    CHECK(io::regression_error(ref, two_points(0.01), 3) == Approx(0.015).epsilon(1e-9));
    CHECK(io::max_position_difference(ref, two_points(0.01)) == Approx(0.01).epsilon(1e-9));
    // A result missing one of the reference's times, or of another size, never passes.
    io::StateTrajectory missing = ref;
    missing.frames.pop_back();
    CHECK(std::isinf(io::regression_error(ref, missing, 3)));
    io::StateTrajectory shorter = ref;
    shorter.frames[1].x.pop_back();
    CHECK(std::isinf(io::regression_error(ref, shorter, 3)));
    // NaN in the result is never within any epsilon.
    io::StateTrajectory nan = ref;
    nan.frames[2].x[0] = std::numeric_limits<double>::quiet_NaN();
    CHECK(!(io::regression_error(ref, nan, 3) <= 1e300));
    CHECK(std::isinf(io::max_position_difference(ref, nan)));
}

TEST_CASE("malformed state files are errors with their line", "[sim][io]") {
    ScratchDir dir;
    const auto bad_number = dir.write("n.txt", "T= 0\n  X= 1 2 x3\n");
    try {
        (void)io::read_state_file(bad_number);
        FAIL("no error");
    } catch (const io::SceneError& e) {
        CHECK(e.where().line == 2);
        CHECK(e.message().find("'x3'") != std::string::npos);
    }
    CHECK_THROWS_AS(io::read_state_file(dir.write("o.txt", "  X= 1 2 3\n")), io::SceneError);
    CHECK_THROWS_AS(io::read_state_file(dir.write("p.txt", "T= 0\nQ= 1\n")), io::SceneError);
    CHECK_THROWS_AS(io::read_state_file(dir.path() / "absent.txt"), io::SceneError);
}

TEST_CASE("SOFA's reference for TutorialBasicCube reads as 100 steps of 8 points", "[sim][io][sofa-data]") {
    const char* rel = "references-perstep/Tutorials/Basic/TutorialBasicCube.scn.reference_0_Particles_mstate.txt.gz";
    const auto file = settee::sim::test::sofa_data(rel);
    if (!file) {
        WARN(settee::sim::test::no_data(rel));
        return;
    }
    const io::StateTrajectory t = io::read_state_file(*file);
    REQUIRE(t.frames.size() == 100);
    CHECK(t.frames[0].time == 0);
    CHECK(t.frames[99].time == Approx(0.99));
    for (const io::StateFrame& f : t.frames) {
        CHECK(f.x.size() == 24);
        CHECK(f.v.size() == 24);
    }
    CHECK(io::regression_error(t, t, 3) == 0);
}
