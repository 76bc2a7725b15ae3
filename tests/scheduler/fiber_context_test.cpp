// tests/scheduler/fiber_context_test.cpp — FiberContext: switching, hooks, migration, lifetime.
//
// Catch2 assertions are made on the test's own thread only: code running on a fiber (or on a
// helper thread) records what it saw into plain fields that the test checks afterwards, since a
// REQUIRE that throws out of a fiber entry would terminate the process.
//
// Longer than the usual file: one unit, but every scenario (a protocol step or a hazard) needs
// its own small state machine of entries and handoffs, and they read best side by side.
//
// Built unless the build says it has no fiber backend (SETTEE_HAVE_FIBERS=0); a standalone
// build that compiles a backend next to it needs no definition.
#if !defined(SETTEE_HAVE_FIBERS) || SETTEE_HAVE_FIBERS
#include "fiber_context.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <deque>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

// TSan keeps per-fiber state in mappings of its own (reused, not leaked), so the mapping count
// is only a leak check without it.
#if defined(__linux__) && !defined(__SANITIZE_THREAD__)
#define SETTEE_TEST_COUNT_MAPPINGS 1
#include <fstream>
#endif
#if defined(__unix__)
#include <sys/resource.h>
#include <sys/wait.h>
#include <csignal>
#include <unistd.h>
#endif

using settee::scheduler::detail::FiberContext;

