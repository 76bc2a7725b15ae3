// settee — the command line: run a scene, write its states, show its step graph.
//
//   settee run SCENE [--steps N] [--dt H] [--threads T] [--executor E] [--strategy S] [--state-mapped 0]
//                    [--state DIR] [--state-every N] [--vtk DIR] [--vtk-every N]
//                    [--trace out.json] [--stats out.json] [--phase-every 10]
//   settee graph SCENE --dot step.dot   (and step.detection.dot for a scene with collision)
//
// Exit status 0 on success; 1 with a message naming file, line and element on a scene error,
// a divergence or an I/O error (everything already written stays written).
//
// The process keeps the memory it frees (keep_freed_memory): see there for why.
#include <unistd.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "settee/runtime/strategy.hpp"
#include "settee/scheduler/scheduler.hpp"
#include "settee/sim/components.hpp"
#include "settee/sim/io/scene_builder.hpp"
#include "settee/sim/simulation/simulation.hpp"
#include "settee/sim/simulation/state_recorder.hpp"
#include "settee/sim/simulation/vtk_recorder.hpp"

namespace {

using namespace settee;
using Clock = std::chrono::steady_clock;

struct Common {
    std::string scene;
    std::vector<std::string> data_path;
};

/// glibc gives freed memory back to the system eagerly: blocks from 128 kB up (a threshold that
/// grows only to the largest block freed so far) are mapped and unmapped per allocation, and
/// the heap is trimmed once 128 kB are free at its top. A scene with contacts rebuilds its step
/// graph (megabytes of task and plan tables) every few steps, and each rebuild then faulted all
/// of it in again: Demos/chainAll.scn took about 30000 page faults in 100 steps (1 thread), and
/// its 47 recompiles about 0.5 s; with these two settings, about 14000 and 0.27 s. The command
/// line sets them for its own process (an embedder of the library chooses its allocator's).
void keep_freed_memory() {
#if defined(__GLIBC__)
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 128 << 20);
#endif
}

sim::Scene load(const Common& c, const sim::io::DataPath& roots) {
    const sim::io::SceneDocument doc = sim::io::read_scene_file(c.scene, roots);
    sim::Scene scene = sim::io::build_scene(doc, sim::default_factory(), roots);
    for (const sim::io::Diagnostic& w : scene.warnings()) std::cerr << "warning: " << w.to_string() << '\n';
    return scene;
}

sim::io::DataPath roots_of(const Common& c) {
    std::vector<std::filesystem::path> extra;
    for (const std::string& p : c.data_path)
        for (auto& q : sim::io::DataPath::split(p)) extra.push_back(std::move(q));
    return sim::io::DataPath::from_environment(std::move(extra));
}

void progress(std::uint64_t done, std::uint64_t total, double elapsed_s) {
    const int width = 40;
    const int filled = total ? static_cast<int>(width * done / total) : width;
    std::fprintf(stderr, "\r[%.*s%*s] %llu/%llu steps  %.0f steps/s", filled,
                 "########################################", width - filled, "",
                 static_cast<unsigned long long>(done), static_cast<unsigned long long>(total),
                 elapsed_s > 0 ? static_cast<double>(done) / elapsed_s : 0.0);
    if (done == total) std::fputc('\n', stderr);
}

/// Where `settee run` writes VTK files: nowhere when `dir` is empty.
struct VtkOutput {
    std::string dir;
    std::uint64_t every = 1;
};

/// Task time per category, summed over the traced steps (runtime::CompiledGraph::category_times).
struct PhaseTimes {
    std::vector<runtime::CategoryTime> by_category;
    std::uint64_t steps = 0;

