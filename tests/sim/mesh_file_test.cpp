// OBJ and Gmsh readers: small meshes written here, and SOFA's meshes counted independently.
#include <catch2/catch.hpp>

#include <fstream>
#include <sstream>
#include <string>

#include "settee/sim/io/mesh_file.hpp"
#include "sim_test_data.hpp"

using namespace settee::sim;

TEST_CASE("OBJ: vertices, triangles, quads, polygons, lines and index forms", "[sim][io]") {
    const io::MeshData m = io::parse_obj(
        "# a comment\n"
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1\n"
        "vt 0 0\nvn 0 0 1\n"
        "f 1 2 3\n"              // triangle
        "f 1/1 2/1 3/1 4/1\n"    // quad with texture indices
        "f 1//1 2//1 3//1 4//1 5//1\n"  // pentagon: a fan of 3 triangles
        "f -3 -2 -1\n"           // relative: vertices 3 4 5
        "l 1 2 3\n",
        "t.obj");
    REQUIRE(m.positions.size() == 5);
    CHECK(m.positions[4].z() == 1);
    REQUIRE(m.triangles.size() == 5);
    CHECK(m.triangles[0] == std::array<std::uint32_t, 3>{0, 1, 2});
    CHECK(m.triangles[1] == std::array<std::uint32_t, 3>{0, 1, 2});
    CHECK(m.triangles[3] == std::array<std::uint32_t, 3>{0, 3, 4});
    CHECK(m.triangles[4] == std::array<std::uint32_t, 3>{2, 3, 4});
    REQUIRE(m.quads.size() == 1);
    CHECK(m.quads[0] == std::array<std::uint32_t, 4>{0, 1, 2, 3});
    REQUIRE(m.edges.size() == 2);
    CHECK(m.edges[1] == std::array<std::uint32_t, 2>{1, 2});
    CHECK(m.warnings.empty());
}

TEST_CASE("OBJ errors name the line", "[sim][io]") {
    try {
        (void)io::parse_obj("v 0 0 0\nv 1 0 0\n\nf 1 2 7\n", "bad.obj");
        FAIL("no error");
    } catch (const io::SceneError& e) {
        CHECK(e.where().file == "bad.obj");
        CHECK(e.where().line == 4);
        CHECK(e.message().find("out of range") != std::string::npos);
    }
    CHECK_THROWS_AS(io::parse_obj("v 0 zero 0\n", "b.obj"), io::SceneError);
    CHECK_THROWS_AS(io::parse_obj("v 0 0 0\nf 1 1\n", "c.obj"), io::SceneError);
    CHECK_THROWS_AS(io::read_mesh_file("/nonexistent/mesh.obj"), io::SceneError);
    CHECK_THROWS_AS(io::read_mesh_file("mesh.stl"), io::SceneError);
}

TEST_CASE("Gmsh v1 and v2.2 with sparse node ids", "[sim][io]") {
    const char* v1 =
        "$NOD\n5\n10 0 0 0\n20 1 0 0\n30 0 1 0\n40 0 0 1\n50 1 1 1\n$ENDNOD\n"
        "$ELM\n4\n1 15 0 0 1 10\n2 1 0 0 2 10 20\n3 2 0 0 3 10 20 30\n4 4 0 0 4 10 20 30 40\n$ENDELM\n";
    const char* v2 =
        "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n"
        "$PhysicalNames\n1\n3 1 \"body\"\n$EndPhysicalNames\n"
        "$Nodes\n5\n10 0 0 0\n20 1 0 0\n30 0 1 0\n40 0 0 1\n50 1 1 1\n$EndNodes\n"
        "$Elements\n4\n1 15 2 0 1 10\n2 1 2 0 1 10 20\n3 2 2 0 1 10 20 30\n4 4 2 0 1 10 20 30 40\n$EndElements\n";
    for (const char* text : {v1, v2}) {
        const io::MeshData m = io::parse_gmsh(text, "t.msh");
        REQUIRE(m.positions.size() == 5);
        CHECK(m.positions[3].z() == 1);
        REQUIRE(m.edges.size() == 1);
        CHECK(m.edges[0] == std::array<std::uint32_t, 2>{0, 1});
        REQUIRE(m.triangles.size() == 1);
        REQUIRE(m.tetrahedra.size() == 1);
        CHECK(m.tetrahedra[0] == std::array<std::uint32_t, 4>{0, 1, 2, 3});
        CHECK(m.warnings.empty());
    }
}

