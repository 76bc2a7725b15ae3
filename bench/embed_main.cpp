// bench/embed_main.cpp — `settee-bench embed`: an engine's stepping thread handing parallel
// ranges to a job system, frame after frame (the shape of a physics step).
//
//   settee-bench embed [--ranges 20] [--items 100,1000,10000] [--cost-ns 20,200] [--frames 0]
//                      [--min-range 1] [--threads 1,2]
//
// Each frame the stepping thread (the process's main thread) runs K ranges one after another,
// each a parallel loop over N items of `cost` ns of calibrated busy work (runtime::BusyWork), and
// waits for each before starting the next, as an engine's step runs its stages. The same frames
// run on:
//   settee  through the callback adapters (runtime/callback_adapter.hpp) of each strategy, the
//           engine calling them through function pointers as Box2D does:
//             <strategy>/ranges   one enqueue per range, the adapter splits it (Box2D v3.0, v3.1)
//             <strategy>/tasks    the engine splits each range into concurrency() tasks itself
//                                 and enqueues each (Box2D v3.2 on)
//             .../attached        the same with the stepping thread attached to the pool for
//                                 the whole repetition (scheduler::ScopedAttach); only where
//                                 the executor accepts (the work-stealing pools)
//   tbb     tbb::parallel_for over a blocked_range (default grain, auto partitioner) per range,
//           the frame inside tbb::task_arena(T)::execute (one arena entry per frame)
//   omp     one `#pragma omp parallel num_threads(T)` per frame, `#pragma omp for
//           schedule(static)` per range over one contiguous block per thread (the region's
//           threads stay for the whole frame)
//   serial  the plain loops, the floor
// `threads` counts the stepping thread everywhere (T - 1 helpers).
//
// Rows: `tasks` = frames x K x N items per repetition, so ns_per_task is ns per item;
// `frames_per_s` (from the median repetition), `range_us` (N x cost: the work in one range),
// `frames`, `ranges`, `items`, `cost_ns`. `shape` names the instance ("n=1000,cost=200"), so
// "vs tbb" and the speedup lines compare rows of one instance. After the table, notes check the
// issue's targets per instance: settee at or below oneTBB per frame at each thread count, and a
// speedup of at least 1.6 from the second thread once a range has 50 us of work.
//
// Between repetitions (untimed) the bench waits until the other threads of the process sleep,
// so a runtime's idle threads still spinning (libgomp's, for tens of ms) do not slow the next
// contender of the round-robin down (settle_process, bench_common.hpp).
//
// Result check: each item adds a value that depends on its range, index and frame into its own
// slot (plain +=, so a lost or a doubled item changes the sum); slots are zeroed before every
// repetition, outside the timed region, and the repetition's result is the sum of all slots.
#include "bench_common.hpp"

#ifdef SETTEE_BENCH_HAS_RUNTIME

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "settee/runtime/callback_adapter.hpp"
#include "settee/runtime/synthetic_graph.hpp"
#include "settee/scheduler/scoped_attach.hpp"

#ifdef SETTEE_BENCH_HAS_TBB
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>
#include <oneapi/tbb/version.h>
#endif
#ifdef SETTEE_BENCH_HAS_OMP
#include <omp.h>
#endif

namespace settee::bench {
namespace {

struct EmbedOptions {
    unsigned ranges = 20;
    std::vector<int> items{100, 1000, 10000};
    std::vector<unsigned> cost_ns{20, 200};
    unsigned frames = 0;  ///< 0: about 40 ms of item work per repetition
    int min_range = 1;
};

/// One instance: K ranges of N items of `iterations` busy loops each, `frames` per repetition.
/// Owns the item slots; all its contenders share them (they run one at a time).
struct Workload {
    unsigned ranges = 0;
    int items = 0;
    unsigned cost_ns = 0;
    unsigned frames = 0;
    std::uint64_t iterations = 0;  ///< BusyWork loops per item
    /// 0, but not known to the compiler: see run_items.
    volatile std::uint64_t zero = 0;
    std::vector<std::uint64_t> slots;

