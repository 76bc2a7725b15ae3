// Engines whose tasks must run at the same time: every task of a group spins until all of the
// group's tasks have started (a solver stage barrier, as Box2D's solver workers wait for each
// other). If the adapter ran one of them inline, or serialised them, the group would never
// complete. Both callback shapes, on the work-stealing (random, locality) and central executors
// with 2, 4 and 8 threads, with groups as large as the executor's concurrency; and what happens
// where the concurrency is too small (one thread, serial).
//
// A task gives up after `patience` instead of spinning forever, so a serialising adapter (or an
// executor that leaves a worker asleep) fails with a message instead of a ctest timeout.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "settee/runtime/callback_adapter.hpp"
#include "settee/scheduler/scoped_attach.hpp"
#include "settee/scheduler/task.hpp"
#include "test_executors.hpp"

using namespace settee::runtime;
using namespace settee::runtime::test;
using settee::scheduler::ExecutorKind;

namespace {

/// True on the engine's thread while it is inside an enqueue callback.
thread_local bool tl_in_spin_enqueue = false;

/// What one group of spinning tasks saw. Written by the tasks, read by the engine thread after
/// finish() (which orders the tasks' writes before its return).
struct GroupStats {
    std::atomic<int> gave_up{0};         ///< tasks whose siblings did not all start in time
    std::atomic<int> ran_in_enqueue{0};  ///< tasks run inline inside enqueue
    std::atomic<int> running{0};
    std::atomic<int> max_running{0};     ///< most tasks of the group seen running at once
};

/// A group of `k` tasks that each arrive, then spin until all k have arrived. Reset by the
/// engine thread before it enqueues the group (the submits publish the reset to the tasks).
struct SpinGroup {
    int k = 0;
    std::chrono::milliseconds patience{5000};
    std::atomic<int> arrived{0};
    GroupStats* stats = nullptr;

    void reset(int group_size) noexcept {
        k = group_size;
        arrived.store(0, std::memory_order_relaxed);  // relaxed: published by the submits that follow
    }

    void arrive_and_wait() noexcept {
        if (tl_in_spin_enqueue) stats->ran_in_enqueue.fetch_add(1);
        const int now = stats->running.fetch_add(1) + 1;
        int seen = stats->max_running.load();
        while (now > seen && !stats->max_running.compare_exchange_weak(seen, now)) {
        }
        arrived.fetch_add(1);
        const auto deadline = std::chrono::steady_clock::now() + patience;
        while (arrived.load() < k) {
            if (std::chrono::steady_clock::now() > deadline) {
                stats->gave_up.fetch_add(1);
                break;
            }
            std::this_thread::yield();  // 8 spinning threads share 2 cores here
        }
        stats->running.fetch_sub(1);
    }
};

/// Items of one frame, each visited exactly once per pass.
struct Items {
    explicit Items(int n) : visits(static_cast<std::size_t>(n)) {}
    std::vector<std::atomic<int>> visits;
    void visit(int begin, int end) noexcept {
        for (int i = begin; i < end; ++i)
            visits[static_cast<std::size_t>(i)].fetch_add(1, std::memory_order_relaxed);  // relaxed: read after finish()
    }
    [[nodiscard]] int size() const noexcept { return static_cast<int>(visits.size()); }
};

/// Slice t of k of [0, n).
int slice_begin(int n, int k, int t) { return static_cast<int>(static_cast<long long>(n) * t / k); }

/// Context of one spinning task: its group and the slice of items it visits after the barrier.
struct SpinTask {
    SpinGroup* group;
    Items* items;
    int begin, end;
};

// ---- range shape (Box2D v3.0, v3.1) ------------------------------------------------------------

struct RangeEngine {
    using TaskFn = void (*)(int begin, int end, std::uint32_t worker, void* task_context);
    using EnqueueFn = void* (*)(TaskFn task, int item_count, int min_range, void* task_context, void* user_context);
    using FinishFn = void (*)(void* user_task, void* user_context);
    EnqueueFn enqueue = nullptr;
    FinishFn finish = nullptr;
    void* user_context = nullptr;

