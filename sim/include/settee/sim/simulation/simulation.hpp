// settee/sim/simulation/simulation.hpp — a scene in motion: the step graph compiled once from
// the Animate action and replayed every step on an executor.
//
// Animate (the talk's algorithm): visit the scene top-down; at a node with an ODE solver, the
// solver emits its solve of that subtree and the visit does not go below; elsewhere it goes on
// into the children. The emitted graph is compiled and its state vectors bound once; step()
// replays it with the step's parameters (dt, gravity). A structure change calls rebuild() (the
// count is reported). Every state is checked after each step: the step graph ends with one task
// per mechanical state that tests its positions and velocities and sets the state's flag, so the
// check runs in parallel on the workers that wrote the states, and the thread that stepped only
// reads one flag per state; a NaN or an infinity stops the run with an error naming the object,
// the step and the first bad component (found again, serially, only then).
//
// Collision (a CollisionPipeline at the root, collision/collision_pipeline.hpp): every step runs
// the step graph, then the detection graph on the positions it wrote; after that the contact
// manager updates the scene (contact nodes and a force field per pair of models that touch),
// and when that changed the structure the step graph is rebuilt before the next step
// (recompiles() counts it). Contacts are detected on the state a step starts from: the end of
// the previous step, or, for the first step or a state set from outside (its bytes differ from
// those detection saw), the detection graph run once more first. That test keeps a copy of
// every state's positions and velocities at the end of a step and compares it with the states
// at the next one (a copy and a memcmp of some 400 kB in chainAll, where hashing them twice per
// step, serially, took about 0.5 ms of a 28 ms step).
//
// Why detection is a graph of its own: its tasks (boxes, broad, narrow and filter tasks of every
// pair of models) are fixed for the whole run, since the pairs are fixed at the first emission
// and contacts are data, while the step graph changes with every contact that starts or ends.
// Inside the step graph they were re-emitted and recompiled on every rebuild: in SOFA's torus
// chain 6,040 of the step's 6,982 tasks, and 47 rebuilds in 100 steps, for 11.7% of the
// stepping time on 1 thread, serial on any number. Compiled once, a rebuild only re-emits the
// mechanics. The price is one more run per step: a join between the solves and the detection,
// so boxes of objects whose solve ended early no longer start before the last solve ends.
//
// Contacts between objects that different solvers integrate (ContactSolve): SOFA's way is
// explicit forces (the contact force field sits at a node without a solver and adds its forces
// at the step's start, explicit_forces). The talk's way merges the objects in contact into one
// integration group for the step (integration_groups): the solver nodes joined by a touching
// pair, both with an EulerImplicitSolver, transitively, are solved as one implicit system by
// the solver of the group's first node in visiting order (its Rayleigh factors and CG settings
// for all), the joining contact force fields inside it (their stiffness in the CG's products).
// Groups follow the pairs that have a force field (touching, or touched and still near:
// collision_pipeline.hpp), and change only when that set does, which rebuilds the graph anyway.
//
// Contact points (collision/contact_mapping.hpp): each pair with a force field has a contact
// node under each model's node, its state mapped from the model's. A solve brings the contact
// states it holds up to date itself (its first propagation). The step graph starts with the
// contact mappings that no solve evaluating their force field does so before that force field
// reads them: those of force fields at nodes without a solver (evaluated explicitly before every
// solve) and those of a side outside the force field's solve (a simulated="0" model); the solves
// then leave those out of their propagations (nothing else reads contact points), and carry
// their forces up as usual. The state checks, the detection's copy of the states and
// state_hash() leave the contact states out: they follow from the other states and the contacts.
//
//   Simulation sim(scene);
//   for (int i = 0; i < 100; ++i) sim.step(executor);
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "settee/runtime/compiled_graph.hpp"
#include "settee/runtime/graph.hpp"
#include "settee/runtime/strategy.hpp"
#include "settee/sim/core/scene.hpp"
#include "settee/sim/simulation/step_builder.hpp"

namespace settee::scheduler {
class Executor;
}

namespace settee::sim {

class CollisionPipeline;

/// How contacts between objects of different solvers are solved (see above).
enum class ContactSolve { explicit_forces, integration_groups };

class Simulation {
public:
    /// Builds and compiles the step graph of `scene` (which must outlive the simulation).
    explicit Simulation(Scene& scene, std::size_t block_size = 256);
    // The step graph is bound to members of this object (the finite flags): it stays in place.
    Simulation(const Simulation&) = delete;
    Simulation& operator=(const Simulation&) = delete;

    /// One step of dt (the scene's unless given). Throws SceneError when a state diverges.
    void step(scheduler::Executor& exec, runtime::Strategy strategy = runtime::Strategy::fine);
    void step(scheduler::Executor& exec, const runtime::RunOptions& options);

    /// Re-emits and recompiles the step graph (after the scene's structure changed); tasks
    /// that did not change keep what the previous step graph learnt about them (costs set on
    /// step_graph(), last workers, static lists: runtime::Graph::compile(previous)).
    void rebuild();

    /// Chooses how contacts between objects of different solvers are solved (rebuilds when it
    /// changes); explicit_forces, SOFA's, by default.
    void set_contact_solve(ContactSolve mode);
    [[nodiscard]] ContactSolve contact_solve() const noexcept { return contacts_; }
    /// Integration groups of two or more solvers in the current step graph.
    [[nodiscard]] std::size_t integration_groups() const noexcept { return groups_; }

