// Scene graph construction: factory, fields, warnings, errors, links, src, init order.
#include <catch2/catch.hpp>

#include <functional>
#include <string>
#include <vector>

#include "settee/sim/core/object_factory.hpp"
#include "settee/sim/core/scene.hpp"
#include "settee/sim/io/scene_builder.hpp"
#include "sim_test_data.hpp"

using namespace settee::sim;
using settee::sim::test::error_of;

namespace {

struct TestLoader : Object {
    Field<std::string> filename{*this, "filename", ""};
    Field<std::vector<Eigen::Vector3d>> position{*this, "position", {}};
    Field<std::vector<unsigned>> triangles{*this, "triangles", {}};
    void parsed(Scene&) override {
        // Stands in for reading a file: the positions are a function of the file name's length.
        const double n = static_cast<double>(filename->size());
        position.set({Eigen::Vector3d(n, 0, 0), Eigen::Vector3d(0, n, 0)});
        triangles.set({0, 1, 1});
    }
};

struct TestState : Object {
    Field<std::vector<Eigen::Vector3d>> position{*this, "position", {}};
    Field<std::vector<unsigned>> triangles{*this, "triangles", {}};
    Field<std::string> filename{*this, "filename", "mine"};
    Field<double> stiffness{*this, "stiffness", 100.0};
    Field<bool> fixed{*this, "fixed", false};
    Field<unsigned> count{*this, "count", 3};
    std::vector<std::string>* order = nullptr;  // init() logs its name here when set
    void init(Scene&) override {
        if (order) order->push_back(name());
    }
};

struct TestSpring : Object {
    Field<double> stiffness{*this, "stiffness", 5.0};
    std::vector<std::string>* order = nullptr;
    TestSpring() { stiffness.alias("ks"); }
    void init(Scene&) override {
        if (order) order->push_back(name());
    }
};

/// `order`, when given, receives the names of TestState and TestSpring objects as they init.
ObjectFactory test_factory(std::vector<std::string>* order = nullptr) {
    ObjectFactory f;
    f.add("TestLoader", [](const CreationContext&) { return std::make_unique<TestLoader>(); });
    f.add("TestState", [order](const CreationContext& c) -> std::unique_ptr<Object> {
        if (c.template_name == "Rigid3") return nullptr;  // a template this class lacks
        auto o = std::make_unique<TestState>();
        o->order = order;
        return o;
    });
    f.add("TestSpring", [order](const CreationContext&) {
        auto o = std::make_unique<TestSpring>();
        o->order = order;
        return o;
    });
    f.alias("OldSpring", "TestSpring");
    f.ignore("VisualStyle", "display only");
    return f;
}

Scene build_ordered(const char* text, std::vector<std::string>* order = nullptr) {
    return io::build_scene(io::read_scene_string(text, "t.scn"), test_factory(order));
}


}  // namespace

