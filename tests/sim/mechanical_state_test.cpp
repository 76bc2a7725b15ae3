// MechanicalObject, MeshTopology and the mesh loaders, through scene files and the default
// factory; SOFA's rotation convention checked against rotations worked out by hand.
#include <catch2/catch.hpp>

#include <numbers>

#include "settee/sim/components.hpp"
#include "settee/sim/core/scene.hpp"
#include "settee/sim/io/mesh_file.hpp"
#include "settee/sim/io/scene_builder.hpp"
#include "settee/sim/loader/mesh_loader.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/topology/mesh_topology.hpp"
#include "sim_test_data.hpp"

using namespace settee::sim;
using settee::sim::test::ScratchDir;

namespace {

Scene build_in(std::string_view text, const std::filesystem::path& folder = {}, const io::DataPath& roots = {}) {
    return io::build_scene(io::read_scene_string(text, "t.scn", folder, roots), default_factory(), roots);
}

bool near(const Vec3& a, const Vec3& b, double tol = 1e-12) { return (a - b).norm() <= tol; }

}  // namespace

TEST_CASE("SOFA's Euler angles rotate about X, then Y, then Z", "[sim][mechanics]") {
    CHECK(near(rotation_from_degrees({90, 0, 0}) * Vec3::UnitY(), Vec3::UnitZ()));
    CHECK(near(rotation_from_degrees({0, 90, 0}) * Vec3::UnitZ(), Vec3::UnitX()));
    CHECK(near(rotation_from_degrees({0, 0, 90}) * Vec3::UnitX(), Vec3::UnitY()));
    // X first: e_y -> e_z (about X), then e_z -> e_x (about Y). The other order would give e_z.
    CHECK(near(rotation_from_degrees({90, 90, 0}) * Vec3::UnitY(), Vec3::UnitX()));
    // Y then Z: e_z -> e_x -> e_y.
    CHECK(near(rotation_from_degrees({0, 90, 90}) * Vec3::UnitZ(), Vec3::UnitY()));
}

TEST_CASE("a Vec3 state applies scale, then rotation, then translation", "[sim][mechanics]") {
    Scene s = build_in("<Node><MechanicalObject name=\"m\" position=\"1 0 0  0 1 0\" scale=\"2\" rx=\"90\" dx=\"1\"/></Node>");
    auto& mo = dynamic_cast<MechanicalObject<Vec3Types>&>(*s.root().object("m"));
    REQUIRE(mo.size() == 2);
    CHECK(mo.template_name() == "Vec3d");
    // (1,0,0): scaled (2,0,0), about X unchanged, moved to (3,0,0).
    CHECK(near(mo.position->at(0), {3, 0, 0}));
    // (0,1,0): scaled (0,2,0), about X to (0,0,2), moved to (1,0,2).
    CHECK(near(mo.position->at(1), {1, 0, 2}));
    CHECK(*mo.rest_position == *mo.position);
    REQUIRE(mo.velocity->size() == 2);
    CHECK(mo.velocity->at(1) == Vec3::Zero());
    CHECK(mo.force->at(0) == Vec3::Zero());
}

TEST_CASE("per-axis transform attributes override the vector fields", "[sim][mechanics]") {
    Scene s = build_in(
        "<Node><MechanicalObject name=\"m\" position=\"1 1 1\" translation=\"10 20 30\" dy=\"0\" scale3d=\"1 2 3\" sz=\"1\"/>"
        "</Node>");
    auto& mo = dynamic_cast<MechanicalObject<Vec3Types>&>(*s.root().object("m"));
    CHECK(near(mo.effective_translation(), {10, 0, 30}));
    CHECK(near(mo.effective_scale(), {1, 2, 1}));
    CHECK(near(mo.position->at(0), {11, 2, 31}));
}

