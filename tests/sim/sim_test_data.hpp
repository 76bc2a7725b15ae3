// Helpers of the sim tests: SOFA's example data (SETTEE_DATA_PATH) and scratch files.
#pragma once

#include <catch2/catch.hpp>

#include <filesystem>
#include <functional>
#include <fstream>
#include <optional>
#include <random>
#include <string>
#include <string_view>

#include "settee/sim/io/data_path.hpp"
#include "settee/sim/io/scene_error.hpp"

namespace settee::sim::test {

/// `relative` (e.g. "scenes/Demos/chainHybrid.scn") along SETTEE_DATA_PATH, or nullopt.
inline std::optional<std::filesystem::path> sofa_data(std::string_view relative) {
    return io::DataPath::from_environment().resolve(relative, {});
}

/// The message tests print when SOFA's data is absent.
inline std::string no_data(std::string_view relative) {
    return "skipped: " + std::string(relative) +
           " not found along SETTEE_DATA_PATH (set it to <sofa-data>:<sofa-data>/scenes)";
}

/// The SceneError `f` throws (fails the test when it throws nothing).
inline io::SceneError error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const io::SceneError& e) {
        return e;
    }
    FAIL("no SceneError thrown");
    throw;  // unreachable: FAIL throws
}

/// A fresh folder under the system temp directory, removed with the object.
class ScratchDir {
public:
    ScratchDir() {
        std::random_device rd;
        path_ = std::filesystem::temp_directory_path() / ("settee-sim-test-" + std::to_string(rd()) + std::to_string(rd()));
        std::filesystem::create_directories(path_);
    }
    ~ScratchDir() {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    ScratchDir(const ScratchDir&) = delete;
    ScratchDir& operator=(const ScratchDir&) = delete;

    [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }
    /// Writes `text` to `name` (sub-folders created) and returns its path.
    std::filesystem::path write(const std::string& name, std::string_view text) const {
        const std::filesystem::path p = path_ / name;
        std::filesystem::create_directories(p.parent_path());
        std::ofstream(p, std::ios::binary) << text;
        return p;
    }

private:
    std::filesystem::path path_;
};

}  // namespace settee::sim::test