    [[nodiscard]] std::uint64_t* range_slots(unsigned k) noexcept {
        return slots.data() + static_cast<std::size_t>(k) * static_cast<std::size_t>(items);
    }
    [[nodiscard]] std::uint64_t total_items() const noexcept {
        return std::uint64_t{frames} * ranges * static_cast<std::uint64_t>(items);
    }
    void reset() noexcept { std::memset(slots.data(), 0, slots.size() * sizeof(std::uint64_t)); }
    [[nodiscard]] std::uint64_t sum() const noexcept {
        std::uint64_t s = 0;
        for (std::uint64_t v : slots) s += v;
        return s;
    }
};

/// What one range of one frame hands to the job system: the engine's task context.
struct RangeContext {
    Workload* w = nullptr;
    std::uint64_t* slots = nullptr;
    std::uint64_t salt = 0;  ///< from the frame and the range
};

/// `iterations` dependent multiply-adds from x: the instruction sequence runtime::BusyWork
/// calibrates (so its loops_per_ns applies).
inline std::uint64_t spin_from(std::uint64_t x, std::uint64_t iterations) noexcept {
    for (std::uint64_t j = 0; j < iterations; ++j) {
        x = x * 6364136223846793005ULL + 1442695040888963407ULL;
#if defined(__GNUC__) || defined(__clang__)
        __asm__ volatile("" : "+r"(x));  // keep the loop: no closed form, no vectorisation
#endif
    }
    return x;
}

/// Items [begin, end) of one range. Each item's chain starts from a value that depends on the
/// previous item's result through `x & zero` (zero is 0, loaded at run time): the value is
/// that of the item alone, whatever the split, but the processor cannot overlap consecutive
/// items' chains, so a short item costs its calibrated time (independent 20 ns chains run about
/// twice as fast, two at a time).
inline void run_items(const RangeContext& c, int begin, int end) noexcept {
    const std::uint64_t iterations = c.w->iterations;
    const std::uint64_t zero = c.w->zero;
    std::uint64_t x = 0;
    for (int i = begin; i < end; ++i) {
        const std::uint64_t seed = (c.salt ^ static_cast<std::uint64_t>(i) * 0x9e3779b97f4a7c15ull) | 1;
        x = spin_from(seed ^ (x & zero), iterations);
        c.slots[i] += x;
    }
}

inline std::uint64_t salt_of(unsigned frame, unsigned k) noexcept {
    return (std::uint64_t{frame} << 32 | k) * 0xbf58476d1ce4e5b9ull;
}

// ---- the engine side: what an engine does with its two callbacks ------------------------------

/// Box2D v3.0/v3.1 shape: one enqueue per range, the job system splits it.
struct RangeEngine {
    using TaskFn = void (*)(int begin, int end, std::uint32_t worker, void* task_context);
    void* (*enqueue)(TaskFn, int, int, void*, void*) = nullptr;
    void (*finish)(void*, void*) = nullptr;
    void* user_context = nullptr;
    int min_range = 1;
    std::vector<RangeContext> contexts;

    static void task(int begin, int end, std::uint32_t, void* ctx) {
        run_items(*static_cast<RangeContext*>(ctx), begin, end);
    }

    void frame(Workload& w, unsigned f) {
        for (unsigned k = 0; k < w.ranges; ++k) {
            RangeContext& c = contexts[k];
            c = {&w, w.range_slots(k), salt_of(f, k)};
            if (void* h = enqueue(&task, w.items, min_range, &c, user_context)) finish(h, user_context);
        }
    }
};

/// Box2D v3.2 shape: the engine splits each range into `workers` tasks and enqueues each.
struct TaskEngine {
    void* (*enqueue)(void (*)(void*), void*, void*) = nullptr;
    void (*finish)(void*, void*) = nullptr;
    void* user_context = nullptr;
    int workers = 1;
    struct Slice {
        RangeContext* range;
        int begin, end;
    };
    RangeContext context;
    std::vector<Slice> slices;
    std::vector<void*> handles;

    static void task(void* ctx) {
        const Slice& s = *static_cast<Slice*>(ctx);
        run_items(*s.range, s.begin, s.end);
    }