    [[nodiscard]] double time() const noexcept { return time_; }
    [[nodiscard]] std::uint64_t steps() const noexcept { return steps_; }
    /// Compiles after the first.
    [[nodiscard]] std::uint64_t recompiles() const noexcept { return compiles_ - 1; }
    /// Wall time spent in those recompiles (emission, compile and binding; seconds).
    [[nodiscard]] double recompile_seconds() const noexcept { return recompile_s_; }
    /// The step graph: the mechanics of one step (without detection, see above).
    [[nodiscard]] runtime::CompiledGraph& step_graph() noexcept { return graph_; }
    /// The detection graph run after it (compiled with the simulation, which fixes the
    /// pipeline's pairs; empty without a collision pipeline).
    [[nodiscard]] runtime::CompiledGraph& detection_graph() noexcept { return detection_; }
    /// Tasks and edges run per step: the step graph's and the detection graph's (once compiled).
    [[nodiscard]] std::size_t tasks_per_step() const noexcept;
    [[nodiscard]] std::size_t edges_per_step() const noexcept;
    /// Builds the plans of `strategy` for `workers` workers of both graphs now, so that the
    /// first step allocates none (runtime::CompiledGraph::prepare).
    void prepare(runtime::Strategy strategy, unsigned workers);
    [[nodiscard]] Scene& scene() noexcept { return scene_; }
    [[nodiscard]] StepParams& params() noexcept { return params_; }
    /// The scene's collision pipeline (at the root), or null.
    [[nodiscard]] CollisionPipeline* collision() const noexcept { return pipeline_; }

    /// Runs the detection of the current state now if the next step would (the first step, or
    /// a state set from outside), so that step_graph() already has the contact nodes and force
    /// fields of that state (`settee graph` shows them); step() then does not detect again.
    void detect_contacts(scheduler::Executor& exec);

    /// A hash of every state's positions and velocities (their bits), to compare runs. The
    /// contact nodes' states are left out: they are functions of the others and of the
    /// contacts, and the hash then compares with a run that has no contact nodes.
    [[nodiscard]] std::uint64_t state_hash() const;

    /// What the last step's run of the step graph recorded, kept by step() because a step
    /// whose contacts changed the structure ends with a rebuild, and the new step_graph() has
    /// not run: the task time by category when it was traced (else empty), its Chrome trace
    /// (RunOptions::trace and set_keep_trace(true); "" otherwise) and its statistics
    /// (RunOptions::stats).
    [[nodiscard]] const std::vector<runtime::CategoryTime>& last_category_times() const noexcept {
        return last_categories_;
    }
    [[nodiscard]] const std::string& last_trace() const noexcept { return last_trace_; }
    /// Whether step() keeps the Chrome trace of a traced run (off: writing it out costs about
    /// as much as a traced step of a large scene, and sampling steps for category times does
    /// not need it).
    void set_keep_trace(bool on) noexcept { keep_trace_ = on; }
    /// Whether a traced step sets every task's cost to its measured duration (on by default):
    /// static plans are then balanced by measured work, not by estimates (a CG loop's cost is
    /// its iterations' work, which nothing knows at emit). The results are the same bits.
    void set_learn_costs(bool on) noexcept { learn_costs_ = on; }
    [[nodiscard]] const runtime::RunStats& last_run_stats() const noexcept { return last_stats_; }

private:
    /// Throws for the first state whose flag the step's check tasks cleared.
    void check_finite() const;
    /// Detection on the current state (the detection graph), then the response.
    void detect(scheduler::Executor& exec, const runtime::RunOptions& options);
    /// Emits and compiles the detection graph (once, in the constructor: see above).
    void compile_detection();

    Scene& scene_;
    std::size_t block_size_;
    StepParams params_;
    /// The step's builder, kept between rebuilds: a Graph keeps its dependency inference's
    /// memory and reserves room for the stream it last compiled, so a recompile of a step of
    /// about the same size grows nothing.
    runtime::Graph builder_{"step"};
    bool builder_empty_ = true;  ///< false from the start of an emission until its compile() returned
    runtime::CompiledGraph graph_;
    CollisionPipeline* pipeline_ = nullptr;
    std::vector<BaseMechanicalState*> states_;  // every mechanical state, depth-first (rebuild)
    std::vector<std::uint8_t> finite_;          // per state of states_: 1 when all finite (step graph)
    runtime::CompiledGraph detection_;   // compiled in the constructor, then kept
    bool stale_ = false;                 // a rebuild started and has not succeeded (rebuild())
    bool detected_ = false;              // contacts are those of the states in detected_state_
    std::vector<unsigned char> detected_state_;  // states_' positions and velocities, byte for byte
    /// Copies states_' positions and velocities into detected_state_.
    void save_detected_state();
    /// Whether states_' positions and velocities are still those of detected_state_.
    [[nodiscard]] bool unchanged_since_detection() const;
    double time_ = 0;
    std::uint64_t steps_ = 0;
    std::uint64_t compiles_ = 0;
    double recompile_s_ = 0;
    ContactSolve contacts_ = ContactSolve::explicit_forces;
    std::size_t groups_ = 0;
    std::vector<runtime::CategoryTime> last_categories_;
    std::string last_trace_;
    bool keep_trace_ = false;
    bool learn_costs_ = true;
    runtime::RunStats last_stats_;
};

}  // namespace settee::sim