namespace {

constexpr std::size_t kStack = 256 * 1024;

// std::this_thread::get_id() ends in pthread_self(), which glibc declares const: read it through
// an opaque call so a value from before a switch is never reused after it.
SETTEE_FIBER_OPAQUE std::thread::id current_thread_id() {
    return std::this_thread::get_id();
}

thread_local int tls_tag = 0;

SETTEE_FIBER_OPAQUE int read_tls_tag() {
    return tls_tag;
}

SETTEE_FIBER_OPAQUE void write_tls_tag(int value) {
    tls_tag = value;
}

std::uintptr_t frame_address() {
    return reinterpret_cast<std::uintptr_t>(__builtin_frame_address(0));
}

// --- ping-pong --------------------------------------------------------------------------------

struct PingPong {
    FiberContext* thread = nullptr;
    FiberContext* fiber = nullptr;
    long rounds = 0;
    long counter = 0;
    long fiber_mismatches = 0;
    bool fiber_done = false;
};

void ping_pong_entry(void* p) {
    auto& s = *static_cast<PingPong*>(p);
    for (long i = 0; i < s.rounds; ++i) {
        if (s.counter != 2 * i + 1) {
            ++s.fiber_mismatches;
        }
        ++s.counter;
        FiberContext::switch_to(s.fiber, s.thread);
    }
    s.fiber_done = true;
    FiberContext::final_switch(s.fiber, s.thread);
}

// --- hooks ------------------------------------------------------------------------------------

struct HookProbe {
    FiberContext* thread = nullptr;
    FiberContext* fiber = nullptr;
    int calls = 0;
    int last_tag = 0;
    // Set by whichever side continues; the hook checks it is still false (it runs first).
    bool target_continued = false;
    int hook_saw_target_running = 0;
    // Frame addresses: the hook's and the fiber's, to tell which stack the hook ran on.
    std::uintptr_t fiber_frame = 0;
    std::vector<std::uintptr_t> hook_frames;
    // What the fiber observed each time it continued: (calls, last_tag).
    std::vector<std::pair<int, int>> fiber_saw;
};

struct TaggedHook {
    HookProbe* probe;
    int tag;
};

void counting_hook(void* p) {
    auto* h = static_cast<TaggedHook*>(p);
    if (h->probe->target_continued) {
        ++h->probe->hook_saw_target_running;
    }
    ++h->probe->calls;
    h->probe->last_tag = h->tag;
    h->probe->hook_frames.push_back(frame_address());
}

void hook_probe_entry(void* p) {
    auto& s = *static_cast<HookProbe*>(p);
    s.target_continued = true;
    s.fiber_frame = frame_address();
    s.fiber_saw.emplace_back(s.calls, s.last_tag);
    for (int tag = 1; tag <= 3; ++tag) {
        TaggedHook back{&s, -tag};
        s.target_continued = false;
        FiberContext::switch_to(s.fiber, s.thread, &counting_hook, &back);
        s.target_continued = true;
        s.fiber_saw.emplace_back(s.calls, s.last_tag);
    }
    // One switch without a hook, then the final one with a hook.
    s.target_continued = false;
    FiberContext::switch_to(s.fiber, s.thread);
    s.target_continued = true;
    s.fiber_saw.emplace_back(s.calls, s.last_tag);
    TaggedHook last{&s, -100};
    s.target_continued = false;
    FiberContext::final_switch(s.fiber, s.thread, &counting_hook, &last);
}

// --- ring of fibers ---------------------------------------------------------------------------

struct Ring {
    FiberContext* thread = nullptr;
    std::vector<FiberContext*> fibers;
    int rounds = 0;
    long token = 0;
    long mismatches = 0;
    std::vector<int> first_round_order;
    int finished = 0;
};

struct RingMember {
    Ring* ring;
    int index;
};

void ring_entry(void* p) {
    auto& m = *static_cast<RingMember*>(p);
    Ring& r = *m.ring;
    const long size = static_cast<long>(r.fibers.size());
    FiberContext* self = r.fibers[static_cast<std::size_t>(m.index)];
    FiberContext* next =
        m.index + 1 < size ? r.fibers[static_cast<std::size_t>(m.index) + 1] : r.thread;
    for (int round = 0; round < r.rounds; ++round) {
        if (r.token != round * size + m.index) {
            ++r.mismatches;
        }
        ++r.token;
        if (round == 0) {
            r.first_round_order.push_back(m.index);
        }
        if (round + 1 < r.rounds) {
            FiberContext::switch_to(self, next);
        }
    }
    ++r.finished;
    FiberContext::final_switch(self, next);
}

// --- migration between two threads ------------------------------------------------------------

constexpr int kDone = 2;
constexpr std::uint64_t kGolden = 0x9e3779b97f4a7c15;

struct Migration {
    FiberContext* fiber = nullptr;
    int hops = 0;
    // Written by the thread that switches to the fiber, just before it switches.
    FiberContext* resumer = nullptr;
    std::thread::id resumer_id;
    int resumer_tag = 0;
    int resumer_index = 0;
    // 0 or 1: that thread may resume the fiber next; kDone: the fiber finished.
    std::atomic<int> turn{0};
    // Written by the fiber, read after both threads joined.
    int wrong_thread = 0;
    int stayed_on_thread = 0;
    int wrong_tls = 0;
    int corrupted_locals = 0;
    int hops_done = 0;
};

struct TurnHandoff {
    std::atomic<int>* turn;
    int value;
};

void publish_turn(void* p) {
    auto* h = static_cast<TurnHandoff*>(p);
    // release: pairs with the acquire load of `turn` in migration_thread(); makes the fiber's
    // saved state (stored before this hook ran) visible to the next resumer.
    h->turn->store(h->value, std::memory_order_release);
}

void migration_entry(void* p) {
    auto& m = *static_cast<Migration*>(p);
    std::array<std::uint64_t, 64> locals{};
    for (std::size_t i = 0; i < locals.size(); ++i) {
        locals[i] = kGolden * (i + 1);
    }
    std::thread::id previous{};
    for (int hop = 0; hop < m.hops; ++hop) {
        const std::thread::id here = current_thread_id();
        if (here != m.resumer_id) {
            ++m.wrong_thread;
        }
        if (hop > 0 && here == previous) {
            ++m.stayed_on_thread;
        }
        if (read_tls_tag() != m.resumer_tag) {
            ++m.wrong_tls;
        }
        for (std::size_t i = 0; i < locals.size(); ++i) {
            if (locals[i] != kGolden * (i + 1) + static_cast<std::uint64_t>(hop)) {
                ++m.corrupted_locals;
            }
            ++locals[i];
        }
        previous = here;
        ++m.hops_done;
        TurnHandoff handoff{&m.turn, 1 - m.resumer_index};
        if (hop + 1 < m.hops) {
            FiberContext::switch_to(m.fiber, m.resumer, &publish_turn, &handoff);
        }
    }
    TurnHandoff done{&m.turn, kDone};
    FiberContext::final_switch(m.fiber, m.resumer, &publish_turn, &done);
}

void migration_thread(Migration& m, int index) {
    write_tls_tag(100 + index);
    FiberContext* self = FiberContext::adopt_current_thread();
    for (;;) {
        // acquire: pairs with the release store in publish_turn().
        const int turn = m.turn.load(std::memory_order_acquire);
        if (turn == kDone) {
            break;
        }
        if (turn != index) {
            std::this_thread::yield();
            continue;
        }
        m.resumer = self;
        m.resumer_id = current_thread_id();
        m.resumer_tag = read_tls_tag();
        m.resumer_index = index;
        FiberContext::switch_to(self, m.fiber);
    }
    FiberContext::destroy(self);
}

// --- many threads sharing a queue of suspended fibers -----------------------------------------

struct Crowd;

struct Walker {
    Crowd* crowd = nullptr;
    FiberContext* self = nullptr;
    int id = 0;
    // Written by the thread that resumes this walker, before it switches.
    FiberContext* resumer = nullptr;
    int steps_done = 0;
    int corrupted = 0;
};

struct Crowd {
    int steps = 0;
    std::mutex mutex;
    std::deque<Walker*> ready;
    std::atomic<int> finished{0};
    std::vector<std::unique_ptr<Walker>> walkers;
};

void requeue(void* p) {
    auto* w = static_cast<Walker*>(p);
    std::lock_guard<std::mutex> lock(w->crowd->mutex);
    w->crowd->ready.push_back(w);
}

void count_finished(void* p) {
    auto* w = static_cast<Walker*>(p);
    // release: pairs with the acquire load of `finished` in crowd_thread(); the walker's final
    // state is complete before the test destroys it.
    w->crowd->finished.fetch_add(1, std::memory_order_release);
}

void walker_entry(void* p) {
    auto& w = *static_cast<Walker*>(p);
    const int id = w.id;
    std::uint64_t checksum = 0;
    for (int step = 0; step < w.crowd->steps; ++step) {
        if (checksum != static_cast<std::uint64_t>(id) * static_cast<std::uint64_t>(step)) {
            ++w.corrupted;
        }
        checksum += static_cast<std::uint64_t>(id);
        ++w.steps_done;
        if (step + 1 < w.crowd->steps) {
            FiberContext::switch_to(w.self, w.resumer, &requeue, &w);
        }
    }
    FiberContext::final_switch(w.self, w.resumer, &count_finished, &w);
}

void crowd_thread(Crowd& crowd) {
    FiberContext* self = FiberContext::adopt_current_thread();
    const int total = static_cast<int>(crowd.walkers.size());
    // acquire: pairs with the release increment in count_finished().
    while (crowd.finished.load(std::memory_order_acquire) < total) {
        Walker* next = nullptr;
        {
            std::lock_guard<std::mutex> lock(crowd.mutex);
            if (!crowd.ready.empty()) {
                next = crowd.ready.front();
                crowd.ready.pop_front();
            }
        }
        if (next == nullptr) {
            std::this_thread::yield();
            continue;
        }
        next->resumer = self;
        FiberContext::switch_to(self, next->self);
    }
    FiberContext::destroy(self);
}

void run_crowd(unsigned threads, int walkers, int steps) {
    Crowd crowd;
    crowd.steps = steps;
    for (int i = 0; i < walkers; ++i) {
        auto w = std::make_unique<Walker>();
        w->crowd = &crowd;
        w->id = i + 1;
        w->self = FiberContext::create(64 * 1024, &walker_entry, w.get());
        crowd.ready.push_back(w.get());
        crowd.walkers.push_back(std::move(w));
    }
    std::vector<std::thread> pool;
    for (unsigned t = 0; t < threads; ++t) {
        pool.emplace_back(crowd_thread, std::ref(crowd));
    }
    for (auto& t : pool) {
        t.join();
    }
    REQUIRE(crowd.finished.load() == walkers);
    long steps_total = 0;
    int corrupted = 0;
    for (auto& w : crowd.walkers) {
        CHECK(w->steps_done == steps);
        steps_total += w->steps_done;
        corrupted += w->corrupted;
        FiberContext::destroy(w->self);
    }
    CHECK(steps_total == static_cast<long>(walkers) * steps);
    CHECK(corrupted == 0);
    CHECK(crowd.ready.empty());
}

// --- many fibers, RAII on their stacks --------------------------------------------------------

struct Tracked {
    static inline int made = 0;
    static inline int unmade = 0;
    Tracked() { ++made; }
    ~Tracked() { ++unmade; }
    Tracked(const Tracked&) = delete;
    Tracked& operator=(const Tracked&) = delete;
};

struct Holder {
    FiberContext* thread = nullptr;
    FiberContext* self = nullptr;
    int id = 0;
    long* sum = nullptr;
};

void holder_entry(void* p) {
    auto& h = *static_cast<Holder*>(p);
    {
        Tracked tracked;
        std::vector<int> owned(16, h.id);
        FiberContext::switch_to(h.self, h.thread);
        *h.sum += owned.back();
    }
    FiberContext::final_switch(h.self, h.thread);
}

#if defined(SETTEE_TEST_COUNT_MAPPINGS)
std::size_t mapping_count() {
    std::ifstream maps("/proc/self/maps");
    std::size_t lines = 0;
    for (std::string line; std::getline(maps, line);) {
        ++lines;
    }
    return lines;
}
#endif

// --- recursion, exceptions --------------------------------------------------------------------

struct Depth {
    FiberContext* thread = nullptr;
    FiberContext* self = nullptr;
    std::uintptr_t top = 0;
    std::size_t budget = 0;
    std::size_t deepest = 0;
    int levels = 0;
    int corrupted = 0;
};

[[gnu::noinline]] void recurse(Depth& d, int level) {
    volatile unsigned char frame[512];
    for (std::size_t i = 0; i < sizeof frame; ++i) {
        frame[i] = static_cast<unsigned char>(level * 31 + static_cast<int>(i));
    }
    const std::size_t used = d.top - frame_address();
    if (used < d.budget) {
        recurse(d, level + 1);
    } else {
        d.deepest = used;
        d.levels = level;
    }
    for (std::size_t i = 0; i < sizeof frame; ++i) {
        if (frame[i] != static_cast<unsigned char>(level * 31 + static_cast<int>(i))) {
            ++d.corrupted;
        }
    }
}

void depth_entry(void* p) {
    auto& d = *static_cast<Depth*>(p);
    d.top = frame_address();
    recurse(d, 0);
    FiberContext::final_switch(d.self, d.thread);
}

struct Thrower {
    FiberContext* thread = nullptr;
    FiberContext* self = nullptr;
    std::string caught;
    int caught_before_switch = 0;
};

[[gnu::noinline]] void throw_runtime_error(const char* what) {
    throw std::runtime_error(what);
}

void thrower_entry(void* p) {
    auto& t = *static_cast<Thrower*>(p);
    try {
        throw_runtime_error("first");
    } catch (const std::runtime_error&) {
        ++t.caught_before_switch;
    }
    try {
        FiberContext::switch_to(t.self, t.thread);
        throw_runtime_error("thrown after a switch");
    } catch (const std::exception& e) {
        t.caught = e.what();
    }
    FiberContext::final_switch(t.self, t.thread);
}

#if defined(__unix__)
[[gnu::noinline]] int overflow(int level) {
    volatile unsigned char frame[1024];
    frame[0] = static_cast<unsigned char>(level);
    if (level > (1 << 28)) {
        return frame[0];
    }
    return overflow(level + 1) + frame[0];
}

void overflow_entry(void*) {
    std::_Exit(overflow(0) == 0 ? 3 : 4);
}
#endif

}  // namespace