    void frame(Workload& w, unsigned f) {
        const int parts = std::max(1, std::min(workers, w.items));
        slices.resize(static_cast<std::size_t>(parts));
        handles.resize(static_cast<std::size_t>(parts));
        for (unsigned k = 0; k < w.ranges; ++k) {
            context = {&w, w.range_slots(k), salt_of(f, k)};
            for (int p = 0; p < parts; ++p) {
                Slice& s = slices[static_cast<std::size_t>(p)];
                s = {&context, static_cast<int>(static_cast<long long>(w.items) * p / parts),
                     static_cast<int>(static_cast<long long>(w.items) * (p + 1) / parts)};
                handles[static_cast<std::size_t>(p)] = enqueue(&task, &s, user_context);
            }
            for (void* h : handles)
                if (h != nullptr) finish(h, user_context);
        }
    }
};

/// Medians kept for the target notes: per instance, contender (runtime/strategy) and threads.
struct Medians {
    std::map<std::tuple<std::string, std::string, unsigned>, double> ns_per_frame;
};

std::string fixed(double v, int digits) {
    std::ostringstream os;
    os.setf(std::ios::fixed);
    os.precision(digits);
    os << v;
    return os.str();
}

class EmbedBench {
public:
    EmbedBench(BenchContext& ctx, const EmbedOptions& o) : ctx_(ctx), o_(o) {}

    void run() {
        for (const int n : o_.items)
            for (const unsigned cost : o_.cost_ns) {
                auto w = std::make_shared<Workload>();
                w->ranges = o_.ranges;
                w->items = n;
                w->cost_ns = cost;
                w->iterations = static_cast<std::uint64_t>(std::llround(cost * work_.loops_per_ns()));
                if (w->iterations == 0) w->iterations = 1;
                const double frame_ns = static_cast<double>(o_.ranges) * n * cost;
                w->frames = o_.frames != 0 ? o_.frames
                                           : static_cast<unsigned>(std::clamp(40e6 / frame_ns, 2.0, 2000.0));
                w->slots.assign(static_cast<std::size_t>(o_.ranges) * static_cast<std::size_t>(n), 0);
                const std::uint64_t expected = serial_value(*w);
                const std::string shape = "n=" + std::to_string(n) + ",cost=" + std::to_string(cost);
                shapes_.push_back(shape);
                range_us_[shape] = static_cast<double>(n) * cost / 1000.0;
                for (const unsigned threads : ctx_.options().threads) compare(w, shape, threads, expected);
            }
        target_notes();
    }

private:
    [[nodiscard]] unsigned min_threads() const {
        const auto& ts = ctx_.options().threads;
        return *std::min_element(ts.begin(), ts.end());
    }

    static std::uint64_t serial_value(Workload& w) {
        w.reset();
        serial_frames(w);
        return w.sum();
    }

    static void serial_frames(Workload& w) {
        for (unsigned f = 0; f < w.frames; ++f)
            for (unsigned k = 0; k < w.ranges; ++k) run_items({&w, w.range_slots(k), salt_of(f, k)}, 0, w.items);
    }

    Contender contender(const std::shared_ptr<Workload>& w, const std::string& shape, const std::string& runtime,
                        const std::string& strategy, unsigned threads, std::uint64_t expected) {
        Contender c;
        c.record.bench = "embed";
        c.record.runtime = runtime;
        c.record.strategy = strategy;
        c.record.threads = threads;
        c.record.tasks = w->total_items();
        c.record.extra["shape"] = shape;
        c.expected = expected;
        c.prepare = [w] { w->reset(); };
        c.after = [] { settle_process(); };
        c.finish = [w] { return w->sum(); };
        c.annotate = [this, w, shape, runtime, strategy, threads](Record& r) {
            const double median_ns = median_of(r.timing.rep_ns);
            const double per_frame = median_ns / w->frames;
            r.extra["frames_per_s"] = per_frame > 0 ? std::round(1e9 / per_frame * 10) / 10 : 0.0;
            r.extra["range_us"] = static_cast<double>(w->items) * w->cost_ns / 1000.0;
            r.extra["frames"] = w->frames;
            r.extra["ranges"] = w->ranges;
            r.extra["items"] = w->items;
            r.extra["cost_ns"] = w->cost_ns;
            medians_.ns_per_frame[{shape, runtime + " " + strategy, threads}] = per_frame;
        };
        return c;
    }

