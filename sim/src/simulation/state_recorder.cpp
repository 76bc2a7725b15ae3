// StateRecorder (state_recorder.hpp).
#include "settee/sim/simulation/state_recorder.hpp"

#include "settee/sim/collision/contact_mapping.hpp"
#include "settee/sim/core/node.hpp"
#include "settee/sim/mechanics/behavior.hpp"
#include "settee/sim/simulation/mechanical_actions.hpp"

namespace settee::sim {

std::vector<BaseMechanicalState*> solved_states(Scene& scene, bool mapped) {
    const std::vector<Mapping*> maps = collect<Mapping>(scene.root());
    const auto is_output = [&](const BaseMechanicalState* s) {
        for (const Mapping* m : maps)
            if (&m->output() == s) return true;
        return false;
    };
    std::vector<BaseMechanicalState*> out;
    for (BaseMechanicalState* s : collect<BaseMechanicalState>(scene.root()))
        // Contact states come and go with the contacts: SOFA's regression files have none, and a
        // recorder made after a contact began numbers the states as one made before it.
        if (s->node()->find_in_context<OdeSolver>() && (mapped || !is_output(s)) && !is_contact_state(*s))
            out.push_back(s);
    return out;
}

StateRecorder::StateRecorder(Scene& scene, const std::filesystem::path& folder, bool gzip, bool mapped)
    : states_(solved_states(scene, mapped)) {
    std::filesystem::create_directories(folder);
    for (std::size_t k = 0; k < states_.size(); ++k)
        writers_.emplace_back(folder / (std::to_string(k) + "_" + states_[k]->name() + (gzip ? ".txt.gz" : ".txt")));
}

void StateRecorder::record(double t) {
    for (std::size_t k = 0; k < states_.size(); ++k) {
        states_[k]->flatten_position(x_);
        states_[k]->flatten_velocity(v_);
        writers_[k].write(t, x_, v_);
    }
}

std::vector<std::filesystem::path> StateRecorder::files() const {
    std::vector<std::filesystem::path> out;
    for (const io::StateWriter& w : writers_) out.push_back(w.path());
    return out;
}

}  // namespace settee::sim
