// bench/scene_main.cpp — `settee-bench scene`: steps of a scene file through the runtime, on
// every executor and graph strategy, against the same step as one plain serial loop.
//
//   settee-bench scene SCENE [--steps 20] [--graph-strategy fine,coarse,static,affinity]
//                      [--block-size 256] [--contacts explicit|groups] [--threads 1,2]
//                      [--strategy ws,central,serial]
//
// A repetition restores the scene's initial positions and velocities (untimed) and runs
// `steps` steps (timed). Rows:
//   serial  plain/loop        the implicit step written as a plain loop (bench/plain_step.hpp),
//                             when the scene is made of what it implements
//   settee  <executor>/<graph strategy>   Simulation::step on that executor, that strategy
// Every repetition's result is the hash of every state's positions and velocities after the
// last step; it must equal the plain loop's (or, without one, the serial executor's with the
// fine strategy): the same bits everywhere, or the bench aborts.
// Extras: `scene`, `steps`, `steps_per_s` (median repetition), `tasks_per_step` (tasks run per
// step, each CG iteration's body counted), `graph_strategy`, `executor`; `vs_plain` (median /
// the plain loop's), `speedup_vs_serial` (the serial executor's median with the same graph
// strategy / this median), `recompiles_per_s` (the step graph's recompiles per second of the
// median repetition) and `contacts`; `phase_ms_per_step` (the task time per step by category:
// force, collision, vector, mapping, solver, ...) and `collision_share` (collision's part of
// it), both from the untimed reference run (serial executor, fine, traced; the same for every
// row). `tasks` = steps x tasks_per_step, so `median_ns_per_task` is the time per task run.
#include "bench_common.hpp"

#ifdef SETTEE_BENCH_HAS_SIM

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "plain_step.hpp"
#include "settee/runtime/strategy.hpp"
#include "settee/sim/collision/contact_mapping.hpp"
#include "settee/sim/components.hpp"
#include "settee/sim/io/data_path.hpp"
#include "settee/sim/io/scene_builder.hpp"
#include "settee/sim/io/scene_file.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/mechanical_actions.hpp"
#include "settee/sim/simulation/simulation.hpp"
#include "settee/sim/solver/euler_implicit_solver.hpp"

namespace settee::bench {
namespace {

struct SceneOptions {
    std::string scene;
    unsigned steps = 20;
    std::size_t block_size = 256;
    std::vector<std::string> graph_strategies{"fine", "coarse", "static", "affinity"};
    std::string contacts = "explicit";  // or "groups": sim::ContactSolve
};

sim::ContactSolve contact_solve(const std::string& name) {
    return name == "groups" ? sim::ContactSolve::integration_groups : sim::ContactSolve::explicit_forces;
}

/// A loaded scene and its initial positions and velocities, to restore between repetitions.
struct LoadedScene {
    std::unique_ptr<sim::Scene> scene;
    std::vector<std::function<void()>> restore;

    explicit LoadedScene(const std::string& path) {
        const sim::io::DataPath roots = sim::io::DataPath::from_environment();
        scene = std::make_unique<sim::Scene>(
            sim::io::build_scene(sim::io::read_scene_file(path, roots), sim::default_factory(), roots));
        snapshot<sim::Vec3Types>();
        snapshot<sim::Rigid3Types>();
    }
    template <class T>
    void snapshot() {
        for (sim::BaseMechanicalState* b : sim::collect<sim::BaseMechanicalState>(scene->root()))
            if (auto* s = dynamic_cast<sim::MechanicalObject<T>*>(b))
                restore.push_back([s, x = s->coord(sim::vec::position), v = s->deriv(sim::vec::velocity)] {
                    s->coord(sim::vec::position) = x;  // same sizes: the storage (and bindings) stay
                    s->deriv(sim::vec::velocity) = v;
                });
    }
    void reset() const {
        for (const auto& r : restore) r();
    }
    /// Simulation::state_hash's mix over every state's positions and velocities (the contact
    /// states left out, as there).
    [[nodiscard]] std::uint64_t hash() const {
        std::uint64_t h = 0x51ed270b27c0ffeeull;
        std::vector<double> flat;
        const auto mix = [&](double v) {
            std::uint64_t bits = 0;
            std::memcpy(&bits, &v, sizeof bits);
            h ^= bits + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
        };
        for (sim::BaseMechanicalState* s : sim::collect<sim::BaseMechanicalState>(scene->root())) {
            if (sim::is_contact_state(*s)) continue;
            s->flatten_position(flat);
            for (double v : flat) mix(v);
            s->flatten_velocity(flat);
            for (double v : flat) mix(v);
        }
        return h;
    }
};

/// Tasks the last step ran: the step and detection graphs', plus each CG body's times its
/// iterations.
std::uint64_t tasks_of_last_step(sim::Simulation& simulation) {
    std::uint64_t n = simulation.tasks_per_step();
    for (sim::OdeSolver* s : sim::collect<sim::OdeSolver>(simulation.scene().root()))
        if (auto* e = dynamic_cast<sim::EulerImplicitSolver*>(s)) n += e->cg_body_tasks() * e->last_cg().iterations;
    return n;
}

class SceneBench {
public:
    SceneBench(BenchContext& ctx, SceneOptions o) : ctx_(ctx), o_(std::move(o)) {}