TEST_CASE("a Rigid3 state: frames, its transform, one frame by default", "[sim][mechanics]") {
    Scene s = build_in(
        "<Node>"
        "<MechanicalObject name=\"r\" template=\"Rigid3\" position=\"3 0 0  0 0 0 2\" velocity=\"1 2 3 4 5 6\" rz=\"90\"/>"
        "<Node name=\"n\"><MechanicalObject name=\"d\" template=\"Rigid3d\" dy=\"1\"/></Node>"
        "</Node>");
    auto& r = dynamic_cast<MechanicalObject<Rigid3Types>&>(*s.root().object("r"));
    REQUIRE(r.size() == 1);
    CHECK(near(r.position->at(0).center, {0, 3, 0}));
    // The quaternion was normalised on input (w = 2 -> 1), then rotated by 90 degrees about Z.
    CHECK(near(r.position->at(0).orientation * Vec3::UnitX(), Vec3::UnitY()));
    CHECK(r.velocity->at(0).angular == Vec3(4, 5, 6));
    std::vector<double> flat;
    r.flatten_position(flat);
    REQUIRE(flat.size() == 7);
    CHECK(flat[6] == Approx(std::sqrt(0.5)));  // w of a 90 degree turn
    auto& d = dynamic_cast<MechanicalObject<Rigid3Types>&>(*s.root().child("n")->object("d"));
    REQUIRE(d.size() == 1);
    CHECK(near(d.position->at(0).center, {0, 1, 0}));
    CHECK(d.position->at(0).orientation.isApprox(Quat::Identity()));
}

TEST_CASE("state errors name the field", "[sim][mechanics]") {
    try {
        (void)build_in("<Node>\n<MechanicalObject position=\"0 0 0 1 1 1\" velocity=\"0 0 0 0 0 0 0 0 0\"/></Node>");
        FAIL("no error");
    } catch (const io::SceneError& e) {
        CHECK(e.where().line == 2);
        CHECK(e.message().find("'velocity'") != std::string::npos);
    }
    CHECK_THROWS_AS(build_in("<Node><MechanicalObject template=\"Vec2d\"/></Node>"), io::SceneError);
    CHECK_THROWS_AS(build_in("<Node><MechanicalObject template=\"Rigid3\" position=\"0 0 0 0 0 0 0\"/></Node>"),
                    io::SceneError);
    CHECK_THROWS_AS(build_in("<Node><MeshTopology position=\"0 0 0\" triangles=\"0 0 1\"/></Node>"), io::SceneError);
}

TEST_CASE("shorter state vectors are padded with zeros, with a warning unless all zero", "[sim][mechanics]") {
    Scene s = build_in(
        "<Node><MechanicalObject name=\"a\" position=\"0 0 0  1 0 0  2 0 0\" velocity=\"0 0 0\"/>\n"
        "<MechanicalObject name=\"b\" position=\"0 0 0  1 0 0\" velocity=\"1 2 3\"/></Node>");
    auto& a = dynamic_cast<MechanicalObject<Vec3Types>&>(*s.root().object("a"));
    auto& b = dynamic_cast<MechanicalObject<Vec3Types>&>(*s.root().object("b"));
    REQUIRE(a.velocity->size() == 3);
    CHECK(a.velocity->at(2) == Vec3::Zero());
    REQUIRE(b.velocity->size() == 2);
    CHECK(b.velocity->at(0) == Vec3(1, 2, 3));
    CHECK(b.velocity->at(1) == Vec3::Zero());
    REQUIRE(s.warnings().size() == 1);
    CHECK(s.warnings()[0].where.line == 2);
    CHECK(s.warnings()[0].message.find("padded") != std::string::npos);
}

TEST_CASE("a state takes its points from a loader through the topology", "[sim][mechanics]") {
    ScratchDir dir;
    dir.write("mesh/tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    Scene s = build_in(
        "<Node>\n"
        "  <MeshOBJLoader name=\"loader\" filename=\"mesh/tri.obj\" translation=\"0 0 5\"/>\n"
        "  <MeshTopology src=\"@loader\"/>\n"
        "  <MechanicalObject name=\"m\" dx=\"1\"/>\n"
        "</Node>",
        dir.path());
    auto* topo = s.root().find<MeshTopology>();
    REQUIRE(topo);
    REQUIRE(topo->triangles().size() == 1);
    CHECK(topo->triangles()[0] == Triangle{0, 1, 2});
    auto& mo = dynamic_cast<MechanicalObject<Vec3Types>&>(*s.root().object("m"));
    REQUIRE(mo.size() == 3);
    CHECK(near(mo.position->at(2), {1, 1, 5}));  // loader's translation, then the state's dx
    // A missing mesh is an error naming the loader's element and where it looked.
    try {
        (void)build_in("<Node>\n<MeshOBJLoader name=\"l\" filename=\"mesh/none.obj\"/></Node>", dir.path());
        FAIL("no error");
    } catch (const io::SceneError& e) {
        CHECK(e.where().line == 2);
        CHECK(e.element() == "<MeshOBJLoader name=\"l\">");
        CHECK(e.message().find("mesh/none.obj") != std::string::npos);
    }
}

