// Scene files: structure, locations, errors, includes; SOFA's own scenes when the data is there.
#include <catch2/catch.hpp>

#include <functional>
#include <string>

#include "settee/sim/io/scene_file.hpp"
#include "sim_test_data.hpp"

using namespace settee::sim;
using settee::sim::test::error_of;
using settee::sim::test::ScratchDir;

namespace {


const io::SceneElement* child(const io::SceneElement& e, std::string_view tag, std::string_view name = {}) {
    for (const io::SceneElement& c : e.children)
        if (c.tag == tag && (name.empty() || c.get("name") == name)) return &c;
    return nullptr;
}

}  // namespace

TEST_CASE("a scene string becomes a tree with every element's line", "[sim][io]") {
    const io::SceneDocument doc = io::read_scene_string(
        "<?xml version=\"1.0\"?>\n"                         // 1
        "<Node name=\"root\" dt=\"0.02\" gravity=\"0 0 -9.8\">\n"  // 2
        "  <!-- a comment -->\n"                            // 3
        "  <EulerImplicitSolver rayleighMass=\"0.1\"/>\n"   // 4
        "  <Node name=\"cube\">\n"                          // 5
        "    <MechanicalObject\n"                           // 6
        "       position=\"0 0 0  1 0 0\"/>\n"              // 7
        "  </Node>\n"
        "</Node>\n",
        "cube.scn");
    const io::SceneElement& root = doc.root;
    CHECK(root.is_node());
    CHECK(root.get("name") == "root");
    CHECK(root.get("dt") == "0.02");
    CHECK(root.get("missing", "fallback") == "fallback");
    CHECK(root.where.file == "cube.scn");
    CHECK(root.where.line == 2);
    REQUIRE(root.children.size() == 2);
    CHECK(root.children[0].tag == "EulerImplicitSolver");
    CHECK(root.children[0].where.line == 4);
    const io::SceneElement* cube = child(root, "Node", "cube");
    REQUIRE(cube);
    CHECK(cube->where.line == 5);
    REQUIRE(cube->children.size() == 1);
    CHECK(cube->children[0].where.line == 6);
    CHECK(cube->children[0].get("position") == "0 0 0  1 0 0");
    CHECK(cube->label() == "<Node name=\"cube\">");
}

TEST_CASE("malformed scenes are errors naming file, line and element", "[sim][io]") {
    SECTION("unclosed element") {
        const io::SceneError e =
            error_of([] { (void)io::read_scene_string("<Node>\n  <A>\n  <B/>\n</Node>\n", "bad.scn"); });
        CHECK(e.where().file == "bad.scn");
        CHECK(e.where().line >= 2);
        CHECK(std::string(e.what()).find("malformed XML") != std::string::npos);
    }
    SECTION("a root that is not a Node") {
        const io::SceneError e = error_of([] { (void)io::read_scene_string("\n<Scene/>", "x.scn"); });
        CHECK(e.where().line == 2);
        CHECK(e.element() == "<Scene>");
    }
    SECTION("text inside an element") {
        const io::SceneError e =
            error_of([] { (void)io::read_scene_string("<Node>\n<MechanicalObject>1 2 3</MechanicalObject></Node>", "t.scn"); });
        CHECK(e.element() == "<MechanicalObject>");
        CHECK(e.where().line == 2);
        CHECK(std::string(e.what()).find("'1 2 3'") != std::string::npos);
    }
    SECTION("an attribute given twice") {
        const io::SceneError e =
            error_of([] { (void)io::read_scene_string("<Node>\n <UniformMass totalMass=\"1\" totalMass=\"2\"/></Node>", "d.scn"); });
        CHECK(e.where().line == 2);
        CHECK(std::string(e.what()).find("totalMass") != std::string::npos);
    }
    SECTION("a missing scene file") {
        const io::SceneError e = error_of([] { (void)io::read_scene_file("/nonexistent/settee/scene.scn"); });
        CHECK(e.where().file == "/nonexistent/settee/scene.scn");
    }
    SECTION("the message is compiler-like") {
        const io::SceneError e = error_of([] { (void)io::read_scene_string("<Node>\n<A>x</A></Node>", "m.scn"); });
        CHECK(std::string(e.what()).rfind("m.scn:2: <A>: unexpected text", 0) == 0);
    }
}