    void add(const std::vector<runtime::CategoryTime>& step) {
        if (step.empty()) return;  // not traced
        ++steps;
        for (const runtime::CategoryTime& t : step) {
            auto it = std::find_if(by_category.begin(), by_category.end(),
                                   [&](const runtime::CategoryTime& c) { return c.category == t.category; });
            if (it == by_category.end()) it = by_category.insert(by_category.end(), {t.category, 0, 0});
            it->tasks += t.tasks;
            it->busy_ns += t.busy_ns;
        }
    }
    /// "  task time per step by phase ...": busy time per step and share, largest first, and the
    /// collision share on its own (the collision issue's target: at most a third).
    void print(std::ostream& out, std::uint64_t every) const {
        if (steps == 0) return;
        std::vector<runtime::CategoryTime> sorted = by_category;
        std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.busy_ns > b.busy_ns; });
        double total = 0, collision = 0;
        for (const auto& t : sorted) {
            total += static_cast<double>(t.busy_ns);
            if (t.category == "collision") collision += static_cast<double>(t.busy_ns);
        }
        if (total <= 0) return;
        out << "  task time per step by phase (" << steps << " traced steps, one in " << every << "): ";
        const char* sep = "";
        for (const auto& t : sorted) {
            char buf[96];
            std::snprintf(buf, sizeof buf, "%s %.3f ms (%.0f%%)", t.category.c_str(),
                          static_cast<double>(t.busy_ns) / 1e6 / static_cast<double>(steps),
                          100.0 * static_cast<double>(t.busy_ns) / total);
            out << sep << buf;
            sep = ", ";
        }
        char buf[96];
        std::snprintf(buf, sizeof buf, "; collision %.0f%% of the task time", 100.0 * collision / total);
        out << buf << '\n';
    }
};

struct RunArgs {
    std::uint64_t steps = 100, state_every = 1, phase_every = 10;
    double dt = 0;
    unsigned threads = 0;
    std::string executor = "ws", strategy = "fine", contacts = "explicit", state_dir, trace, stats;
    bool state_mapped = true;
    VtkOutput vtk_out;
};

