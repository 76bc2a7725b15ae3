// The legacy VTK reader and MeshVTKLoader: a hand-written file (every supported cell type, numbers
// spanning lines, VTK 5.1's offsets), the errors of broken files with their line, and volume
// meshes from the loaders (VTK and Gmsh) feeding a TetrahedronFEMForceField.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>

#include "settee/sim/forcefield/tetrahedron_fem_force_field.hpp"
#include "settee/sim/io/mesh_file.hpp"
#include "settee/sim/loader/mesh_loader.hpp"
#include "settee/sim/core/node.hpp"
#include "sim_test_support.hpp"

using namespace settee::sim;

namespace {

// A unit cube's 8 corners plus a ninth point; a hexahedron, a tetrahedron, a triangle, a quad, a
// line, a vertex (ignored) and a wedge (type 13: skipped with a warning).
const char* kGrid =
    "# vtk DataFile Version 3.0\n"
    "hand-written test grid\n"
    "ASCII\n"
    "DATASET UNSTRUCTURED_GRID\n"
    "POINTS 9 double\n"
    "0 0 0  1 0 0  1 1 0\n"
    "0 1 0  0 0 1  1 0 1\n"
    "1 1 1  0 1 1\n"
    "0.5 0.5\n"
    "2.5\n"
    "\n"
    "CELLS 7 35\n"
    "8 0 1 2 3 4 5 6 7\n"
    "4 0 1 3 4\n"
    "3 0 1 2\n"
    "4 0 1 2 3\n"
    "2 6 8\n"
    "1 8\n"
    "6 0 1 2 4 5 6\n"
    "CELL_TYPES 7\n"
    "12 10 5 9 3 1\n"
    "13\n"
    "POINT_DATA 9\n"
    "SCALARS t float 1\n";

std::string error_of(const std::string& text, const std::string& name = "bad.vtk") {
    try {
        (void)io::parse_vtk(text, name);
    } catch (const io::SceneError& e) {
        return e.what();
    }
    return "no error";
}

}  // namespace

TEST_CASE("VTK: a hand-written unstructured grid", "[sim][io][vtk]") {
    const io::MeshData m = io::parse_vtk(kGrid, "grid.vtk");
    REQUIRE(m.positions.size() == 9);
    CHECK(m.positions[6] == Eigen::Vector3d(1, 1, 1));
    CHECK(m.positions[8] == Eigen::Vector3d(0.5, 0.5, 2.5));  // a point split over two lines
    REQUIRE(m.hexahedra.size() == 1);
    CHECK(m.hexahedra[0] == std::array<std::uint32_t, 8>{0, 1, 2, 3, 4, 5, 6, 7});
    REQUIRE(m.tetrahedra.size() == 1);
    CHECK(m.tetrahedra[0] == std::array<std::uint32_t, 4>{0, 1, 3, 4});
    REQUIRE(m.triangles.size() == 1);
    CHECK(m.triangles[0] == std::array<std::uint32_t, 3>{0, 1, 2});
    REQUIRE(m.quads.size() == 1);
    REQUIRE(m.edges.size() == 1);
    CHECK(m.edges[0] == std::array<std::uint32_t, 2>{6, 8});
    // POINT_DATA ignored, the wedge skipped: two warnings.
    REQUIRE(m.warnings.size() == 2);
    CHECK(m.warnings[0].message.find("POINT_DATA") != std::string::npos);
    CHECK(m.warnings[1].message.find("type 13") != std::string::npos);
}

TEST_CASE("VTK: 5.1 offsets and connectivity, and POLYDATA", "[sim][io][vtk]") {
    const io::MeshData a = io::parse_vtk("# vtk DataFile Version 5.1\nt\nASCII\nDATASET UNSTRUCTURED_GRID\n"
                                         "POINTS 5 float\n0 0 0 1 0 0 0 1 0 0 0 1 1 1 1\n"
                                         "CELLS 3 7\nOFFSETS vtktypeint64\n0 4 7\n"
                                         "CONNECTIVITY vtktypeint64\n0 1 2 3 1 2 4\n"
                                         "CELL_TYPES 2\n10\n5\n",
                                         "new.vtk");
    REQUIRE(a.tetrahedra.size() == 1);
    CHECK(a.tetrahedra[0] == std::array<std::uint32_t, 4>{0, 1, 2, 3});
    REQUIRE(a.triangles.size() == 1);
    CHECK(a.triangles[0] == std::array<std::uint32_t, 3>{1, 2, 4});
    const io::MeshData p = io::parse_vtk("# vtk DataFile Version 2.0\nsurface\nASCII\nDATASET POLYDATA\n"
                                         "POINTS 4 float\n0 0 0 1 0 0 1 1 0 0 1 0\n"
                                         "POLYGONS 2 9\n3 0 1 2\n4 0 1 2 3\nLINES 1 4\n3 0 1 2\n",
                                         "poly.vtk");
    CHECK(p.triangles.size() == 1);
    CHECK(p.quads.size() == 1);
    CHECK(p.edges.size() == 2);  // a polyline of 3 points
}

