// The callback adapter runs an engine whose task seam is enqueue/finish callbacks (the shape of
// Box2D v3's enqueueTask/finishTask) on a settee executor.
#include <catch2/catch.hpp>

#include <atomic>
#include <cstdint>
#include <vector>

#include "settee/runtime/callback_adapter.hpp"
#include "test_executors.hpp"

using namespace settee::runtime;
using namespace settee::runtime::test;

namespace {

/// A tiny engine that knows nothing of settee: it parallelises its loops through two
/// callbacks and a user context, as Box2D does.
struct FakeEngine {
    using TaskFn = void (*)(int begin, int end, std::uint32_t worker, void* task_context);
    using EnqueueFn = void* (*)(TaskFn task, int item_count, int min_range, void* task_context, void* user_context);
    using FinishFn = void (*)(void* user_task, void* user_context);

    EnqueueFn enqueue = nullptr;
    FinishFn finish = nullptr;
    void* user_context = nullptr;
    std::uint32_t worker_count = 1;

    struct Stage {
        const std::vector<std::uint64_t>* in;
        std::vector<std::uint64_t>* out;
        std::vector<std::atomic<int>>* visits;
        std::atomic<int>* bad_worker;
        std::uint32_t worker_count;
    };

    static void square(int begin, int end, std::uint32_t worker, void* ctx) {
        auto& s = *static_cast<Stage*>(ctx);
        if (worker >= s.worker_count) s.bad_worker->fetch_add(1);
        for (int i = begin; i < end; ++i) {
            const auto k = static_cast<std::size_t>(i);
            (*s.out)[k] = (*s.in)[k] * (*s.in)[k];
            (*s.visits)[k].fetch_add(1, std::memory_order_relaxed);  // relaxed: read after finish()
        }
    }

    /// One "step": several stages in flight at once, then finished in reverse order.
    void step(std::vector<Stage>& stages, int items, int min_range) {
        std::vector<void*> handles;
        for (Stage& s : stages) handles.push_back(enqueue(&square, items, min_range, &s, user_context));
        for (auto it = handles.rbegin(); it != handles.rend(); ++it)
            if (*it != nullptr) finish(*it, user_context);
    }
};

}  // namespace

TEST_CASE("an enqueue/finish engine runs on settee executors through the adapter", "[concurrency][adapter]") {
    constexpr int items = 10000;
    for (const ExecutorConfig& cfg : all_executor_configs()) {
        auto exec = cfg.make();
        CallbackAdapter adapter(*exec, 4);  // fewer records than stages: the inline fallback runs too
        FakeEngine engine;
        engine.enqueue = &CallbackAdapter::enqueue_callback;
        engine.finish = &CallbackAdapter::finish_callback;
        engine.user_context = &adapter;
        engine.worker_count = adapter.worker_count();

        std::vector<std::uint64_t> in(items);
        for (int i = 0; i < items; ++i) in[static_cast<std::size_t>(i)] = static_cast<std::uint64_t>(i) * 3 + 1;
        constexpr int stage_count = 6;
        std::vector<std::vector<std::uint64_t>> outs(stage_count, std::vector<std::uint64_t>(items));
        std::vector<std::vector<std::atomic<int>>> visits;
        for (int s = 0; s < stage_count; ++s) visits.emplace_back(items);
        std::atomic<int> bad_worker{0};
        std::vector<FakeEngine::Stage> stages;
        for (int s = 0; s < stage_count; ++s)
            stages.push_back({&in, &outs[static_cast<std::size_t>(s)], &visits[static_cast<std::size_t>(s)], &bad_worker,
                              engine.worker_count});
        for (const int min_range : {1, 64, 5000, 20000}) {
            for (auto& v : visits)
                for (auto& a : v) a.store(0);
            engine.step(stages, items, min_range);
            INFO(cfg.describe() << " min_range " << min_range);
            for (int s = 0; s < stage_count; ++s)
                for (int i = 0; i < items; ++i) {
                    const auto k = static_cast<std::size_t>(i);
                    REQUIRE(visits[static_cast<std::size_t>(s)][k].load() == 1);
                    REQUIRE(outs[static_cast<std::size_t>(s)][k] == in[k] * in[k]);
                }
        }
        CHECK(bad_worker.load() == 0);
    }
}

TEST_CASE("the adapter splits a range into at most max_chunks jobs of at least min_range items", "[adapter]") {
    auto exec = ExecutorConfig{settee::scheduler::Strategy::work_stealing, 2}.make();
    CallbackAdapter adapter(*exec, 2, 3);
    struct Ctx {
        std::atomic<int> calls{0};
        std::atomic<int> smallest{1 << 30};
    } ctx;
    auto fn = [](int b, int e, std::uint32_t, void* c) {
        auto& x = *static_cast<Ctx*>(c);
        x.calls.fetch_add(1);
        int cur = x.smallest.load();
        while (e - b < cur && !x.smallest.compare_exchange_weak(cur, e - b)) {
        }
    };
    void* h = adapter.enqueue(fn, 100, 10, &ctx);
    REQUIRE(h != nullptr);
    adapter.finish(h);
    CHECK(ctx.calls.load() == 3);
    CHECK(ctx.smallest.load() >= 10);
    ctx.calls.store(0);
    CHECK(adapter.enqueue(fn, 15, 10, &ctx) == nullptr);  // one chunk only: run inline
    CHECK(ctx.calls.load() == 1);
    CHECK(adapter.enqueue(fn, 0, 10, &ctx) == nullptr);
    CHECK(ctx.calls.load() == 1);
    adapter.finish(nullptr);
}
