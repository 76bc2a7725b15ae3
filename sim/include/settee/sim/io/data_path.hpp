// settee/sim/io/data_path.hpp — where relative file names in a scene (meshes, includes, .rigid
// files) are looked up.
//
// SOFA resolves `filename="mesh/torus.obj"` next to the scene file first, then along its data
// roots (`share/`, `examples/`). settee does the same with an ordered list of roots: those given
// on the command line (`--data-path`) first, then the colon-separated SETTEE_DATA_PATH.
//
//   DataPath roots = DataPath::from_environment({"/opt/sofa/share"});
//   std::optional<std::filesystem::path> mesh = roots.resolve("mesh/torus.obj", scene_dir);
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace settee::sim::io {

/// An ordered list of data roots. Immutable once built; copy freely.
class DataPath {
public:
    DataPath() = default;
    explicit DataPath(std::vector<std::filesystem::path> roots) : roots_(std::move(roots)) {}

    /// `extra` roots first, then every non-empty entry of SETTEE_DATA_PATH (':'-separated; ';' on
    /// Windows). Reads the environment once, here.
    [[nodiscard]] static DataPath from_environment(std::vector<std::filesystem::path> extra = {});
    /// Splits a ':'-separated list (';' on Windows), skipping empty entries.
    [[nodiscard]] static std::vector<std::filesystem::path> split(std::string_view list);

    /// `name` as is when absolute, else the first existing of `next_to / name` and
    /// `root / name` for each root; nullopt when none exists.
    [[nodiscard]] std::optional<std::filesystem::path> resolve(std::string_view name,
                                                               const std::filesystem::path& next_to) const;

    [[nodiscard]] const std::vector<std::filesystem::path>& roots() const noexcept { return roots_; }
    /// "dir (next to the scene), root1, root2" for error messages.
    [[nodiscard]] std::string describe(const std::filesystem::path& next_to) const;

private:
    std::vector<std::filesystem::path> roots_;
};

}  // namespace settee::sim::io