TEST_CASE("VTK: broken files are errors naming the file and the line", "[sim][io][vtk]") {
    const std::string head = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\n";
    const std::string pts = "POINTS 4 float\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n";  // lines 5-9
    struct Case {
        std::string text, where, what;
    };
    const Case cases[] = {
        {"hello\n", "bad.vtk:1:", "not a legacy VTK file"},
        {"# vtk DataFile Version 3.0\nt\nBINARY\n", "bad.vtk:3:", "binary"},
        {"# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n", "bad.vtk:4:", "not supported"},
        {head + "POINTS 4 float\n0 0 0\n1 0 zero\n", "bad.vtk:7:", "'zero' is not a number"},
        {head + "POINTS 4 float\n0 0 0\n1 0 0\n", "bad.vtk:", "file ends"},
        {head + pts + "CELLS 1 5\n4 0 1 2 9\nCELL_TYPES 1\n10\n", "bad.vtk:11:", "index 9 out of range"},
        {head + pts + "CELLS 1 4\n3 0 1 2\nCELL_TYPES 1\n10\n", "bad.vtk:13:", "type 10 has 4 points"},
        {head + pts + "CELLS 1 6\n4 0 1 2 3\nCELL_TYPES 1\n10\n", "bad.vtk:", "does not match"},
        {head + pts + "CELLS 1 5\n4 0 1 2 3\nCELL_TYPES 2\n10 10\n", "bad.vtk:12:", "2 types for 1 cells"},
        {head + pts + "CELLS 1 5\n4 0 1 2 3\n", "bad.vtk:", "CELLS without CELL_TYPES"},
        {head + "CELLS 1 5\n4 0 1 2 3\n", "bad.vtk:5:", "CELLS before POINTS"},
        {head + pts + "BOGUS 3\n", "bad.vtk:10:", "unexpected 'BOGUS'"},
    };
    for (const Case& c : cases) {
        const std::string e = error_of(c.text);
        INFO(c.text << "-> " << e);
        CHECK(e.rfind(c.where, 0) == 0);
        CHECK(e.find(c.what) != std::string::npos);
    }
    CHECK_THROWS_AS(io::read_mesh_file("/nonexistent/mesh.vtk"), io::SceneError);
}

TEST_CASE("Volume meshes from MeshVTKLoader and MeshGmshLoader feed the FEM force field", "[sim][io][vtk][fem]") {
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / "settee-vtk-test";
    std::filesystem::create_directories(dir);
    // Two tetrahedra sharing a face, as VTK and as Gmsh v2.2.
    std::ofstream(dir / "two.vtk") << "# vtk DataFile Version 2.0\ntwo tets\nASCII\nDATASET UNSTRUCTURED_GRID\n"
                                      "POINTS 5 double\n0 0 0 1 0 0 0 1 0 0 0 1 1 1 1\n"
                                      "CELLS 2 10\n4 0 1 2 3\n4 1 2 3 4\nCELL_TYPES 2\n10 10\n";
    std::ofstream(dir / "two.msh") << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n5\n1 0 0 0\n2 1 0 0\n3 0 1 0\n"
                                      "4 0 0 1\n5 1 1 1\n$EndNodes\n$Elements\n2\n1 4 2 0 1 1 2 3 4\n"
                                      "2 4 2 0 1 2 3 4 5\n$EndElements\n";
    for (const std::string& loader : {"MeshVTKLoader filename=\"" + (dir / "two.vtk").string(),
                                     "MeshGmshLoader filename=\"" + (dir / "two.msh").string()}) {
        INFO(loader);
        Scene scene = test::build("<Node><" + loader + "\" name=\"loader\"/>"
                                  "<MeshTopology src=\"@loader\"/><MechanicalObject src=\"@loader\"/>"
                                  "<TetrahedronFEMForceField/></Node>");
        const auto* fem = scene.root().find<TetrahedronFEMForceField>();
        REQUIRE(fem);
        REQUIRE(fem->elements().size() == 2);
        CHECK(fem->elements()[1].nodes == Tetrahedron{1, 2, 3, 4});
        const auto* state = scene.root().find<MechanicalObject<Vec3Types>>();
        REQUIRE(state->size() == 5);
        CHECK((*state->position)[4] == Vec3(1, 1, 1));
    }
    // A broken file through the loader: the message names the file and its line.
    std::ofstream(dir / "broken.vtk") << "# vtk DataFile Version 2.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\n"
                                         "POINTS 1 double\n0 0 nan_not\n";
    try {
        (void)test::build("<Node><MeshVTKLoader filename=\"" + (dir / "broken.vtk").string() + "\"/></Node>");
        FAIL("no error");
    } catch (const io::SceneError& e) {
        CHECK(std::string(e.what()).find("broken.vtk:6:") != std::string::npos);
    }
    std::filesystem::remove_all(dir);
}