    void compare(const std::shared_ptr<Workload>& w, const std::string& shape, unsigned threads,
                 std::uint64_t expected) {
        std::vector<Contender> cs;
        if (ctx_.wants("serial") && threads == min_threads()) {
            Contender c = contender(w, shape, "serial", "loop", 1, expected);
            c.run = [w] {
                serial_frames(*w);
                return std::uint64_t{0};
            };
            cs.push_back(std::move(c));
        }
        if (ctx_.wants("settee")) {
            for (const auto& cfg : ctx_.settee_configs()) {
                if (ctx_.skip_serial_kind(cfg.kind, threads)) continue;
                const unsigned t = cfg.kind == scheduler::ExecutorKind::serial ? 1 : threads;
                std::shared_ptr<scheduler::Executor> exec = ctx_.make_executor(cfg.kind, t, cfg.asymmetric_fences);
                bool can_attach = exec->attach();
                if (can_attach) exec->detach();
                for (const bool attached : {false, true}) {
                    if (attached && !can_attach) continue;
                    const std::string suffix = attached ? "/attached" : "";
                    cs.push_back(range_contender(w, shape, cfg.name + "/ranges" + suffix, t, expected, exec, attached));
                    cs.push_back(task_contender(w, shape, cfg.name + "/tasks" + suffix, t, expected, exec, attached));
                }
            }
        }
#ifdef SETTEE_BENCH_HAS_TBB
        if (ctx_.wants("tbb")) {
            auto env = std::make_shared<TbbEnv>(threads);
            Contender c = contender(w, shape, "tbb", "parallel_for", threads, expected);
            c.run = [env, w] {
                for (unsigned f = 0; f < w->frames; ++f)
                    env->arena.execute([&] {
                        for (unsigned k = 0; k < w->ranges; ++k) {
                            const RangeContext rc{w.get(), w->range_slots(k), salt_of(f, k)};
                            tbb::parallel_for(tbb::blocked_range<int>(0, w->items),
                                              [&rc](const tbb::blocked_range<int>& r) { run_items(rc, r.begin(), r.end()); });
                        }
                    });
                return std::uint64_t{0};
            };
            c.record.extra["tbb_version"] = TBB_VERSION_STRING;
            cs.push_back(std::move(c));
        }
#endif
#ifdef SETTEE_BENCH_HAS_OMP
        if (ctx_.wants("omp")) {
            omp_set_dynamic(0);
            Contender c = contender(w, shape, "omp", "parallel+for", threads, expected);
            c.run = [threads, w] {
                Workload& wl = *w;
                for (unsigned f = 0; f < wl.frames; ++f) {
#pragma omp parallel num_threads(threads)
                    {
                        // schedule(static) by hand, one contiguous block per thread: run_items
                        // must see a block, not one item at a time (see its comment).
                        const int blocks = omp_get_num_threads();
                        for (unsigned k = 0; k < wl.ranges; ++k) {
                            const RangeContext rc{&wl, wl.range_slots(k), salt_of(f, k)};
                            const long long n = wl.items;
#pragma omp for schedule(static)
                            for (int b = 0; b < blocks; ++b)
                                run_items(rc, static_cast<int>(n * b / blocks), static_cast<int>(n * (b + 1) / blocks));
                        }
                    }
                }
                return std::uint64_t{0};
            };
            c.record.extra["omp_impl"] = kOmpImpl;
            cs.push_back(std::move(c));
        }
#endif
        run_contenders(ctx_, cs);
    }

    Contender range_contender(const std::shared_ptr<Workload>& w, const std::string& shape, const std::string& name,
                              unsigned threads, std::uint64_t expected, std::shared_ptr<scheduler::Executor> exec,
                              bool attached) {
        Contender c = contender(w, shape, "settee", name, threads, expected);
        auto adapter = std::make_shared<runtime::CallbackAdapter>(*exec);
        auto engine = std::make_shared<RangeEngine>();
        engine->enqueue = &runtime::CallbackAdapter::enqueue_callback;
        engine->finish = &runtime::CallbackAdapter::finish_callback;
        engine->user_context = adapter.get();
        engine->min_range = o_.min_range;
        engine->contexts.resize(w->ranges);
        c.run = [exec, adapter, engine, w, attached] {
            if (attached) {
                scheduler::ScopedAttach seat{*exec};
                for (unsigned f = 0; f < w->frames; ++f) engine->frame(*w, f);
            } else {
                for (unsigned f = 0; f < w->frames; ++f) engine->frame(*w, f);
            }
            return std::uint64_t{0};
        };
        c.record.extra["min_range"] = o_.min_range;
        return c;
    }

