// settee/sim/io/scene_file.hpp — a SOFA `.scn` file read into a tree of elements, every element
// and attribute with the file and line it came from; `<include>` already inlined.
//
// This is the syntax level only: which components exist and what their fields mean is the scene
// builder's business. What is decided here:
// - The root element is `<Node>`. Each child element is a `<Node>` or an object whose tag is a
//   component class name; attributes are strings (vectors are space-separated numbers).
// - `<include href="Objects/TorusFEM.xml" name="FEM" dx="2.5"/>` is replaced by the root element
//   of the included file. `name` renames that root only (the included tree's own links, such as
//   `src="@meshLoader"`, keep working); every other attribute overrides the attribute of the same
//   name on every element of the included tree that already has it (SOFA's rule). Includes nest;
//   a file that includes itself, directly or not, is an error.
// - Relative `href`s resolve next to the including file, then along the DataPath.
// - Comments and processing instructions are dropped. Text inside elements is an error (SOFA
//   scenes have none; it is more likely a typo than data).
//
//   io::SceneDocument doc = io::read_scene_file("scenes/cube.scn", io::DataPath::from_environment());
//   for (const io::SceneElement& e : doc.root.children) std::cout << e.tag << ' ' << e.where.to_string() << '\n';
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "settee/sim/io/data_path.hpp"
#include "settee/sim/io/scene_error.hpp"

namespace settee::sim::io {

/// One attribute as written: `name="value"`.
struct SceneAttribute {
    std::string name;
    std::string value;
};

/// One XML element of a scene with its location (the file it was written in, which for an
/// included element is the included file).
struct SceneElement {
    std::string tag;
    std::vector<SceneAttribute> attributes;
    std::vector<SceneElement> children;
    SourceLocation where;

    /// The attribute `name`, or nullptr.
    [[nodiscard]] const SceneAttribute* find(std::string_view name) const noexcept;
    /// The value of `name`, or `fallback`.
    [[nodiscard]] std::string_view get(std::string_view name, std::string_view fallback = {}) const noexcept;
    /// Sets (or adds) an attribute.
    void set(std::string_view name, std::string_view value);
    /// True for `<Node>` (a child node of the scene graph), false for an object.
    [[nodiscard]] bool is_node() const noexcept { return tag == "Node"; }
    /// `<Tag name="...">` (or `<Tag>`): how messages name this element.
    [[nodiscard]] std::string label() const;
    /// SceneError at this element.
    [[nodiscard]] SceneError error(const std::string& message) const { return SceneError(where, label(), message); }
    /// Diagnostic at this element.
    [[nodiscard]] Diagnostic warning(const std::string& message) const { return Diagnostic{where, label(), message}; }
};

/// A whole scene file.
struct SceneDocument {
    SceneElement root;             ///< the root `<Node>`
    std::filesystem::path file;    ///< the scene file as given (empty for a string)
    std::filesystem::path folder;  ///< where its relative file names start
    std::vector<std::filesystem::path> included;  ///< every file inlined by <include>, in order
};

/// Reads and parses `file`, inlining includes. Throws SceneError (file, line, element) for a
/// missing or unreadable file, malformed XML, a root that is not `<Node>`, text content, an
/// `<include>` without `href`, a missing or cyclic include.
[[nodiscard]] SceneDocument read_scene_file(const std::filesystem::path& file, const DataPath& data_path = {});

/// The same from text in memory. `name` is the file name messages use; `folder` is where
/// relative includes and file names start.
[[nodiscard]] SceneDocument read_scene_string(std::string_view text, std::string_view name = "<string>",
                                              const std::filesystem::path& folder = {},
                                              const DataPath& data_path = {});

}  // namespace settee::sim::io
