// OBJ and Gmsh mesh readers (mesh_file.hpp). Both work on the whole file in memory, line by line,
// so every error knows its line.
#include "settee/sim/io/mesh_file.hpp"

#include <charconv>
#include <fstream>
#include <iterator>
#include <string>
#include <system_error>
#include <unordered_map>

namespace settee::sim::io {

namespace fs = std::filesystem;

namespace {

/// Lines of a text with their numbers; tokens of the current line.
class LineReader {
public:
    LineReader(std::string_view text, std::string_view name) : rest_(text), name_(name) {}

    /// Next non-empty line (trimmed); false at the end.
    bool next() {
        while (!rest_.empty()) {
            const std::size_t nl = rest_.find('\n');
            line_ = rest_.substr(0, nl);
            rest_.remove_prefix(nl == std::string_view::npos ? rest_.size() : nl + 1);
            ++number_;
            while (!line_.empty() && is_space(line_.back())) line_.remove_suffix(1);
            while (!line_.empty() && is_space(line_.front())) line_.remove_prefix(1);
            if (!line_.empty()) return true;
        }
        return false;
    }
    /// Next token of the current line; empty at its end.
    std::string_view token() {
        while (!line_.empty() && is_space(line_.front())) line_.remove_prefix(1);
        std::size_t n = 0;
        while (n < line_.size() && !is_space(line_[n])) ++n;
        const std::string_view t = line_.substr(0, n);
        line_.remove_prefix(n);
        return t;
    }
    [[nodiscard]] std::string_view rest_of_line() const noexcept { return line_; }

    double number(std::string_view what) {
        const std::string_view t = token();
        double v = 0;
        const auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
        if (t.empty() || ec != std::errc() || p != t.data() + t.size())
            fail(std::string(what) + ": '" + std::string(t) + "' is not a number");
        return v;
    }
    long long integer(std::string_view what) {
        const std::string_view t = token();
        long long v = 0;
        const auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
        if (t.empty() || ec != std::errc() || p != t.data() + t.size())
            fail(std::string(what) + ": '" + std::string(t) + "' is not an integer");
        return v;
    }
    [[noreturn]] void fail(const std::string& message) const { throw SceneError(where(), "", message); }
    [[nodiscard]] SourceLocation where() const { return {std::string(name_), number_}; }
    [[nodiscard]] Diagnostic warning(const std::string& message) const { return {where(), "", message}; }

private:
    static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r'; }
    std::string_view rest_, line_;
    std::string_view name_;
    int number_ = 0;
};

std::string read_all(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw SceneError({file.string(), 0}, "", "cannot open mesh file");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) throw SceneError({file.string(), 0}, "", "error reading mesh file");
    return text;
}

// ---- OBJ -------------------------------------------------------------------------------------

std::uint32_t obj_index(LineReader& r, std::string_view tok, std::size_t vertices) {
    const std::string_view first = tok.substr(0, tok.find('/'));
    long long i = 0;
    const auto [p, ec] = std::from_chars(first.data(), first.data() + first.size(), i);
    if (first.empty() || ec != std::errc() || p != first.data() + first.size())
        r.fail("'" + std::string(tok) + "' is not a vertex index");
    const long long n = static_cast<long long>(vertices);
    const long long k = i > 0 ? i - 1 : n + i;  // negative: relative to the last vertex so far
    if (i == 0 || k < 0 || k >= n)
        r.fail("vertex index " + std::to_string(i) + " out of range (" + std::to_string(n) + " vertices so far)");
    return static_cast<std::uint32_t>(k);
}

// ---- Gmsh ------------------------------------------------------------------------------------

struct GmshElements {
    LineReader& r;
    MeshData& m;
    const std::unordered_map<long long, std::uint32_t>& ids;
    std::size_t skipped[64] = {};

    std::uint32_t node(long long id) {
        const auto it = ids.find(id);
        if (it == ids.end()) r.fail("element refers to node " + std::to_string(id) + ", which is not defined");
        return it->second;
    }
    template <std::size_t N>
    std::array<std::uint32_t, N> nodes() {
        std::array<std::uint32_t, N> a{};
        for (std::size_t i = 0; i < N; ++i) a[i] = node(r.integer("element node"));
        return a;
    }
    /// Reads the node list of one element of `type` with `count` nodes (v1 gives the count).
    void add(long long type, long long count) {
        const auto expect = [&](long long n) {
            if (count >= 0 && count != n)
                r.fail("element type " + std::to_string(type) + " has " + std::to_string(n) + " nodes, the file says " +
                       std::to_string(count));
        };
        switch (type) {
        case 15: expect(1); (void)nodes<1>(); break;
        case 1: expect(2); m.edges.push_back(nodes<2>()); break;
        case 2: expect(3); m.triangles.push_back(nodes<3>()); break;
        case 3: expect(4); m.quads.push_back(nodes<4>()); break;
        case 4: expect(4); m.tetrahedra.push_back(nodes<4>()); break;
        case 5: expect(8); m.hexahedra.push_back(nodes<8>()); break;
        default: ++skipped[type >= 0 && type < 64 ? type : 0]; break;
        }
    }
};

void read_gmsh_nodes(LineReader& r, MeshData& m, std::unordered_map<long long, std::uint32_t>& ids,
                     std::string_view end_tag) {
    if (!r.next()) r.fail("missing node count");
    const long long n = r.integer("node count");
    if (n < 0) r.fail("negative node count");
    m.positions.reserve(static_cast<std::size_t>(n));
    for (long long i = 0; i < n; ++i) {
        if (!r.next()) r.fail("file ends inside the node list");
        const long long id = r.integer("node id");
        Eigen::Vector3d p;
        for (int k = 0; k < 3; ++k) p[k] = r.number("node coordinate");
        if (!ids.emplace(id, static_cast<std::uint32_t>(m.positions.size())).second)
            r.fail("node " + std::to_string(id) + " defined twice");
        m.positions.push_back(p);
    }
    if (!r.next() || r.token() != end_tag) r.fail("expected " + std::string(end_tag));
}

}  // namespace