    Contender task_contender(const std::shared_ptr<Workload>& w, const std::string& shape, const std::string& name,
                             unsigned threads, std::uint64_t expected, std::shared_ptr<scheduler::Executor> exec,
                             bool attached) {
        Contender c = contender(w, shape, "settee", name, threads, expected);
        auto adapter = std::make_shared<runtime::TaskCallbackAdapter>(*exec);
        auto engine = std::make_shared<TaskEngine>();
        engine->enqueue = &runtime::TaskCallbackAdapter::enqueue_callback;
        engine->finish = &runtime::TaskCallbackAdapter::finish_callback;
        engine->user_context = adapter.get();
        engine->workers = static_cast<int>(adapter->concurrency());
        c.run = [exec, adapter, engine, w, attached] {
            if (attached) {
                scheduler::ScopedAttach seat{*exec};
                for (unsigned f = 0; f < w->frames; ++f) engine->frame(*w, f);
            } else {
                for (unsigned f = 0; f < w->frames; ++f) engine->frame(*w, f);
            }
            return std::uint64_t{0};
        };
        return c;
    }

    /// The targets, per instance, from the medians of this run.
    void target_notes() {
        const auto& m = medians_.ns_per_frame;
        std::vector<std::string> settee_names;
        for (const auto& [key, value] : m)
            if (std::get<1>(key).rfind("settee ", 0) == 0 &&
                std::find(settee_names.begin(), settee_names.end(), std::get<1>(key)) == settee_names.end())
                settee_names.push_back(std::get<1>(key));
        for (const std::string& shape : shapes_) {
            for (const unsigned t : ctx_.options().threads) {
                const auto ref = m.find({shape, "tbb parallel_for", t});
                if (ref == m.end()) continue;
                std::string line = "embed " + shape + " T=" + std::to_string(t) + ": per frame vs tbb (target <= 1):";
                for (const std::string& s : settee_names) {
                    const auto it = m.find({shape, s, t});
                    if (it == m.end()) continue;
                    const double r = it->second / ref->second;
                    line += " " + s.substr(7) + " " + fixed(r, 3) + (r <= 1.0 ? "" : " (missed)");
                }
                ctx_.reporter().note(line);
            }
            if (range_us_[shape] < 50.0) continue;
            std::string line = "embed " + shape + " (" + fixed(range_us_[shape], 0) +
                               " us per range): speedup 1 -> 2 threads (target >= 1.6):";
            bool any = false;
            for (const auto& [key, one] : m) {
                if (std::get<0>(key) != shape || std::get<2>(key) != 1) continue;
                const auto two = m.find({shape, std::get<1>(key), 2});
                if (two == m.end() || two->second <= 0) continue;
                const double s = one / two->second;
                line += " " + std::get<1>(key) + " " + fixed(s, 3) + (s >= 1.6 ? "" : " (missed)");
                any = true;
            }
            if (any) ctx_.reporter().note(line);
        }
    }

    BenchContext& ctx_;
    const EmbedOptions& o_;
    const runtime::BusyWork work_;
    Medians medians_;
    std::vector<std::string> shapes_;
    std::map<std::string, double> range_us_;
};

}  // namespace

void register_embed(CLI::App& app, BenchContext& ctx) {
    auto opts = std::make_shared<EmbedOptions>();
    CLI::App* sub = app.add_subcommand(
        "embed", "An engine's stepping thread handing K parallel ranges per frame to the job system (physics step)");
    sub->add_option("--ranges", opts->ranges, "Ranges per frame (K), run one after another")
        ->check(CLI::Range(1u, 100000u))
        ->capture_default_str();
    sub->add_option("--items", opts->items, "Items per range (N), comma-separated: one instance each")
        ->delimiter(',')
        ->check(CLI::Range(1, 1 << 26))
        ->capture_default_str();
    sub->add_option("--cost-ns", opts->cost_ns, "Busy work per item in ns, comma-separated: one instance each")
        ->delimiter(',')
        ->check(CLI::Range(1u, 1000000u))
        ->capture_default_str();
    sub->add_option("--frames", opts->frames, "Frames per repetition; 0: about 40 ms of item work (2..2000)")
        ->capture_default_str();
    sub->add_option("--min-range", opts->min_range, "min_range the engine passes with each range (ranges shape)")
        ->check(CLI::Range(1, 1 << 26))
        ->capture_default_str();
    ctx.add_command(sub, [&ctx, opts] { EmbedBench{ctx, *opts}.run(); });
}

}  // namespace settee::bench

#endif  // SETTEE_BENCH_HAS_RUNTIME