TEST_CASE("Gmsh errors and unsupported variants", "[sim][io]") {
    try {
        (void)io::parse_gmsh("$NOD\n1\n1 0 0 0\n$ENDNOD\n$ELM\n1\n1 2 0 0 3 1 1 9\n$ENDELM\n", "u.msh");
        FAIL("no error");
    } catch (const io::SceneError& e) {
        CHECK(e.where().line == 7);
        CHECK(e.message().find("node 9") != std::string::npos);
    }
    CHECK_THROWS_AS(io::parse_gmsh("$MeshFormat\n2.2 1 8\n$EndMeshFormat\n", "b.msh"), io::SceneError);
    CHECK_THROWS_AS(io::parse_gmsh("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n", "c.msh"), io::SceneError);
    CHECK_THROWS_AS(io::parse_gmsh("$NOD\n3\n1 0 0 0\n$ENDNOD\n", "d.msh"), io::SceneError);
    CHECK_THROWS_AS(io::parse_gmsh("$NOD\n1\n1 0 0 0\n$ENDNOD\n$ELM\n1\n1 4 0 0 3 1 1 1\n$ENDELM\n", "e.msh"),
                    io::SceneError);  // a tetrahedron with 3 nodes
    const io::MeshData skipped =
        io::parse_gmsh("$NOD\n3\n1 0 0 0\n2 1 0 0\n3 2 0 0\n$ENDNOD\n$ELM\n1\n1 8 0 0 3 1 2 3\n$ENDELM\n", "f.msh");
    REQUIRE(skipped.warnings.size() == 1);
    CHECK(skipped.warnings[0].message.find("type 8") != std::string::npos);
}

TEST_CASE("SOFA's torus meshes: counts match an independent scan of the files", "[sim][io][sofa-data]") {
    const auto msh = settee::sim::test::sofa_data("mesh/torus_low_res.msh");
    const auto obj = settee::sim::test::sofa_data("mesh/torus.obj");
    if (!msh || !obj) {
        WARN(settee::sim::test::no_data("mesh/torus_low_res.msh, mesh/torus.obj"));
        return;
    }
    // Independent count: lines of the $ELM section by their type column.
    std::ifstream in(*msh);
    std::string line;
    std::size_t nodes = 0, tets = 0, tris = 0;
    bool in_nodes = false, in_elements = false;
    while (std::getline(in, line)) {
        if (line.rfind("$NOD", 0) == 0) { in_nodes = true; std::getline(in, line); continue; }
        if (line.rfind("$ENDNOD", 0) == 0) { in_nodes = false; continue; }
        if (line.rfind("$ELM", 0) == 0) { in_elements = true; std::getline(in, line); continue; }
        if (line.rfind("$ENDELM", 0) == 0) { in_elements = false; continue; }
        if (in_nodes) ++nodes;
        if (in_elements) {
            std::istringstream ss(line);
            int id = 0, type = 0;
            ss >> id >> type;
            tets += type == 4;
            tris += type == 2;
        }
    }
    const io::MeshData m = io::read_mesh_file(*msh);
    CHECK(m.positions.size() == nodes);
    CHECK(m.tetrahedra.size() == tets);
    CHECK(m.triangles.size() == tris);
    CHECK(tets > 0);

    std::ifstream oin(*obj);
    std::size_t v = 0, f3 = 0;
    while (std::getline(oin, line)) {
        if (line.rfind("v ", 0) == 0) ++v;
        if (line.rfind("f ", 0) == 0) {
            std::istringstream ss(line.substr(2));
            std::string tok;
            int k = 0;
            while (ss >> tok) ++k;
            f3 += k == 3;
        }
    }
    const io::MeshData t = io::read_mesh_file(*obj);
    CHECK(t.positions.size() == v);
    CHECK(t.triangles.size() == f3);
}