TEST_CASE("fiber_context: ping-pong between a thread and a fiber") {
    PingPong s;
    s.rounds = 10000;
    s.thread = FiberContext::adopt_current_thread();
    s.fiber = FiberContext::create(kStack, &ping_pong_entry, &s);
    long thread_mismatches = 0;
    for (long i = 0; i < s.rounds; ++i) {
        if (s.counter != 2 * i) {
            ++thread_mismatches;
        }
        ++s.counter;
        FiberContext::switch_to(s.thread, s.fiber);
    }
    CHECK(s.counter == 2 * s.rounds);
    CHECK_FALSE(s.fiber_done);
    FiberContext::switch_to(s.thread, s.fiber);  // the fiber leaves its loop and finishes
    CHECK(s.fiber_done);
    CHECK(thread_mismatches == 0);
    CHECK(s.fiber_mismatches == 0);
    FiberContext::destroy(s.fiber);
    FiberContext::destroy(s.thread);
}

TEST_CASE("fiber_context: a hook runs once per switch, on the target's side, before it continues") {
    HookProbe s;
    s.thread = FiberContext::adopt_current_thread();
    s.fiber = FiberContext::create(kStack, &hook_probe_entry, &s);
    const std::uintptr_t thread_frame = frame_address();

    std::vector<std::pair<int, int>> thread_saw;
    for (int tag = 1; tag <= 4; ++tag) {
        TaggedHook there{&s, tag};
        s.target_continued = false;
        FiberContext::switch_to(s.thread, s.fiber, &counting_hook, &there);
        s.target_continued = true;
        thread_saw.emplace_back(s.calls, s.last_tag);
    }
    // The fourth switch had no hook on the way back; the final switch has one.
    s.target_continued = false;
    FiberContext::switch_to(s.thread, s.fiber);
    s.target_continued = true;
    thread_saw.emplace_back(s.calls, s.last_tag);

    // Fiber side: the first start ran hook 1 first; then hooks 2, 3 and 4 came after the
    // fiber's hooks -1, -2, -3; the hookless switch back left the counts as they were.
    const std::vector<std::pair<int, int>> fiber_expected{{1, 1}, {3, 2}, {5, 3}, {7, 4}, {7, 4}};
    CHECK(s.fiber_saw == fiber_expected);
    const std::vector<std::pair<int, int>> thread_expected{
        {2, -1}, {4, -2}, {6, -3}, {7, 4}, {8, -100}};
    CHECK(thread_saw == thread_expected);
    CHECK(s.calls == 8);
    CHECK(s.hook_saw_target_running == 0);

    // Hooks targeting the fiber ran on its stack (near its entry frame); hooks targeting the
    // thread ran on the thread's stack.
    REQUIRE(s.hook_frames.size() == 8);
    const auto distance = [](std::uintptr_t a, std::uintptr_t b) { return a > b ? a - b : b - a; };
    for (std::size_t i = 0; i < s.hook_frames.size(); ++i) {
        const bool to_fiber = i % 2 == 0;
        const std::uintptr_t hook = s.hook_frames[i];
        INFO("hook " << i);
        CHECK((distance(hook, s.fiber_frame) < distance(hook, thread_frame)) == to_fiber);
    }
    FiberContext::destroy(s.fiber);
    FiberContext::destroy(s.thread);
}