    void* call_enqueue(TaskFn fn, int n, int min_range, void* ctx) {
        tl_in_spin_enqueue = true;
        void* h = enqueue(fn, n, min_range, ctx, user_context);
        tl_in_spin_enqueue = false;
        return h;
    }

    // Solver style: one single-item range per task (Box2D v3.0 enqueues its solver workers so).
    static void solver_task(int begin, int end, std::uint32_t, void* ctx) {
        auto& t = *static_cast<SpinTask*>(ctx);
        if (begin != 0 || end != 1) t.group->stats->gave_up.fetch_add(1000);  // its one item, or a loud failure
        t.group->arrive_and_wait();
        t.items->visit(t.begin, t.end);
    }

    // One range of k items split by the executor, one spinning item per chunk.
    struct Split {
        SpinGroup* group;
        Items* items;
    };
    static void split_task(int begin, int end, std::uint32_t, void* ctx) {
        auto& s = *static_cast<Split*>(ctx);
        for (int t = begin; t < end; ++t) {
            s.group->arrive_and_wait();
            s.items->visit(slice_begin(s.items->size(), s.group->k, t), slice_begin(s.items->size(), s.group->k, t + 1));
        }
    }

    /// One frame: a solver group of k single-item ranges, then one range of k items with
    /// min_range 1 (k chunks when the adapter splits into at least k).
    void frame(int k, SpinGroup& group, Items& items) {
        group.reset(k);
        std::vector<SpinTask> tasks;
        for (int t = 0; t < k; ++t)
            tasks.push_back({&group, &items, slice_begin(items.size(), k, t), slice_begin(items.size(), k, t + 1)});
        std::vector<void*> handles;
        for (SpinTask& t : tasks) handles.push_back(call_enqueue(&solver_task, 1, 1, &t));
        for (void* h : handles)
            if (h != nullptr) finish(h, user_context);
        group.reset(k);
        Split split{&group, &items};
        if (void* h = call_enqueue(&split_task, k, 1, &split)) finish(h, user_context);
    }
};

// ---- opaque-task shape (Box2D v3.2 on) ---------------------------------------------------------

struct TaskEngine {
    using TaskFn = void (*)(void* task_context);
    using EnqueueFn = void* (*)(TaskFn task, void* task_context, void* user_context);
    using FinishFn = void (*)(void* user_task, void* user_context);
    EnqueueFn enqueue = nullptr;
    FinishFn finish = nullptr;
    void* user_context = nullptr;

    static void task(void* ctx) {
        auto& t = *static_cast<SpinTask*>(ctx);
        t.group->arrive_and_wait();
        t.items->visit(t.begin, t.end);
    }