TEST_CASE("src copies a loader's points, not its transform, which they already carry", "[sim][mechanics]") {
    // SOFA's loaders keep translation, rotation and scale3d out of src (Data autolink off): the
    // state has fields of the same names, and copying them would move the points twice.
    ScratchDir dir;
    dir.write("mesh/tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    Scene s = build_in(
        "<Node>\n"
        "  <MeshOBJLoader name=\"loader\" filename=\"mesh/tri.obj\" translation=\"0 0 5\" scale3d=\"2 2 2\""
        " rotation=\"0 0 90\"/>\n"
        "  <MechanicalObject name=\"m\" src=\"@loader\"/>\n"
        "  <MechanicalObject name=\"moved\" src=\"@loader\" translation=\"1 0 0\"/>\n"
        "</Node>",
        dir.path());
    auto& m = dynamic_cast<MechanicalObject<Vec3Types>&>(*s.root().object("m"));
    REQUIRE(m.size() == 3);
    // (1, 0, 0) scaled by 2, turned 90 degrees about z, then moved up by 5: once.
    CHECK(near(m.position->at(1), {0, 2, 5}));
    CHECK(near(m.position->at(2), {-2, 0, 5}));
    CHECK(!m.placement.translation.is_set());
    // The state's own transform still applies, after the loader's.
    auto& moved = dynamic_cast<MechanicalObject<Vec3Types>&>(*s.root().object("moved"));
    CHECK(near(moved.position->at(1), {1, 2, 5}));
}

TEST_CASE("SOFA's torus: a Gmsh loader feeds topology and state along the data path", "[sim][mechanics][sofa-data]") {
    const auto msh = settee::sim::test::sofa_data("mesh/torus_low_res.msh");
    if (!msh) {
        WARN(settee::sim::test::no_data("mesh/torus_low_res.msh"));
        return;
    }
    const io::MeshData raw = io::read_mesh_file(*msh);
    Scene s = build_in(
        "<Node>"
        "<MeshGmshLoader name=\"meshLoader\" filename=\"mesh/torus_low_res.msh\"/>"
        "<MeshTopology src=\"@meshLoader\"/>"
        "<MechanicalObject name=\"m\" dx=\"2.5\"/>"
        "</Node>",
        {}, io::DataPath::from_environment());
    auto& mo = dynamic_cast<MechanicalObject<Vec3Types>&>(*s.root().object("m"));
    REQUIRE(mo.size() == raw.positions.size());
    CHECK(near(mo.position->at(0), raw.positions[0] + Vec3(2.5, 0, 0)));
    CHECK(s.root().find<MeshTopology>()->tetrahedra().size() == raw.tetrahedra.size());
}

TEST_CASE("a field can link to another object's field", "[sim][mechanics]") {
    ScratchDir dir;
    dir.write("mesh/tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    Scene s = build_in(
        "<Node><MeshOBJLoader name=\"loader\" filename=\"mesh/tri.obj\"/>"
        "<Node name=\"c\"><MechanicalObject name=\"m\" position=\"@../loader.position\"/></Node></Node>",
        dir.path());
    auto& mo = dynamic_cast<MechanicalObject<Vec3Types>&>(*s.root().child("c")->object("m"));
    REQUIRE(mo.size() == 3);
    CHECK(mo.position->at(1) == Vec3(1, 0, 0));
    CHECK_THROWS_AS(build_in("<Node><MechanicalObject position=\"@nothing.position\"/></Node>"), io::SceneError);
    CHECK_THROWS_AS(build_in("<Node><MechanicalObject name=\"a\"/><MechanicalObject position=\"@a.nofield\"/></Node>"),
                    io::SceneError);
    CHECK_THROWS_AS(build_in("<Node><MechanicalObject name=\"a\"/><MechanicalObject position=\"@a.showObject\"/></Node>"),
                    io::SceneError);
}
