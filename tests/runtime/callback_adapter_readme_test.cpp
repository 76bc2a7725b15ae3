// The embedding example of runtime/README.md ("Embedding another engine"), compiled against
// stand-ins for Box2D's world definition in both task-callback versions, so the example cannot
// rot: the stand-ins declare Box2D's C callback types and b2WorldDef's task fields with Box2D's
// names and signatures (v3.1's range callbacks, v3.2's opaque tasks), and a small "step" then
// drives the callbacks as Box2D does. Keep the lines between BEGIN/END README identical to the
// README's code block.
#include <catch2/catch.hpp>

#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "settee/runtime/callback_adapter.hpp"
#include "settee/scheduler/scheduler.hpp"

namespace box2d_v3_1 {
extern "C" {
typedef void b2TaskCallback(int startIndex, int endIndex, uint32_t workerIndex, void* taskContext);
typedef void* b2EnqueueTaskCallback(b2TaskCallback* task, int itemCount, int minRange, void* taskContext,
                                    void* userContext);
typedef void b2FinishTaskCallback(void* userTask, void* userContext);
}
struct b2WorldDef {
    int workerCount = 1;
    b2EnqueueTaskCallback* enqueueTask = nullptr;
    b2FinishTaskCallback* finishTask = nullptr;
    void* userTaskContext = nullptr;
};
inline b2WorldDef b2DefaultWorldDef() { return {}; }
}  // namespace box2d_v3_1

namespace box2d_v3_2 {
extern "C" {
typedef void b2TaskCallback(void* taskContext);
typedef void* b2EnqueueTaskCallback(b2TaskCallback* task, void* taskContext, void* userContext);
typedef void b2FinishTaskCallback(void* userTask, void* userContext);
}
struct b2WorldDef {
    int workerCount = 1;
    b2EnqueueTaskCallback* enqueueTask = nullptr;
    b2FinishTaskCallback* finishTask = nullptr;
    void* userTaskContext = nullptr;
};
inline b2WorldDef b2DefaultWorldDef() { return {}; }
}  // namespace box2d_v3_2

namespace {

struct Marks {
    std::vector<std::atomic<int>> hits;
    std::uint32_t worker_count = 0;
    std::atomic<int> bad_worker{0};
};

void mark_range(int begin, int end, uint32_t worker, void* ctx) {
    auto& m = *static_cast<Marks*>(ctx);
    if (worker >= m.worker_count) m.bad_worker.fetch_add(1);
    for (int i = begin; i < end; ++i) m.hits[static_cast<std::size_t>(i)].fetch_add(1, std::memory_order_relaxed);
}

struct Slice {
    Marks* marks;
    int begin, end;
};

void mark_slice(void* ctx) {
    auto& s = *static_cast<Slice*>(ctx);
    for (int i = s.begin; i < s.end; ++i) s.marks->hits[static_cast<std::size_t>(i)].fetch_add(1, std::memory_order_relaxed);
}

/// What Box2D v3.1 does with the fields: enqueue a range, finish the handle when not null.
void step(const box2d_v3_1::b2WorldDef& def, Marks& m, int items) {
    m.worker_count = static_cast<std::uint32_t>(def.workerCount);
    void* task = def.enqueueTask(&mark_range, items, 16, &m, def.userTaskContext);
    if (task != nullptr) def.finishTask(task, def.userTaskContext);
}

/// What Box2D v3.2 does: split the work itself, one task per worker, then finish each.
void step(const box2d_v3_2::b2WorldDef& def, Marks& m, int items) {
    std::vector<Slice> slices;
    for (int w = 0; w < def.workerCount; ++w) slices.push_back({&m, items * w / def.workerCount, items * (w + 1) / def.workerCount});
    std::vector<void*> tasks;
    for (Slice& s : slices) tasks.push_back(def.enqueueTask(&mark_slice, &s, def.userTaskContext));
    for (void* t : tasks)
        if (t != nullptr) def.finishTask(t, def.userTaskContext);
}

bool all_once(Marks& m) {
    for (auto& h : m.hits)
        if (h.exchange(0) != 1) return false;
    return true;
}

}  // namespace

TEST_CASE("the README's embedding example compiles against both Box2D task seams and runs", "[concurrency][adapter]") {
    for (const unsigned threads : {1u, 2u, 4u}) {
        settee::scheduler::Options options;
        options.threads = threads;
        std::unique_ptr<settee::scheduler::Executor> exec = settee::scheduler::make_executor(options);
        constexpr int items = 1000;
        Marks marks;
        marks.hits = std::vector<std::atomic<int>>(items);
        INFO(threads << " threads");
        {
            using namespace box2d_v3_1;
            // BEGIN README (ranges)
            // Box2D v3.0, v3.1: the engine hands over ranges; settee splits them into jobs.
            settee::runtime::CallbackAdapter adapter{*exec};
            b2WorldDef def = b2DefaultWorldDef();
            def.workerCount = static_cast<int>(adapter.worker_count());
            def.enqueueTask = &settee::runtime::CallbackAdapter::enqueue_callback;
            def.finishTask = &settee::runtime::CallbackAdapter::finish_callback;
            def.userTaskContext = &adapter;
            // END README
            for (int frame = 0; frame < 5; ++frame) {
                step(def, marks, items);
                CHECK(all_once(marks));
            }
            CHECK(marks.bad_worker.load() == 0);
        }
        {
            using namespace box2d_v3_2;
            // BEGIN README (tasks)
            // Box2D v3.2 on: the engine hands over tasks it split itself; each one is a job.
            settee::runtime::TaskCallbackAdapter tasks{*exec};
            b2WorldDef def = b2DefaultWorldDef();
            def.workerCount = static_cast<int>(tasks.concurrency());
            def.enqueueTask = &settee::runtime::TaskCallbackAdapter::enqueue_callback;
            def.finishTask = &settee::runtime::TaskCallbackAdapter::finish_callback;
            def.userTaskContext = &tasks;
            // END README
            for (int frame = 0; frame < 5; ++frame) {
                step(def, marks, items);
                CHECK(all_once(marks));
            }
        }
    }
}
