// Reading SOFA scene files into SceneElement trees (scene_file.hpp), with pugixml.
//
// pugixml gives each node its byte offset in the parsed buffer (offset_debug); the reader keeps
// the buffer's line starts to turn offsets into line numbers. Includes are read recursively with
// the chain of files being read, which is how a cycle is detected.
#include "settee/sim/io/scene_file.hpp"

#include <algorithm>
#include <fstream>
#include <iterator>
#include <sstream>
#include <system_error>
#include <utility>

#include <pugixml.hpp>

namespace settee::sim::io {

namespace fs = std::filesystem;

// ---- SceneElement --------------------------------------------------------------------------

const SceneAttribute* SceneElement::find(std::string_view name) const noexcept {
    for (const SceneAttribute& a : attributes)
        if (a.name == name) return &a;
    return nullptr;
}

std::string_view SceneElement::get(std::string_view name, std::string_view fallback) const noexcept {
    const SceneAttribute* a = find(name);
    return a ? std::string_view(a->value) : fallback;
}

void SceneElement::set(std::string_view name, std::string_view value) {
    for (SceneAttribute& a : attributes)
        if (a.name == name) {
            a.value = std::string(value);
            return;
        }
    attributes.push_back({std::string(name), std::string(value)});
}

std::string SceneElement::label() const {
    std::string out = "<" + tag;
    if (const SceneAttribute* n = find("name")) out += " name=\"" + n->value + "\"";
    return out + ">";
}

namespace {

/// Byte offset -> line number for one buffer.
class LineTable {
public:
    explicit LineTable(std::string_view text) {
        starts_.push_back(0);
        for (std::size_t i = 0; i < text.size(); ++i)
            if (text[i] == '\n') starts_.push_back(i + 1);
    }
    [[nodiscard]] int line(std::ptrdiff_t offset) const {
        if (offset < 0) return 0;
        const auto it = std::upper_bound(starts_.begin(), starts_.end(), static_cast<std::size_t>(offset));
        return static_cast<int>(it - starts_.begin());
    }

private:
    std::vector<std::size_t> starts_;
};

struct Reader {
    const DataPath& data_path;
    std::vector<fs::path> chain;  // files being read, outermost first (cycle detection)
    std::vector<fs::path> included;

    SceneElement read_text(std::string_view text, const std::string& name, const fs::path& folder);
    SceneElement read_file(const fs::path& file, const SourceLocation& from, const std::string& from_element);
    SceneElement convert(const pugi::xml_node& node, const LineTable& lines, const std::string& name,
                         const fs::path& folder);
    SceneElement include(const SceneElement& inc, const fs::path& folder);
};

void apply_override(SceneElement& e, const SceneAttribute& a) {
    for (SceneAttribute& own : e.attributes)
        if (own.name == a.name) own.value = a.value;
    for (SceneElement& c : e.children) apply_override(c, a);
}

SceneElement Reader::include(const SceneElement& inc, const fs::path& folder) {
    const SceneAttribute* href = inc.find("href");
    if (!href || href->value.empty()) throw inc.error("<include> needs an href attribute");
    const std::optional<fs::path> file = data_path.resolve(href->value, folder);
    if (!file)
        throw inc.error("included file '" + href->value + "' not found; looked in " + data_path.describe(folder));
    SceneElement root = read_file(*file, inc.where, inc.label());
    for (const SceneAttribute& a : inc.attributes) {
        if (a.name == "href") continue;
        if (a.name == "name")
            root.set("name", a.value);
        else
            apply_override(root, a);
    }
    return root;
}

SceneElement Reader::convert(const pugi::xml_node& node, const LineTable& lines, const std::string& name,
                             const fs::path& folder) {
    SceneElement e;
    e.tag = node.name();
    e.where = SourceLocation{name, lines.line(node.offset_debug())};
    for (const pugi::xml_attribute& a : node.attributes()) {
        if (e.find(a.name())) throw e.error(std::string("attribute '") + a.name() + "' given twice");
        e.attributes.push_back({a.name(), a.value()});
    }
    for (const pugi::xml_node& c : node.children()) {
        switch (c.type()) {
        case pugi::node_element: {
            SceneElement child = convert(c, lines, name, folder);
            if (child.tag == "include")
                e.children.push_back(include(child, folder));
            else
                e.children.push_back(std::move(child));
            break;
        }
        case pugi::node_pcdata:
        case pugi::node_cdata: {
            std::string text = c.value();
            const SourceLocation at{name, lines.line(c.offset_debug())};
            text.erase(0, text.find_first_not_of(" \t\r\n"));
            throw SceneError(at, e.label(), "unexpected text '" + text.substr(0, 40) + "' inside the element");
        }
        default:
            break;  // comments, processing instructions, declarations
        }
    }
    return e;
}

SceneElement Reader::read_text(std::string_view text, const std::string& name, const fs::path& folder) {
    pugi::xml_document doc;
    // parse_default: elements, attributes, text; no comments, no whitespace-only text.
    const pugi::xml_parse_result parsed =
        doc.load_buffer(text.data(), text.size(), pugi::parse_default, pugi::encoding_utf8);
    const LineTable lines(text);
    if (!parsed) throw SceneError({name, lines.line(parsed.offset)}, "", std::string("malformed XML: ") + parsed.description());
    const pugi::xml_node root = doc.document_element();
    if (!root) throw SceneError({name, 0}, "", "no root element");
    SceneElement e = convert(root, lines, name, folder);
    if (e.tag == "include") e = include(e, folder);
    return e;
}

SceneElement Reader::read_file(const fs::path& file, const SourceLocation& from, const std::string& from_element) {
    std::error_code ec;
    fs::path canonical = fs::weakly_canonical(file, ec);
    if (ec) canonical = file;
    for (const fs::path& open : chain)
        if (open == canonical) throw SceneError(from, from_element, "include cycle: '" + file.string() + "' is already being read");
    std::ifstream in(file, std::ios::binary);
    if (!in) throw SceneError(from, from_element, "cannot open '" + file.string() + "'");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) throw SceneError(from, from_element, "error reading '" + file.string() + "'");
    if (!chain.empty()) included.push_back(file);
    chain.push_back(canonical);
    SceneElement root = read_text(text, file.string(), file.parent_path());
    chain.pop_back();
    return root;
}

void check_root(const SceneElement& root) {
    if (!root.is_node()) throw root.error("the root element of a scene must be <Node>");
}

}  // namespace

SceneDocument read_scene_file(const fs::path& file, const DataPath& data_path) {
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) throw SceneError({file.string(), 0}, "", "scene file not found");
    Reader r{data_path, {}, {}};
    SceneDocument doc;
    doc.root = r.read_file(file, {file.string(), 0}, "");
    check_root(doc.root);
    doc.file = file;
    doc.folder = file.parent_path();
    doc.included = std::move(r.included);
    return doc;
}

SceneDocument read_scene_string(std::string_view text, std::string_view name, const fs::path& folder,
                                const DataPath& data_path) {
    Reader r{data_path, {}, {}};
    SceneDocument doc;
    doc.root = r.read_text(text, std::string(name), folder);
    check_root(doc.root);
    doc.folder = folder;
    doc.included = std::move(r.included);
    return doc;
}

}  // namespace settee::sim::io