TEST_CASE("a scene is built from its document with fields, names and warnings", "[sim][scene]") {
    Scene s = build_ordered(
        "<Node name=\"root\" dt=\"0.005\" gravity=\"0 0 -10\" animate=\"1\">\n"  // 1
        "  <VisualStyle displayFlags=\"showAll\"/>\n"                           // 2
        "  <TestState stiffness=\"250\" fixed=\"true\" count=\"7\"/>\n"          // 3
        "  <TestState/>\n"                                                       // 4
        "  <Node name=\"child\">\n"                                              // 5
        "    <OldSpring name=\"s\" ks=\"12.5\" color=\"red\"/>\n"                // 6
        "  </Node>\n"
        "</Node>\n");
    CHECK(s.dt == 0.005);
    CHECK(s.gravity == Eigen::Vector3d(0, 0, -10));
    Node& root = s.root();
    REQUIRE(root.objects().size() == 2);  // VisualStyle skipped
    CHECK(root.objects()[0]->name() == "TestState");
    CHECK(root.objects()[1]->name() == "TestState1");
    auto* st = dynamic_cast<TestState*>(root.objects()[0]);
    REQUIRE(st);
    CHECK(*st->stiffness == 250);
    CHECK(*st->fixed);
    CHECK(*st->count == 7u);
    CHECK(st->stiffness.is_set());
    CHECK_FALSE(dynamic_cast<TestState*>(root.objects()[1])->stiffness.is_set());
    CHECK(st->where().line == 3);
    Node* child = root.child("child");
    REQUIRE(child);
    CHECK(child->path() == "/child");
    auto* spring = dynamic_cast<TestSpring*>(child->object("s"));
    REQUIRE(spring);
    CHECK(spring->class_name() == "TestSpring");
    CHECK(*spring->stiffness == 12.5);  // set through its old name
    // Warnings: the root's animate, the spring's color; each names file, line, element.
    REQUIRE(s.warnings().size() == 2);
    CHECK(s.warnings()[0].to_string().find("t.scn:1: <Node name=\"root\">: unused attribute 'animate'") == 0);
    CHECK(s.warnings()[1].where.line == 6);
    CHECK(s.warnings()[1].message.find("'color'") != std::string::npos);
}

TEST_CASE("scene errors name the file, line, element and attribute", "[sim][scene]") {
    SECTION("a value that does not parse") {
        const io::SceneError e = error_of([] { (void)build_ordered("<Node>\n\n  <TestState stiffness=\"stiff\"/></Node>"); });
        CHECK(e.where().line == 3);
        CHECK(e.element() == "<TestState>");
        CHECK(e.message().find("attribute 'stiffness'") != std::string::npos);
        CHECK(e.message().find("'stiff'") != std::string::npos);
    }
    SECTION("booleans, counts and vectors are checked") {
        CHECK_THROWS_AS(build_ordered("<Node><TestState fixed=\"yes\"/></Node>"), io::SceneError);
        CHECK_THROWS_AS(build_ordered("<Node><TestState count=\"-1\"/></Node>"), io::SceneError);
        CHECK_THROWS_AS(build_ordered("<Node><TestState count=\"1 2\"/></Node>"), io::SceneError);
        CHECK_THROWS_AS(build_ordered("<Node><TestState position=\"0 0 0 1\"/></Node>"), io::SceneError);
        CHECK_THROWS_AS(build_ordered("<Node><TestState stiffness=\"nan\"/></Node>"), io::SceneError);
        CHECK_THROWS_AS(build_ordered("<Node dt=\"0\"/>"), io::SceneError);
        CHECK_THROWS_AS(build_ordered("<Node gravity=\"0 -9.8\"/>"), io::SceneError);
    }
    SECTION("an unknown component, with the nearest names") {
        const io::SceneError e = error_of([] { (void)build_ordered("<Node>\n<TestSprin/></Node>"); });
        CHECK(e.where().line == 2);
        CHECK(e.message().find("unknown component 'TestSprin'") != std::string::npos);
        CHECK(e.message().find("'TestSpring'") != std::string::npos);
    }
    SECTION("an unsupported template") {
        const io::SceneError e = error_of([] { (void)build_ordered("<Node><TestState template=\"Rigid3\"/></Node>"); });
        CHECK(e.message().find("Rigid3") != std::string::npos);
    }
    SECTION("a src that names nothing") {
        const io::SceneError e = error_of([] { (void)build_ordered("<Node>\n<TestState src=\"@nowhere\"/></Node>"); });
        CHECK(e.where().line == 2);
        CHECK(e.message().find("@nowhere") != std::string::npos);
    }
}

