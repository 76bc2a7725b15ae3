// settee/sim/simulation/state_recorder.hpp — writes the states of a scene in SOFA's regression
// format while it runs: one file per mechanical object that has an ODE solver in its context
// (mapped states included), named `<k>_<object name>.txt` (`.txt.gz` when asked), k being its
// index in depth-first scene order among those objects, as SOFA numbers its regression files.
// Without mapped states (`mapped` false: `settee run --state-mapped 0`) only the states no
// mapping outputs are written, numbered among themselves, as SOFA's regression list does for
// some scenes.
//
//   StateRecorder rec(scene, "out/");
//   for (int i = 0; i < steps; ++i) { rec.record(sim.time()); sim.step(exec); }
#pragma once

#include <filesystem>
#include <vector>

#include "settee/sim/core/scene.hpp"
#include "settee/sim/io/state_file.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"

namespace settee::sim {

class StateRecorder {
public:
    /// Creates `folder` if needed and one file per recorded state. Throws std::runtime_error
    /// naming a file that cannot be created.
    StateRecorder(Scene& scene, const std::filesystem::path& folder, bool gzip = false, bool mapped = true);

    /// Appends the current X and V of every recorded state at time `t`.
    void record(double t);

    /// The recorded states, in file order.
    [[nodiscard]] const std::vector<BaseMechanicalState*>& states() const noexcept { return states_; }
    [[nodiscard]] std::vector<std::filesystem::path> files() const;

private:
    std::vector<BaseMechanicalState*> states_;
    std::vector<io::StateWriter> writers_;
    std::vector<double> x_, v_;
};

/// The states StateRecorder writes: those with an ODE solver in their context, depth first;
/// without the outputs of mappings unless `mapped`, and never the contact nodes' states.
[[nodiscard]] std::vector<BaseMechanicalState*> solved_states(Scene& scene, bool mapped = true);

}  // namespace settee::sim