MeshData parse_obj(std::string_view text, std::string_view name) {
    MeshData m;
    LineReader r(text, name);
    bool warned_other = false;
    while (r.next()) {
        const std::string_view key = r.token();
        if (key.starts_with("#")) continue;
        if (key == "v") {
            Eigen::Vector3d p;
            for (int k = 0; k < 3; ++k) p[k] = r.number("vertex coordinate");
            m.positions.push_back(p);
        } else if (key == "f") {
            std::vector<std::uint32_t> f;
            for (std::string_view t = r.token(); !t.empty(); t = r.token()) f.push_back(obj_index(r, t, m.positions.size()));
            if (f.size() < 3) r.fail("a face needs at least 3 vertices");
            if (f.size() == 3)
                m.triangles.push_back({f[0], f[1], f[2]});
            else if (f.size() == 4)
                m.quads.push_back({f[0], f[1], f[2], f[3]});
            else
                for (std::size_t i = 1; i + 1 < f.size(); ++i) m.triangles.push_back({f[0], f[i], f[i + 1]});
        } else if (key == "l") {
            std::vector<std::uint32_t> l;
            for (std::string_view t = r.token(); !t.empty(); t = r.token()) l.push_back(obj_index(r, t, m.positions.size()));
            if (l.size() < 2) r.fail("a line needs at least 2 vertices");
            for (std::size_t i = 0; i + 1 < l.size(); ++i) m.edges.push_back({l[i], l[i + 1]});
        } else if (key == "vt" || key == "vn" || key == "g" || key == "o" || key == "s" || key == "usemtl" ||
                   key == "mtllib") {
            continue;  // texture coordinates, normals, groups, smoothing, materials: not needed
        } else if (!warned_other) {
            m.warnings.push_back(r.warning("OBJ directive '" + std::string(key) + "' ignored"));
            warned_other = true;
        }
    }
    return m;
}

MeshData parse_gmsh(std::string_view text, std::string_view name) {
    MeshData m;
    LineReader r(text, name);
    std::unordered_map<long long, std::uint32_t> ids;
    bool have_nodes = false, have_elements = false;
    GmshElements el{r, m, ids};
    while (r.next()) {
        const std::string_view tag = r.token();
        if (tag == "$MeshFormat") {
            if (!r.next()) r.fail("missing format line");
            const std::string_view version = r.token();
            const long long file_type = r.integer("file type");
            if (!version.starts_with("2")) r.fail("Gmsh format " + std::string(version) + " is not supported (v1 and ASCII v2 are)");
            if (file_type != 0) r.fail("binary Gmsh files are not supported (save as ASCII)");
            if (!r.next() || r.token() != "$EndMeshFormat") r.fail("expected $EndMeshFormat");
        } else if (tag == "$NOD" || tag == "$Nodes") {
            read_gmsh_nodes(r, m, ids, tag == "$NOD" ? "$ENDNOD" : "$EndNodes");
            have_nodes = true;
        } else if (tag == "$ELM" || tag == "$Elements") {
            if (!have_nodes) r.fail("elements before nodes");
            const bool v1 = tag == "$ELM";
            if (!r.next()) r.fail("missing element count");
            const long long n = r.integer("element count");
            for (long long i = 0; i < n; ++i) {
                if (!r.next()) r.fail("file ends inside the element list");
                (void)r.integer("element id");
                const long long type = r.integer("element type");
                if (v1) {
                    (void)r.integer("physical region");
                    (void)r.integer("elementary region");
                    el.add(type, r.integer("node count"));
                } else {
                    const long long tags = r.integer("tag count");
                    for (long long t = 0; t < tags; ++t) (void)r.integer("tag");
                    el.add(type, -1);
                }
            }
            if (!r.next() || r.token() != (v1 ? "$ENDELM" : "$EndElements"))
                r.fail(std::string("expected ") + (v1 ? "$ENDELM" : "$EndElements"));
            have_elements = true;
        } else if (tag.starts_with("$")) {
            // Another section ($PhysicalNames, $NodeData, ...): skip to its end.
            const std::string end = "$End" + std::string(tag.substr(1));
            while (r.next())
                if (r.token() == end) break;
        } else {
            r.fail("unexpected '" + std::string(tag) + "' outside a section");
        }
    }
    if (!have_nodes) r.fail("no node section ($NOD or $Nodes)");
    if (!have_elements) m.warnings.push_back(r.warning("no element section"));
    for (std::size_t t = 0; t < 64; ++t)
        if (el.skipped[t])
            m.warnings.push_back({{std::string(name), 0}, "",
                                  std::to_string(el.skipped[t]) + " elements of Gmsh type " + std::to_string(t) +
                                      " skipped (not supported)"});
    return m;
}

MeshData read_obj_file(const fs::path& file) { return parse_obj(read_all(file), file.string()); }
MeshData read_gmsh_file(const fs::path& file) { return parse_gmsh(read_all(file), file.string()); }

MeshData read_mesh_file(const fs::path& file) {
    const std::string ext = file.extension().string();
    if (ext == ".obj" || ext == ".OBJ") return read_obj_file(file);
    if (ext == ".msh" || ext == ".MSH") return read_gmsh_file(file);
    throw SceneError({file.string(), 0}, "", "unknown mesh format '" + ext + "' (.obj and .msh are read)");
}

}  // namespace settee::sim::io