int run(const Common& c, const RunArgs& a) {
    const auto t0 = Clock::now();
    sim::Scene scene = load(c, roots_of(c));
    if (a.dt > 0) scene.dt = a.dt;
    sim::Simulation simulation(scene);
    if (a.contacts == "groups") simulation.set_contact_solve(sim::ContactSolve::integration_groups);
    const auto t1 = Clock::now();

    scheduler::Options o;
    o.kind = scheduler::parse_executor_kind(a.executor);
    o.threads = a.threads;
    std::unique_ptr<scheduler::Executor> exec = scheduler::make_executor(o);
    runtime::RunOptions ro;
    ro.strategy = runtime::parse_strategy(a.strategy);

    std::unique_ptr<sim::StateRecorder> recorder;
    if (!a.state_dir.empty()) recorder = std::make_unique<sim::StateRecorder>(scene, a.state_dir, false, a.state_mapped);
    // VTK frames at t = 0, after every vtk_out.every steps and after the last step, written
    // between steps on this thread (the step graph is not running then).
    std::unique_ptr<sim::VtkRecorder> vtk;
    if (!a.vtk_out.dir.empty()) {
        vtk = std::make_unique<sim::VtkRecorder>(scene, a.vtk_out.dir);
        vtk->record(simulation.time());
    }
    const bool tty = isatty(STDERR_FILENO) != 0;
    const auto start = Clock::now();
    // Steps per second count the untraced steps only (a traced step times every task and
    // copies its loops' events), unless every step is traced.
    double stepping_s = 0, untraced_s = 0;
    std::uint64_t traced_steps = 0;
    PhaseTimes phases;
    for (std::uint64_t i = 0; i < a.steps; ++i) {
        if (recorder && i % a.state_every == 0) recorder->record(simulation.time());
        const bool last = i + 1 == a.steps;
        const bool sample = a.phase_every != 0 && i % a.phase_every == a.phase_every / 2;
        ro.trace = (last && !a.trace.empty()) || sample;
        ro.stats = last && !a.stats.empty();
        simulation.set_keep_trace(last && !a.trace.empty());
        const auto s0 = Clock::now();
        simulation.step(*exec, ro);
        const double s = std::chrono::duration<double>(Clock::now() - s0).count();
        stepping_s += s;
        if (ro.trace)
            ++traced_steps;
        else
            untraced_s += s;
        if (sample) phases.add(simulation.last_category_times());
        if (vtk && ((i + 1) % a.vtk_out.every == 0 || last)) vtk->record(simulation.time());
        if (tty && (i % 16 == 0 || last))
            progress(i + 1, a.steps, std::chrono::duration<double>(Clock::now() - start).count());
    }
    // Steps per second of the untraced steps (all of them when every step was traced).
    const std::uint64_t timed_steps = traced_steps == a.steps ? a.steps : a.steps - traced_steps;
    const double timed_s = traced_steps == a.steps ? stepping_s : untraced_s;
    const double build_s = std::chrono::duration<double>(t1 - t0).count();
    std::cout << "settee: " << c.scene << ": " << a.steps << " steps of " << scene.dt << " s on " << exec->concurrency()
              << " threads (" << a.executor << ", " << a.strategy << (a.contacts == "groups" ? ", integration groups" : "")
              << ")\n"
              << "  " << (timed_s > 0 ? static_cast<double>(timed_steps) / timed_s : 0.0) << " steps/s"
              << (timed_steps != a.steps ? " (untraced steps)" : "") << ", "
              << simulation.tasks_per_step() << " tasks and " << simulation.edges_per_step() << " edges per step"
              << (simulation.collision() ? " (" + std::to_string(simulation.detection_graph().task_count()) + " of them detection)" : "")
              << ", " << simulation.recompiles()
              << " recompiles";
    if (simulation.recompiles() > 0)
        std::cout << " (" << simulation.recompile_seconds() * 1e3 << " ms, "
                  << (stepping_s > 0 ? 100 * simulation.recompile_seconds() / stepping_s : 0.0) << "% of stepping)";
    std::cout << '\n'
              << "  time: load + build " << build_s * 1e3 << " ms, stepping " << stepping_s * 1e3 << " ms\n"
              << "  simulated time " << simulation.time() << " s, state hash " << std::hex << simulation.state_hash()
              << std::dec << '\n';
    phases.print(std::cout, a.phase_every);
    if (recorder)
        std::cout << "  states: " << recorder->files().size() << " files in " << a.state_dir << '\n';
    if (vtk) {
        vtk->finish();
        std::cout << "  vtk: " << vtk->series().size() << " objects, " << vtk->frames() << " frames each, in "
                  << a.vtk_out.dir << " (open the .pvd files in ParaView)\n";
    }
    if (!a.trace.empty()) {
        std::ofstream out(a.trace);
        out << simulation.last_trace();
        if (!out) throw std::runtime_error("cannot write " + a.trace);
        std::cout << "  trace of the last step: " << a.trace << '\n';
    }
    if (!a.stats.empty()) {
        const runtime::RunStats& rs = simulation.last_run_stats();
        std::ofstream out(a.stats);
        out << "{\"scene\":\"" << c.scene << "\",\"steps\":" << a.steps << ",\"threads\":" << exec->concurrency()
            << ",\"tasks_per_step\":" << simulation.tasks_per_step() << ",\"edges_per_step\":" << simulation.edges_per_step()
            << ",\"steps_per_s\":" << (timed_s > 0 ? static_cast<double>(timed_steps) / timed_s : 0.0)
            << ",\"last_step_wall_ns\":" << rs.wall_ns << ",\"recompiles\":" << simulation.recompiles()
            << ",\"recompile_s\":" << simulation.recompile_seconds() << "}\n";
        if (!out) throw std::runtime_error("cannot write " + a.stats);
        std::cout << "  statistics: " << a.stats << '\n';
    }
    return 0;
}

/// `dot` with ".detection" before its extension: where the detection graph goes.
std::string detection_path(const std::string& dot) {
    std::filesystem::path p(dot);
    const std::string ext = p.extension().string();
    p.replace_extension();
    return p.string() + ".detection" + (ext.empty() ? ".dot" : ext);
}