TEST_CASE("fiber_context: a ring of fibers switching to one another") {
    constexpr int kFibers = 8;
    Ring r;
    r.rounds = 100;
    r.thread = FiberContext::adopt_current_thread();
    std::vector<RingMember> members;
    members.reserve(kFibers);
    for (int i = 0; i < kFibers; ++i) {
        members.push_back(RingMember{&r, i});
    }
    for (RingMember& member : members) {
        r.fibers.push_back(FiberContext::create(kStack, &ring_entry, &member));
    }
    for (int round = 0; round < r.rounds; ++round) {
        FiberContext::switch_to(r.thread, r.fibers.front());
        REQUIRE(r.token == static_cast<long>(round + 1) * kFibers);
    }
    CHECK(r.mismatches == 0);
    CHECK(r.finished == kFibers);
    CHECK(r.first_round_order == std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7});
    for (FiberContext* f : r.fibers) {
        FiberContext::destroy(f);
    }
    FiberContext::destroy(r.thread);
}

TEST_CASE("fiber_context: a fiber suspended on one thread resumes on another") {
    Migration m;
    m.hops = 1000;
    m.fiber = FiberContext::create(kStack, &migration_entry, &m);
    std::thread a(migration_thread, std::ref(m), 0);
    std::thread b(migration_thread, std::ref(m), 1);
    a.join();
    b.join();
    CHECK(m.turn.load() == kDone);
    CHECK(m.hops_done == m.hops);
    CHECK(m.wrong_thread == 0);
    CHECK(m.stayed_on_thread == 0);
    CHECK(m.wrong_tls == 0);
    CHECK(m.corrupted_locals == 0);
    FiberContext::destroy(m.fiber);
}