TEST_CASE("include inlines a file, renames its root and overrides attributes it has", "[sim][io]") {
    ScratchDir dir;
    dir.write("Objects/Body.xml",
              "<Node name=\"Body\">\n"
              "  <MeshOBJLoader name=\"loader\" filename=\"mesh/x.obj\"/>\n"
              "  <MechanicalObject src=\"@loader\" dx=\"0\" rx=\"0\"/>\n"
              "  <UniformMass totalMass=\"5\"/>\n"
              "  <Node name=\"Visu\"><OglModel name=\"v\" dx=\"0\"/></Node>\n"
              "</Node>\n");
    const auto scene = dir.write("scene.scn",
                                 "<Node name=\"root\">\n"
                                 "  <include name=\"A\" href=\"Objects/Body.xml\" dx=\"2.5\" rx=\"90\"/>\n"
                                 "  <include name=\"B\" href=\"Objects/Body.xml\" dx=\"5\"/>\n"
                                 "</Node>\n");
    const io::SceneDocument doc = io::read_scene_file(scene);
    REQUIRE(doc.root.children.size() == 2);
    const io::SceneElement& a = doc.root.children[0];
    const io::SceneElement& b = doc.root.children[1];
    CHECK(a.get("name") == "A");
    CHECK(b.get("name") == "B");
    // The included tree keeps its own names (links such as src="@loader" must still resolve).
    CHECK(child(a, "MeshOBJLoader", "loader"));
    const io::SceneElement* mo = child(a, "MechanicalObject");
    REQUIRE(mo);
    CHECK(mo->get("dx") == "2.5");
    CHECK(mo->get("rx") == "90");
    CHECK(mo->get("src") == "@loader");
    const io::SceneElement* visu = child(a, "Node", "Visu");
    REQUIRE(visu);
    CHECK(visu->children.at(0).get("dx") == "2.5");
    CHECK(visu->children.at(0).find("rx") == nullptr);  // only attributes the element already has
    CHECK(child(a, "UniformMass")->find("dx") == nullptr);
    CHECK(child(b, "MechanicalObject")->get("dx") == "5");
    CHECK(child(b, "MechanicalObject")->get("rx") == "0");
    // Locations point into the included file.
    CHECK(mo->where.file.find("Body.xml") != std::string::npos);
    CHECK(mo->where.line == 3);
    CHECK(doc.included.size() == 2);
}

TEST_CASE("include errors name the include element", "[sim][io]") {
    ScratchDir dir;
    SECTION("missing href") {
        const auto s = dir.write("s.scn", "<Node>\n<include name=\"x\"/></Node>");
        const io::SceneError e = error_of([&] { (void)io::read_scene_file(s); });
        CHECK(e.where().line == 2);
        CHECK(e.element() == "<include name=\"x\">");
    }
    SECTION("missing file, with where it looked") {
        const auto s = dir.write("s.scn", "<Node>\n\n<include href=\"Objects/None.xml\"/></Node>");
        const io::SceneError e = error_of([&] { (void)io::read_scene_file(s, io::DataPath({"/nonexistent-root"})); });
        CHECK(e.where().line == 3);
        CHECK(e.message().find("Objects/None.xml") != std::string::npos);
        CHECK(e.message().find("/nonexistent-root") != std::string::npos);
    }
    SECTION("a cycle") {
        dir.write("a.xml", "<Node name=\"a\">\n<include href=\"b.xml\"/></Node>");
        dir.write("b.xml", "<Node name=\"b\">\n\n<include href=\"a.xml\"/></Node>");
        const auto s = dir.write("s.scn", "<Node><include href=\"a.xml\"/></Node>");
        const io::SceneError e = error_of([&] { (void)io::read_scene_file(s); });
        CHECK(e.message().find("cycle") != std::string::npos);
        CHECK(e.where().file.find("b.xml") != std::string::npos);
        CHECK(e.where().line == 3);
    }
    SECTION("malformed included file reports its own file and line") {
        dir.write("bad.xml", "<Node>\n<A>\n</Node>");
        const auto s = dir.write("s.scn", "<Node><include href=\"bad.xml\"/></Node>");
        const io::SceneError e = error_of([&] { (void)io::read_scene_file(s); });
        CHECK(e.where().file.find("bad.xml") != std::string::npos);
        CHECK(e.where().line >= 2);
    }
}