    void run() {
        const std::string name = std::filesystem::path(o_.scene).stem().string();
        // The reference: the serial executor, fine strategy; it also counts the tasks.
        std::uint64_t expected = 0, tasks = 0;
        {
            LoadedScene ref(o_.scene);
            sim::Simulation simulation(*ref.scene, o_.block_size);
            simulation.set_contact_solve(contact_solve(o_.contacts));
            const std::uint64_t compiles_before = simulation.recompiles();
            auto exec = ctx_.make_executor(scheduler::ExecutorKind::serial, 1);
            // Traced (this run is not timed): the task time by category, for every row's phases.
            runtime::RunOptions traced;
            traced.strategy = runtime::Strategy::fine;
            traced.trace = true;
            for (unsigned i = 0; i < o_.steps; ++i) {
                simulation.step(*exec, traced);
                tasks += tasks_of_last_step(simulation);
                for (const runtime::CategoryTime& t : simulation.last_category_times())
                    phase_ns_[t.category] += static_cast<double>(t.busy_ns);
            }
            expected = ref.hash();
            recompiles_ = simulation.recompiles() - compiles_before;
        }
        const std::uint64_t tasks_per_step = (tasks + o_.steps / 2) / o_.steps;

        std::vector<Contender> cs;
        auto medians = std::make_shared<std::map<std::string, double>>();  // "plain", "serial/<gs>"
        {
            auto loaded = std::make_shared<LoadedScene>(o_.scene);
            std::string why;
            std::shared_ptr<PlainStep> plain = PlainStep::make(*loaded->scene, o_.block_size, why);
            if (plain) {
                sim::StepParams params;
                params.dt = loaded->scene->dt;
                params.gravity = loaded->scene->gravity;
                for (unsigned i = 0; i < o_.steps; ++i) plain->step(params);
                if (loaded->hash() != expected) {
                    ctx_.reporter().note("scene " + name + ": the plain loop's states differ from the runtime's");
                    std::fprintf(stderr, "settee-bench scene: plain loop hash %llx != runtime %llx\n",
                                 static_cast<unsigned long long>(loaded->hash()),
                                 static_cast<unsigned long long>(expected));
                    std::abort();
                }
                Contender c = contender(name, "serial", "plain/loop", "plain", "", 1, expected, tasks_per_step, medians);
                c.prepare = [loaded] { loaded->reset(); };
                c.run = [loaded, plain, params, steps = o_.steps] {
                    for (unsigned i = 0; i < steps; ++i) plain->step(params);
                    return std::uint64_t{0};
                };
                c.finish = [loaded] { return loaded->hash(); };
                cs.push_back(std::move(c));
            } else {
                ctx_.reporter().note("scene " + name + ": no plain loop (" + why + ")");
            }
        }
        if (ctx_.wants("settee")) {
            // The serial executor's rows first: the others' speedups are annotated against them.
            std::vector<BenchContext::SetteeConfig> configs = ctx_.settee_configs();
            std::stable_partition(configs.begin(), configs.end(),
                                  [](const auto& c) { return c.kind == scheduler::ExecutorKind::serial; });
            for (const unsigned threads : ctx_.options().threads)
                for (const auto& cfg : configs) {
                    if (ctx_.skip_serial_kind(cfg.kind, threads)) continue;
                    const unsigned t = cfg.kind == scheduler::ExecutorKind::serial ? 1 : threads;
                    std::shared_ptr<scheduler::Executor> exec = ctx_.make_executor(cfg.kind, t, cfg.asymmetric_fences);
                    for (const std::string& gname : o_.graph_strategies) {
                        const runtime::Strategy gs = runtime::parse_strategy(gname);
                        auto loaded = std::make_shared<LoadedScene>(o_.scene);
                        auto simulation = std::make_shared<sim::Simulation>(*loaded->scene, o_.block_size);
                        simulation->set_contact_solve(contact_solve(o_.contacts));
                        simulation->prepare(gs, exec->concurrency());
                        const std::string key =
                            cfg.kind == scheduler::ExecutorKind::serial ? "serial/" + gname : "";
                        Contender c = contender(name, "settee", cfg.name + "/" + gname, key, "serial/" + gname, t,
                                                expected, tasks_per_step, medians);
                        c.record.extra["executor"] = cfg.name;
                        c.record.extra["graph_strategy"] = gname;
                        c.prepare = [loaded] { loaded->reset(); };
                        c.run = [loaded, simulation, exec, gs, steps = o_.steps] {
                            for (unsigned i = 0; i < steps; ++i) simulation->step(*exec, gs);
                            return std::uint64_t{0};
                        };
                        c.finish = [loaded] { return loaded->hash(); };
                        cs.push_back(std::move(c));
                    }
                }
        }
        run_contenders(ctx_, cs);
    }

private:
    /// `key`: where this row's median is kept for the others ("" for none); `versus`: the key
    /// of the serial-executor row this one's speedup is against.
    Contender contender(const std::string& scene, const std::string& runtime, const std::string& strategy,
                        const std::string& key, const std::string& versus, unsigned threads, std::uint64_t expected,
                        std::uint64_t tasks_per_step, const std::shared_ptr<std::map<std::string, double>>& medians) {
        Contender c;
        c.record.bench = "scene";
        c.record.runtime = runtime;
        c.record.strategy = strategy;
        c.record.threads = threads;
        c.record.tasks = tasks_per_step * o_.steps;
        c.record.extra["scene"] = scene;
        c.record.extra["steps"] = o_.steps;
        c.record.extra["tasks_per_step"] = tasks_per_step;
        c.record.extra["contacts"] = o_.contacts;
        c.expected = expected;
        const unsigned steps = o_.steps;
        // Every repetition restores the same start, so it recompiles as the reference run did.
        const std::uint64_t recompiles = recompiles_;
        double busy = 0;
        for (const auto& [category, ns] : phase_ns_) busy += ns;
        Json phases = Json::object();
        for (const auto& [category, ns] : phase_ns_) phases[category] = std::round(ns / steps / 1e3) / 1e3;
        c.record.extra["phase_ms_per_step"] = phases;
        if (busy > 0)
            c.record.extra["collision_share"] =
                std::round((phase_ns_.count("collision") ? phase_ns_.at("collision") : 0.0) / busy * 1000) / 1000;
        c.annotate = [medians, key, versus, steps, recompiles](Record& r) {
            const double median = median_of(r.timing.rep_ns);
            r.extra["steps_per_s"] = median > 0 ? std::round(steps / (median * 1e-9) * 10) / 10 : 0.0;
            r.extra["recompiles_per_s"] = median > 0 ? std::round(recompiles / (median * 1e-9) * 10) / 10 : 0.0;
            if (!key.empty()) (*medians)[key] = median;
            if (medians->count("plain") && key != "plain")
                r.extra["vs_plain"] = std::round(median / medians->at("plain") * 1000) / 1000;
            if (!versus.empty() && medians->count(versus) && median > 0)
                r.extra["speedup_vs_serial"] = std::round(medians->at(versus) / median * 1000) / 1000;
        };
        return c;
    }