TEST_CASE("fiber_context: fibers handed between threads through a shared queue") {
    for (unsigned threads : {1u, 2u, 4u, 8u, 32u}) {
        SECTION("threads " + std::to_string(threads)) {
            run_crowd(threads, 64, 50);
        }
    }
}

TEST_CASE("fiber_context: fibers handed between threads, long run", "[.stress]") {
    int scale = 10;
    if (const char* env = std::getenv("SETTEE_STRESS_SCALE")) {
        scale = std::max(1, std::atoi(env));
    }
    for (unsigned threads : {2u, 8u, 32u}) {
        SECTION("threads " + std::to_string(threads)) {
            run_crowd(threads, 256, 100 * scale);
        }
    }
}

TEST_CASE("fiber_context: 1000 fibers created, finished and destroyed without leaks") {
    constexpr int kFibers = 1000;
    Tracked::made = 0;
    Tracked::unmade = 0;
#if defined(SETTEE_TEST_COUNT_MAPPINGS)
    const std::size_t maps_before = mapping_count();
#endif
    FiberContext* thread = FiberContext::adopt_current_thread();
    long sum = 0;
    std::vector<Holder> holders(kFibers);
    for (int i = 0; i < kFibers; ++i) {
        Holder& h = holders[static_cast<std::size_t>(i)];
        h = Holder{thread, nullptr, i, &sum};
        h.self = FiberContext::create(64 * 1024, &holder_entry, &h);
    }
    // Start each: all suspend while holding their Tracked, so all 1000 stacks are live at once.
    for (Holder& h : holders) {
        FiberContext::switch_to(thread, h.self);
    }
    CHECK(Tracked::made == kFibers);
    CHECK(Tracked::unmade == 0);
    for (Holder& h : holders) {
        FiberContext::switch_to(thread, h.self);
    }
    CHECK(Tracked::unmade == kFibers);
    CHECK(sum == static_cast<long>(kFibers) * (kFibers - 1) / 2);
    for (Holder& h : holders) {
        FiberContext::destroy(h.self);
    }
    // Fibers that never start can be destroyed too.
    for (int i = 0; i < 100; ++i) {
        FiberContext::destroy(FiberContext::create(64 * 1024, &holder_entry, nullptr));
    }
    CHECK(Tracked::made == kFibers);
    FiberContext::destroy(thread);
#if defined(SETTEE_TEST_COUNT_MAPPINGS)
    // Each fiber stack is a mapping; 1100 leaked stacks would show as at least 1100 more lines.
    CHECK(mapping_count() < maps_before + 64);
#endif
}