    /// One frame: the engine splits the items into k tasks itself (one per worker) and they
    /// wait for each other before visiting their slices; visited twice per frame.
    void frame(int k, SpinGroup& group, Items& items) {
        for (int pass = 0; pass < 2; ++pass) {
            group.reset(k);
            std::vector<SpinTask> tasks;
            for (int t = 0; t < k; ++t)
                tasks.push_back({&group, &items, slice_begin(items.size(), k, t), slice_begin(items.size(), k, t + 1)});
            std::vector<void*> handles;
            for (SpinTask& t : tasks) {
                tl_in_spin_enqueue = true;
                handles.push_back(enqueue(&task, &t, user_context));
                tl_in_spin_enqueue = false;
            }
            for (void* h : handles)
                if (h != nullptr) finish(h, user_context);
        }
    }
};

std::string describe_stats(settee::scheduler::Executor& exec) {
    std::ostringstream os;
    const auto stats = exec.worker_stats();
    for (std::size_t w = 0; w < stats.size(); ++w)
        os << " [w" << w << " jobs " << stats[w].jobs << " parks " << stats[w].parks << "]";
    return os.str();
}

enum class EngineShape { ranges, tasks };

struct RunResult {
    int gave_up = 0, ran_in_enqueue = 0, max_running = 0, wrong_items = 0;
};

/// Runs `frames` frames of a spinning engine of the given shape with groups of `k` tasks on a
/// fresh adapter; counts the items not visited exactly once per pass. Unless `expect_give_up`,
/// stops after the first frame in which a task gave up (one is enough to fail, and each costs
/// the patience).
RunResult run_engine(settee::scheduler::Executor& exec, EngineShape shape, int k, int frames,
                     std::chrono::milliseconds patience, bool expect_give_up = false, int item_count = 997) {
    GroupStats stats;
    SpinGroup group;
    group.patience = patience;
    group.stats = &stats;
    Items items(item_count);
    RunResult r;
    if (shape == EngineShape::ranges) {
        CallbackAdapter adapter(exec);
        RangeEngine engine;
        engine.enqueue = &CallbackAdapter::enqueue_callback;
        engine.finish = &CallbackAdapter::finish_callback;
        engine.user_context = &adapter;
        for (int f = 0; f < frames && (f == 0 || stats.gave_up.load() == 0 || expect_give_up); ++f) {
            engine.frame(k, group, items);
            // Both parts of the frame visited every item once: 2 visits each.
            for (auto& v : items.visits) r.wrong_items += v.exchange(0) != 2;
        }
    } else {
        TaskCallbackAdapter adapter(exec);
        TaskEngine engine;
        engine.enqueue = &TaskCallbackAdapter::enqueue_callback;
        engine.finish = &TaskCallbackAdapter::finish_callback;
        engine.user_context = &adapter;
        for (int f = 0; f < frames && (f == 0 || stats.gave_up.load() == 0 || expect_give_up); ++f) {
            engine.frame(k, group, items);
            for (auto& v : items.visits) r.wrong_items += v.exchange(0) != 2;
        }
    }
    r.gave_up = stats.gave_up.load();
    r.ran_in_enqueue = stats.ran_in_enqueue.load();
    r.max_running = stats.max_running.load();
    return r;
}

const char* shape_name(EngineShape s) { return s == EngineShape::ranges ? "ranges" : "tasks"; }

}  // namespace

TEST_CASE("spinning engine tasks run at the same time through both adapter shapes", "[concurrency][adapter]") {
    for (const ExecutorKind s : {ExecutorKind::work_stealing, ExecutorKind::work_stealing_locality, ExecutorKind::central_queue})
        for (const unsigned threads : {2u, 4u, 8u})
            for (const EngineShape shape : {EngineShape::ranges, EngineShape::tasks}) {
                const ExecutorConfig cfg{s, threads};
                auto exec = cfg.make();
                const int k = static_cast<int>(exec->concurrency());  // the largest group it can serve
                const RunResult r = run_engine(*exec, shape, k, 40, std::chrono::milliseconds(5000));
                INFO(cfg.describe() << " " << shape_name(shape) << " group of " << k << ":" << describe_stats(*exec));
                CHECK(r.gave_up == 0);
                CHECK(r.ran_in_enqueue == 0);
                CHECK(r.max_running == k);
                CHECK(r.wrong_items == 0);
            }
}