    BenchContext& ctx_;
    SceneOptions o_;
    std::uint64_t recompiles_ = 0;  // in the reference run's steps
    /// Task time by category over the reference run's steps (serial executor, traced).
    std::map<std::string, double> phase_ns_;
};

}  // namespace

void register_scene(CLI::App& app, BenchContext& ctx) {
    auto opts = std::make_shared<SceneOptions>();
    CLI::App* sub = app.add_subcommand(
        "scene", "Steps of a scene file on every executor and graph strategy, against a plain serial loop");
    sub->add_option("scene", opts->scene, "Scene file (.scn)")->required()->check(CLI::ExistingFile);
    sub->add_option("--steps", opts->steps, "Steps per repetition")->check(CLI::Range(1u, 1000000u))->capture_default_str();
    sub->add_option("--block-size", opts->block_size, "Elements per block of a per-element task")
        ->check(CLI::Range(1, 1 << 24))
        ->capture_default_str();
    sub->add_option("--graph-strategy", opts->graph_strategies, "Graph strategies: fine, coarse, static, affinity")
        ->delimiter(',')
        ->capture_default_str();
    sub->add_option("--contacts", opts->contacts,
                    "Contacts between objects of different solvers: explicit (SOFA's) or groups (integration groups)")
        ->check(CLI::IsMember({"explicit", "groups"}))
        ->capture_default_str();
    ctx.add_command(sub, [&ctx, opts] { SceneBench{ctx, *opts}.run(); });
}

}  // namespace settee::bench

#endif  // SETTEE_BENCH_HAS_SIM