TEST_CASE("fiber_context: deep recursion within the stack size") {
    constexpr std::size_t kDeepStack = 1024 * 1024;
    Depth d;
    d.budget = kDeepStack * 3 / 4;
    d.thread = FiberContext::adopt_current_thread();
    d.self = FiberContext::create(kDeepStack, &depth_entry, &d);
    FiberContext::switch_to(d.thread, d.self);
    CHECK(d.deepest >= d.budget);
    CHECK(d.levels > 100);
    CHECK(d.corrupted == 0);
    FiberContext::destroy(d.self);
    FiberContext::destroy(d.thread);
}

TEST_CASE("fiber_context: exceptions thrown and caught inside a fiber") {
    Thrower t;
    t.thread = FiberContext::adopt_current_thread();
    t.self = FiberContext::create(kStack, &thrower_entry, &t);
    FiberContext::switch_to(t.thread, t.self);
    CHECK(t.caught_before_switch == 1);
    CHECK(t.caught.empty());
    // The thread throws and catches on its own stack while the fiber sits inside a try block.
    try {
        throw_runtime_error("on the thread");
    } catch (const std::runtime_error& e) {
        CHECK(std::string(e.what()) == "on the thread");
    }
    FiberContext::switch_to(t.thread, t.self);
    CHECK(t.caught == "thrown after a switch");
    FiberContext::destroy(t.self);
    FiberContext::destroy(t.thread);
}

#if defined(__unix__)
TEST_CASE("fiber_context: overflowing a fiber stack faults on the guard page") {
    const pid_t child = ::fork();
    REQUIRE(child >= 0);
    if (child == 0) {
        // No core file, and the default action for the fault (the test framework's handler
        // would report it as a failure of this process).
        const rlimit no_core{0, 0};
        ::setrlimit(RLIMIT_CORE, &no_core);
        std::signal(SIGSEGV, SIG_DFL);
        std::signal(SIGBUS, SIG_DFL);
        FiberContext* thread = FiberContext::adopt_current_thread();
        FiberContext* fiber = FiberContext::create(64 * 1024, &overflow_entry, nullptr);
        FiberContext::switch_to(thread, fiber);
        std::_Exit(5);
    }
    int status = 0;
    REQUIRE(::waitpid(child, &status, 0) == child);
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
    // A sanitizer's own handler may report the overflow and exit instead of dying by signal.
    const bool faulted = WIFSIGNALED(status) || (WIFEXITED(status) && WEXITSTATUS(status) != 3 &&
                                                 WEXITSTATUS(status) != 4 &&
                                                 WEXITSTATUS(status) != 5);
#else
    const bool faulted =
        WIFSIGNALED(status) && (WTERMSIG(status) == SIGSEGV || WTERMSIG(status) == SIGBUS);
#endif
    INFO("wait status " << status);
    CHECK(faulted);
}
#endif

#endif  // !defined(SETTEE_HAVE_FIBERS) || SETTEE_HAVE_FIBERS