TEST_CASE("a spinning engine stepped from inside a pool job", "[concurrency][adapter]") {
    // The engine's thread owns a slot, so its submits go to its own deque with the pool's wake
    // hint (see the adapter's header, "Known hazard"). The stepping job holds a slot and helps
    // while it finishes, so groups as large as the concurrency still fit.
    for (const ExecutorKind s : {ExecutorKind::work_stealing, ExecutorKind::work_stealing_locality, ExecutorKind::central_queue})
        for (const unsigned threads : {2u, 4u, 8u})
            for (const EngineShape shape : {EngineShape::ranges, EngineShape::tasks}) {
                const ExecutorConfig cfg{s, threads};
                auto exec = cfg.make();
                const int k = static_cast<int>(exec->concurrency());
                RunResult r;
                settee::scheduler::Task root{*exec, [&] {
                                                 r = run_engine(*exec, shape, k, 40, std::chrono::milliseconds(5000));
                                             }};
                root.fork();
                root.join();
                INFO(cfg.describe() << " " << shape_name(shape) << " group of " << k << ":" << describe_stats(*exec));
                CHECK(r.gave_up == 0);
                CHECK(r.ran_in_enqueue == 0);
                CHECK(r.max_running == k);
                CHECK(r.wrong_items == 0);
            }
}

TEST_CASE("a spinning engine stepped from an attached thread", "[concurrency][adapter]") {
    // The stepping thread holds slot 0 for the whole run (ScopedAttach), so, as on a worker, its
    // submits go to its own deque with the wake hint. The central queue refuses to attach and
    // runs the same engine through its shared path.
    for (const ExecutorKind s : {ExecutorKind::work_stealing, ExecutorKind::work_stealing_locality, ExecutorKind::central_queue})
        for (const unsigned threads : {2u, 4u, 8u})
            for (const EngineShape shape : {EngineShape::ranges, EngineShape::tasks}) {
                const ExecutorConfig cfg{s, threads};
                auto exec = cfg.make();
                const int k = static_cast<int>(exec->concurrency());
                RunResult r;
                bool attached = false;
                {
                    settee::scheduler::ScopedAttach seat{*exec};
                    attached = seat.attached();
                    r = run_engine(*exec, shape, k, 40, std::chrono::milliseconds(5000));
                }
                INFO(cfg.describe() << " " << shape_name(shape) << " group of " << k << (attached ? " attached" : "")
                                    << ":" << describe_stats(*exec));
                CHECK(attached == (s != ExecutorKind::central_queue));
                CHECK(r.gave_up == 0);
                CHECK(r.ran_in_enqueue == 0);
                CHECK(r.max_running == k);
                CHECK(r.wrong_items == 0);
            }
}

TEST_CASE("spinning groups larger than the concurrency cannot run: one thread and serial", "[adapter]") {
    // Documented in callback_adapter.hpp: with one thread the tasks run one after another inside
    // finish() (a pool) or inside enqueue() (serial), so a group of two tasks that wait for each
    // other makes no progress; each task here gives up after a short patience instead. A group
    // of one still works, and every item is still visited exactly once.
    const std::chrono::milliseconds patience(20);
    for (const ExecutorConfig cfg : {ExecutorConfig{ExecutorKind::work_stealing, 1}, ExecutorConfig{ExecutorKind::work_stealing_locality, 1},
                                     ExecutorConfig{ExecutorKind::central_queue, 1}, ExecutorConfig{ExecutorKind::serial, 1}})
        for (const EngineShape shape : {EngineShape::ranges, EngineShape::tasks}) {
            auto exec = cfg.make();
            REQUIRE(exec->concurrency() == 1);
            const bool serial = cfg.kind == ExecutorKind::serial;
            INFO(cfg.describe() << " " << shape_name(shape));
            const RunResult one = run_engine(*exec, shape, 1, 3, patience, true);
            CHECK(one.gave_up == 0);
            CHECK(one.max_running == 1);
            CHECK(one.wrong_items == 0);
            // 3 frames x 2 passes of one task; only the serial executor runs them inside enqueue.
            CHECK(one.ran_in_enqueue == (serial ? 6 : 0));

            const RunResult two = run_engine(*exec, shape, 2, 3, patience, true);
            // Each pass: the first task waits out its patience alone, the second finds both arrived.
            CHECK(two.gave_up == 3 * 2);
            CHECK(two.max_running == 1);
            CHECK(two.wrong_items == 0);
            CHECK(two.ran_in_enqueue == (serial ? 12 : 0));
        }
}
