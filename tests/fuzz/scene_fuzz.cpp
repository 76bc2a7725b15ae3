// tests/fuzz/scene_fuzz.cpp — the scene reader under fuzzing: any input must either build a
// scene (and its step graph) or be refused with a SceneError. Anything else (another exception,
// a crash, a sanitizer report, a hang) is a finding.
//
// Built two ways:
//   settee-scene-fuzz         libFuzzer (clang, the `fuzz` preset; scripts/test's fuzz phase)
//   settee-scene-fuzz-replay  a plain program that feeds it files: every finding saved under
//                             tests/fuzz/regressions/ and our scenes are replayed by ctest
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string_view>

#include "settee/sim/components.hpp"
#include "settee/sim/io/scene_builder.hpp"
#include "settee/sim/simulation/simulation.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace settee::sim;
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    try {
        const io::SceneDocument doc = io::read_scene_string(text, "fuzz.scn");
        Scene scene = io::build_scene(doc, default_factory());
        Simulation sim(scene);  // emits and compiles the step graph; runs nothing
    } catch (const io::SceneError&) {
        // refused with a located message: fine
    } catch (const std::exception& e) {
        std::fprintf(stderr, "scene_fuzz: unexpected %s: %s\n", typeid(e).name(), e.what());
        std::abort();
    }
    return 0;
}

#ifdef SETTEE_FUZZ_REPLAY
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

/// Replays every file given (folders: every file in them, recursively).
int main(int argc, char** argv) {
    std::vector<std::filesystem::path> files;
    for (int i = 1; i < argc; ++i) {
        const std::filesystem::path p = argv[i];
        if (std::filesystem::is_directory(p)) {
            for (const auto& e : std::filesystem::recursive_directory_iterator(p))
                if (e.is_regular_file()) files.push_back(e.path());
        } else {
            files.push_back(p);
        }
    }
    for (const auto& f : files) {
        std::ifstream in(f, std::ios::binary);
        const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    }
    std::printf("scene_fuzz replay: %zu inputs, no finding\n", files.size());
    return files.empty() ? 1 : 0;
}
#endif