TEST_CASE("include files are found along the data path", "[sim][io]") {
    ScratchDir scene_dir, data_root;
    data_root.write("Objects/Thing.xml", "<Node name=\"Thing\"><UniformMass totalMass=\"2\"/></Node>");
    const auto s = scene_dir.write("s.scn", "<Node><include href=\"Objects/Thing.xml\"/></Node>");
    CHECK_THROWS_AS(io::read_scene_file(s), io::SceneError);
    const io::SceneDocument doc = io::read_scene_file(s, io::DataPath({data_root.path()}));
    REQUIRE(doc.root.children.size() == 1);
    CHECK(doc.root.children[0].get("name") == "Thing");
    // A file next to the scene wins over the data roots.
    scene_dir.write("Objects/Thing.xml", "<Node name=\"Local\"/>");
    CHECK(io::read_scene_file(s, io::DataPath({data_root.path()})).root.children[0].get("name") == "Local");
}

TEST_CASE("data path entries split on the platform separator", "[sim][io]") {
#ifdef _WIN32
    const auto parts = io::DataPath::split("a;;b;");
#else
    const auto parts = io::DataPath::split("a::b:");
#endif
    REQUIRE(parts.size() == 2);
    CHECK(parts[0] == "a");
    CHECK(parts[1] == "b");
}

TEST_CASE("SOFA's chainHybrid scene reads with its three includes", "[sim][io][sofa-data]") {
    const char* rel = "scenes/Demos/chainHybrid.scn";
    const auto file = settee::sim::test::sofa_data(rel);
    if (!file) {
        WARN(settee::sim::test::no_data(rel));
        return;
    }
    const io::SceneDocument doc = io::read_scene_file(*file, io::DataPath::from_environment());
    const io::SceneElement* chain = child(doc.root, "Node", "Chain");
    REQUIRE(chain);
    // The scene text includes TorusFEM.xml as "FEM" with dx="2.5", TorusSpring.xml as "Spring"
    // with dx="5" rx="90", TorusFFD.xml as "FFD" with dx="7.5".
    const io::SceneElement* fem = child(*chain, "Node", "FEM");
    const io::SceneElement* spring = child(*chain, "Node", "Spring");
    const io::SceneElement* ffd = child(*chain, "Node", "FFD");
    REQUIRE(fem);
    REQUIRE(spring);
    REQUIRE(ffd);
    const io::SceneElement* fem_mo = child(*fem, "MechanicalObject");
    REQUIRE(fem_mo);
    CHECK(fem_mo->get("dx") == "2.5");
    CHECK(child(*fem, "TetrahedronFEMForceField", "FEM"));
    CHECK(child(*fem, "MeshGmshLoader", "meshLoader"));
    CHECK(doc.included.size() >= 3);
}

TEST_CASE("every SOFA example scene in the data folder parses", "[sim][io][sofa-data]") {
    const auto demos = settee::sim::test::sofa_data("scenes/Demos/chainAll.scn");
    if (!demos) {
        WARN(settee::sim::test::no_data("scenes/Demos/chainAll.scn"));
        return;
    }
    const std::filesystem::path scenes = demos->parent_path().parent_path();
    int parsed = 0;
    for (const auto& entry : std::filesystem::recursive_directory_iterator(scenes)) {
        if (entry.path().extension() != ".scn") continue;
        INFO(entry.path().string());
        const io::SceneDocument doc = io::read_scene_file(entry.path(), io::DataPath::from_environment());
        CHECK(doc.root.is_node());
        ++parsed;
    }
    CHECK(parsed >= 5);
}