int graph(const Common& c, const std::string& dot) {
    sim::Scene scene = load(c, roots_of(c));
    sim::Simulation simulation(scene);
    // The graphs of the first step: with the contact nodes and force fields of the scene's
    // initial state (its detection runs here, on one thread, as the first step would run it).
    scheduler::Options o;
    o.kind = scheduler::parse_executor_kind("serial");
    o.threads = 1;
    simulation.detect_contacts(*scheduler::make_executor(o));
    const auto write = [](runtime::CompiledGraph& g, const std::string& file, const char* what, const std::string& scn) {
        std::ofstream out(file);
        g.write_dot(out);
        if (!out) throw std::runtime_error("cannot write " + file);
        std::cout << "settee: " << what << " of " << scn << ": " << g.task_count() << " tasks, " << g.edge_count()
                  << " edges -> " << file << '\n';
    };
    write(simulation.step_graph(), dot, "step graph", c.scene);
    // A scene with a collision pipeline also runs the detection graph after it, every step.
    if (simulation.collision()) write(simulation.detection_graph(), detection_path(dot), "detection graph", c.scene);
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    keep_freed_memory();
    CLI::App app{"settee: SOFA-style simulation of deformable objects on a task-graph runtime"};
    app.require_subcommand(1);
    Common common;
    const auto add_common = [&](CLI::App* sub) {
        sub->add_option("scene", common.scene, "Scene file (.scn)")->required();
        sub->add_option("--data-path", common.data_path,
                        "Data roots for relative file names, ':'-separated, before SETTEE_DATA_PATH");
    };
    CLI::App* run_cmd = app.add_subcommand("run", "Simulate a scene");
    add_common(run_cmd);
    RunArgs ra;
    run_cmd->add_option("--steps", ra.steps, "Steps to run")->capture_default_str();
    run_cmd->add_option("--dt", ra.dt, "Time step (default: the scene's)");
    run_cmd->add_option("--threads", ra.threads, "Threads, the calling one included (0: one per core)");
    run_cmd->add_option("--executor", ra.executor, "ws, ws-locality, central, serial")->capture_default_str();
    run_cmd->add_option("--strategy", ra.strategy, "Graph strategy: fine, coarse, static, affinity")->capture_default_str();
    run_cmd->add_option("--phase-every", ra.phase_every,
                        "Trace one step in N for the task time per phase (0: none); steps/s leaves them out")
        ->capture_default_str();
    run_cmd->add_option("--contacts", ra.contacts,
                        "Contacts between objects of different solvers: explicit (SOFA's forces) or groups "
                        "(integration groups, one implicit solve)")
        ->check(CLI::IsMember({"explicit", "groups"}))
        ->capture_default_str();
    run_cmd->add_option("--state", ra.state_dir, "Write SOFA-format state files into this folder");
    run_cmd->add_option("--state-every", ra.state_every, "Write states every N steps")->check(CLI::PositiveNumber);
    run_cmd->add_option("--state-mapped", ra.state_mapped,
                        "0: write only the states no mapping outputs, numbered among themselves")
        ->capture_default_str();
    run_cmd->add_option("--vtk", ra.vtk_out.dir,
                        "Write every state, visual and collision surface as VTK files (.vtp/.vtu, one .pvd "
                        "per object) into this folder");
    run_cmd->add_option("--vtk-every", ra.vtk_out.every, "Write VTK frames every N steps (and after the last)")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    run_cmd->add_option("--trace", ra.trace, "Chrome trace of the last step");
    run_cmd->add_option("--stats", ra.stats, "JSON statistics of the run");
    CLI::App* graph_cmd = app.add_subcommand("graph", "Write the step graph of a scene");
    add_common(graph_cmd);
    std::string dot;
    graph_cmd->add_option("--dot", dot, "Graphviz file to write")->required();
    CLI11_PARSE(app, argc, argv);
    try {
        if (*run_cmd) return run(common, ra);
        return graph(common, dot);
    } catch (const std::exception& e) {
        std::cerr << "settee: error: " << e.what() << '\n';
        return 1;
    }
}