TEST_CASE("src copies the loader's fields except filename and fields set explicitly", "[sim][scene]") {
    Scene s = build_ordered(
        "<Node>\n"
        "  <TestLoader name=\"loader\" filename=\"abcd.obj\"/>\n"
        "  <Node name=\"a\"><TestState name=\"st\" src=\"@loader\"/></Node>\n"
        "  <Node name=\"b\"><TestState name=\"st\" src=\"@../loader\" triangles=\"2 2 2\"/></Node>\n"
        "</Node>\n");
    auto* a = dynamic_cast<TestState*>(s.root().child("a")->object("st"));
    auto* b = dynamic_cast<TestState*>(s.root().child("b")->object("st"));
    REQUIRE(a);
    REQUIRE(b);
    // "abcd.obj" has 8 characters: TestLoader's positions are (8,0,0) and (0,8,0).
    REQUIRE(a->position->size() == 2);
    CHECK(a->position->at(0) == Eigen::Vector3d(8, 0, 0));
    CHECK(*a->triangles == std::vector<unsigned>{0, 1, 1});
    CHECK(*a->filename == "mine");
    CHECK(*b->triangles == std::vector<unsigned>{2, 2, 2});
    CHECK(b->position->size() == 2);
}

TEST_CASE("links resolve as in SOFA", "[sim][scene]") {
    Scene s = build_ordered(
        "<Node name=\"root\">\n"
        "  <TestState name=\"top\"/>\n"
        "  <Node name=\"A\">\n"
        "    <TestState name=\"a\"/>\n"
        "    <Node name=\"B\"><TestSpring name=\"b\"/></Node>\n"
        "  </Node>\n"
        "</Node>\n");
    Node& root = s.root();
    Node& a = *root.child("A");
    Node& b = *a.child("B");
    CHECK(s.resolve_link(b, "@b").object == b.object("b"));
    CHECK(s.resolve_link(b, "@a").object == a.object("a"));        // up the tree
    CHECK(s.resolve_link(b, "@top").object == root.object("top"));
    CHECK(s.resolve_link(b, "@./a").object == nullptr);            // this node only
    CHECK(s.resolve_link(b, "@../a").object == a.object("a"));
    CHECK(s.resolve_link(root, "@A/B/b").object == b.object("b"));
    CHECK(s.resolve_link(b, "@/A/a").object == a.object("a"));
    CHECK(s.resolve_link(b, "@..").node == &a);
    CHECK(s.resolve_link(b, "@../").node == &a);
    CHECK(s.resolve_link(b, "@.").node == &b);
    CHECK(s.resolve_link(root, "@A").node == &a);                  // a bare name falls back to a child node
    CHECK(s.resolve_link(root, "@A/").node == &a);
    CHECK(s.resolve_link(root, "@/").node == &root);
    const LinkTarget none = s.resolve_link(b, "@missing");
    CHECK((none.node == nullptr && none.object == nullptr));
    CHECK(s.resolve_link(root, "@../x").object == nullptr);        // above the root
    CHECK_THROWS_AS(s.resolve_link(root, "top"), std::invalid_argument);
    // Typed links: the right kind, the wrong kind, nothing.
    const Object& asker = *b.object("b");
    CHECK(&s.link<TestState>(asker, "object1", "@a") == a.object("a"));
    CHECK_THROWS_AS(s.link<TestSpring>(asker, "object1", "@a"), io::SceneError);
    CHECK_THROWS_AS(s.link<TestState>(asker, "object1", "@none"), io::SceneError);
}

TEST_CASE("init runs depth first, a node's objects before its children", "[sim][scene]") {
    // (All test components have the default init priority: element order within a node.)
    std::vector<std::string> order;
    Scene s = build_ordered(
        "<Node>\n"
        "  <Node name=\"A\"><TestState name=\"a1\"/><Node name=\"AA\"><TestSpring name=\"aa\"/></Node></Node>\n"
        "  <TestState name=\"r1\"/>\n"
        "  <Node name=\"B\"><TestSpring name=\"b1\"/></Node>\n"
        "  <TestSpring name=\"r2\"/>\n"
        "</Node>\n",
        &order);
    CHECK(order == std::vector<std::string>{"r1", "r2", "a1", "aa", "b1"});
    std::vector<std::string> listed;
    for (Object* o : s.objects_in_order()) listed.push_back(o->name());
    CHECK(listed == order);
}
