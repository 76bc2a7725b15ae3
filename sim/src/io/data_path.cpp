// Data roots for relative file names (data_path.hpp).
#include "settee/sim/io/data_path.hpp"

#include <cstdlib>
#include <system_error>

namespace settee::sim::io {

namespace fs = std::filesystem;

namespace {

#ifdef _WIN32
constexpr char kSeparator = ';';
#else
constexpr char kSeparator = ':';
#endif

bool is_file(const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec);
}

}  // namespace

std::vector<fs::path> DataPath::split(std::string_view list) {
    std::vector<fs::path> out;
    while (!list.empty()) {
        const std::size_t cut = list.find(kSeparator);
        const std::string_view part = list.substr(0, cut);
        if (!part.empty()) out.emplace_back(std::string(part));
        if (cut == std::string_view::npos) break;
        list.remove_prefix(cut + 1);
    }
    return out;
}

DataPath DataPath::from_environment(std::vector<fs::path> extra) {
    if (const char* env = std::getenv("SETTEE_DATA_PATH"))  // NOLINT(concurrency-mt-unsafe): read once
        for (fs::path& p : split(env)) extra.push_back(std::move(p));
    return DataPath(std::move(extra));
}

std::optional<fs::path> DataPath::resolve(std::string_view name, const fs::path& next_to) const {
    const fs::path rel{std::string(name)};
    if (rel.empty()) return std::nullopt;
    if (rel.is_absolute()) return is_file(rel) ? std::optional<fs::path>(rel) : std::nullopt;
    if (const fs::path here = next_to / rel; is_file(here)) return here.lexically_normal();
    for (const fs::path& root : roots_)
        if (const fs::path there = root / rel; is_file(there)) return there.lexically_normal();
    return std::nullopt;
}

std::string DataPath::describe(const fs::path& next_to) const {
    std::string out = (next_to.empty() ? fs::path(".") : next_to).string() + " (next to the scene)";
    for (const fs::path& root : roots_) out += ", " + root.string();
    if (roots_.empty()) out += "; no data roots (--data-path, SETTEE_DATA_PATH)";
    return out;
}

}  // namespace settee::sim::io
