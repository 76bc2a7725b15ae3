// Chase-Lev deque: LIFO for the owner, FIFO for thieves, every element consumed exactly once
// under contention, growth while thieves steal, the one-element race, buffer reclamation.
#include <catch2/catch.hpp>

#include <atomic>
#include <cstdint>
#include <thread>
#include <type_traits>
#include <vector>

#include "process_barrier.hpp"
#include "settee/scheduler/chase_lev_deque.hpp"
#include "test_support.hpp"

using settee::scheduler::ChaseLevDeque;
using settee::scheduler::Steal;
using settee::scheduler::SymmetricFences;
using namespace settee::scheduler::test;

namespace {
// The pool's asymmetric policy (compiler barrier in pop, process-wide barrier in steal), where
// the platform has it; the contention tests run with both policies.
struct AsymmetricFences : settee::scheduler::detail::PoolFences {
    AsymmetricFences() : PoolFences{settee::scheduler::detail::process_barrier_available()} {}
};
}  // namespace

TEST_CASE("deque: owner pops in LIFO order and the buffer grows", "[deque]") {
    ChaseLevDeque<std::uint64_t> dq(2);
    auto owner = dq.owner();
    constexpr std::uint64_t n = 10000;
    for (std::uint64_t i = 1; i <= n; ++i) owner.push(i);
    CHECK(owner.size_hint() == n);
    CHECK(owner.capacity() >= n);
    for (std::uint64_t i = n; i >= 1; --i) {
        auto v = owner.pop();
        REQUIRE(v.has_value());
        REQUIRE(*v == i);
    }
    CHECK_FALSE(owner.pop().has_value());
    // No thief ever ran: every retired buffer was freed at the growth that retired it.
    CHECK(owner.retired_buffers() == 0);
}

TEST_CASE("deque: a thief takes the oldest element", "[deque]") {
    ChaseLevDeque<std::uint64_t> dq;
    auto owner = dq.owner();
    auto thief = dq.stealer();
    for (std::uint64_t i = 1; i <= 3; ++i) owner.push(i);
    auto s = thief.steal();
    REQUIRE(s.status == Steal<std::uint64_t>::Status::success);
    CHECK(s.value == 1);
    CHECK(*owner.pop() == 3);
    CHECK(thief.steal().value == 2);
    CHECK(thief.steal().status == Steal<std::uint64_t>::Status::empty);
    CHECK_FALSE(owner.pop().has_value());
}

namespace {
// One owner pushing `items` unique values (1..items) in bursts and popping some itself, and
// `thieves` threads stealing, all recording what they took. Returns per-item take counts.
template <class Fences>
std::vector<std::uint32_t> contend(std::size_t items, unsigned thieves, std::size_t initial_capacity,
                                   bool owner_pops) {
    ChaseLevDeque<std::uint64_t, Fences> dq(initial_capacity);
    auto owner = dq.owner();
    std::vector<std::atomic<std::uint32_t>> taken(items + 1);
    std::atomic<bool> done{false};
    std::atomic<std::size_t> consumed{0};
    auto take = [&](std::uint64_t v) {
        taken[v].fetch_add(1, std::memory_order_relaxed);
        consumed.fetch_add(1, std::memory_order_relaxed);
    };
    std::vector<std::thread> pool;
    for (unsigned t = 0; t < thieves; ++t)
        pool.emplace_back([&, thief = dq.stealer()]() mutable {
            while (!done.load(std::memory_order_acquire)) {
                auto s = thief.steal();
                if (s.status == Steal<std::uint64_t>::Status::success) take(s.value);
                else if (s.status == Steal<std::uint64_t>::Status::empty) std::this_thread::yield();
            }
            // Drain what is left after the owner finished.
            for (;;) {
                auto s = thief.steal();
                if (s.status == Steal<std::uint64_t>::Status::success) take(s.value);
                else if (s.status == Steal<std::uint64_t>::Status::empty) break;
            }
        });
    std::uint64_t next = 1;
    std::size_t burst = 1;
    while (next <= items) {
        for (std::size_t i = 0; i < burst && next <= items; ++i) owner.push(next++);
        if (owner_pops)
            for (std::size_t i = 0; i < burst / 2; ++i)
                if (auto v = owner.pop()) take(*v);
        burst = burst * 2 > 4096 ? 1 : burst * 2;  // bursts force repeated growth
    }
    if (owner_pops)
        while (auto v = owner.pop()) take(*v);
    done.store(true, std::memory_order_release);
    for (auto& t : pool) t.join();
    while (auto v = owner.pop()) take(*v);
    std::vector<std::uint32_t> out(items + 1);
    for (std::size_t i = 0; i <= items; ++i) out[i] = taken[i].load();
    REQUIRE(consumed.load() == items);
    // With every thief gone, the next pop frees what growth retired.
    owner.push(0);
    (void)owner.pop();
    CHECK(owner.retired_buffers() == 0);
    return out;
}
}  // namespace

TEMPLATE_TEST_CASE("deque: one owner and up to 32 thieves consume every item exactly once", "[deque][concurrency]",
                   SymmetricFences, AsymmetricFences) {
    // A process barrier costs microseconds per steal: fewer items with the asymmetric policy.
    const std::size_t items =
        (std::is_same_v<TestType, SymmetricFences> ? scaled(200000) : scaled(20000)) * stress_scale();
    for (unsigned thieves : {1u, 2u, 4u, 8u, 32u}) {
        for (bool owner_pops : {false, true}) {
            INFO("thieves=" << thieves << " owner_pops=" << owner_pops);
            const auto taken = contend<TestType>(items, thieves, 256, owner_pops);
            CHECK(taken[0] == 0);
            std::size_t bad = 0;
            for (std::size_t i = 1; i <= items; ++i) bad += taken[i] != 1;
            REQUIRE(bad == 0);
        }
    }
}

TEMPLATE_TEST_CASE("deque: growth under contention never loses or duplicates an element", "[deque][concurrency]",
                   SymmetricFences, AsymmetricFences) {
    // Capacity 2: nearly every burst grows the buffer while thieves are inside steal().
    const std::size_t items =
        (std::is_same_v<TestType, SymmetricFences> ? scaled(100000) : scaled(20000)) * stress_scale();
    for (unsigned thieves : {2u, 8u, 32u}) {
        INFO("thieves=" << thieves);
        const auto taken = contend<TestType>(items, thieves, 2, false);
        std::size_t bad = 0;
        for (std::size_t i = 1; i <= items; ++i) bad += taken[i] != 1;
        REQUIRE(bad == 0);
    }
}

TEMPLATE_TEST_CASE("deque: the one-element race between pop and steal has exactly one winner", "[deque][concurrency]",
                   SymmetricFences, AsymmetricFences) {
    ChaseLevDeque<std::uint64_t, TestType> dq;
    auto owner = dq.owner();
    auto thief = dq.stealer();
    const std::uint64_t rounds = scaled(20000) * stress_scale();
    std::atomic<std::uint64_t> round{0};   // owner publishes round r after pushing item r
    std::atomic<std::uint64_t> stolen_in{0};
    std::uint64_t popped = 0, stolen = 0;
    std::thread t([&] {
        for (std::uint64_t r = 1; r <= rounds; ++r) {
            while (round.load(std::memory_order_acquire) != r) {
            }
            auto s = thief.steal();
            while (s.status == Steal<std::uint64_t>::Status::lost_race) s = thief.steal();
            // Report this round's outcome: the value stolen, or 0.
            stolen_in.store(s.status == Steal<std::uint64_t>::Status::success ? s.value : 0,
                            std::memory_order_release);
            round.store(r + rounds, std::memory_order_release);  // "thief done with round r"
        }
    });
    for (std::uint64_t r = 1; r <= rounds; ++r) {
        owner.push(r);
        round.store(r, std::memory_order_release);
        const auto mine = owner.pop();  // races the thief's steal of the same single element
        while (round.load(std::memory_order_acquire) != r + rounds) {
        }
        const std::uint64_t theirs = stolen_in.load(std::memory_order_acquire);
        // Exactly one side has item r.
        REQUIRE((mine.has_value() ? 1 : 0) + (theirs == r ? 1 : 0) == 1);
        if (mine) REQUIRE(*mine == r);
        if (mine) ++popped; else ++stolen;
    }
    t.join();
    INFO("popped=" << popped << " stolen=" << stolen);
    CHECK(popped + stolen == rounds);
}

TEST_CASE("deque: reserve_oldest sets aside the oldest half at most, never the newest", "[deque]") {
    ChaseLevDeque<std::uint64_t> dq(4);
    auto owner = dq.owner();
    std::uint64_t out[64] = {};
    CHECK(owner.reserve_oldest(64).size() == 0);  // empty
    owner.push(1);
    CHECK(owner.reserve_oldest(64).size() == 0);  // one element: only a pop or a steal may take it
    for (std::uint64_t i = 2; i <= 11; ++i) owner.push(i);
    // 11 present: at most 5, oldest first.
    auto r = owner.reserve_oldest(64);
    REQUIRE(r.size() == 5);
    CHECK(owner.size_hint() == 6);
    CHECK(owner.reserve_oldest(64).size() == 0);  // one reservation open at a time
    r.take(out);
    for (std::uint64_t i = 0; i < 5; ++i) CHECK(out[i] == i + 1);
    // The cap applies when it is below half.
    auto r2 = owner.reserve_oldest(2);
    REQUIRE(r2.size() == 2);
    r2.take(out);
    CHECK(out[0] == 6);
    CHECK(out[1] == 7);
    CHECK(owner.reserve_oldest(0).size() == 0);
    // What is left pops newest first, and a thief sees the new top.
    CHECK(dq.stealer().steal().value == 8);
    for (std::uint64_t i = 11; i >= 9; --i) CHECK(*owner.pop() == i);
    CHECK_FALSE(owner.pop().has_value());
    // Once taken, the ring reuses the reserved slots without growing.
    const std::size_t cap = owner.capacity();
    for (std::uint64_t i = 0; i < cap; ++i) owner.push(100 + i);
    CHECK(owner.capacity() == cap);
    auto r3 = owner.reserve_oldest(64);
    CHECK(r3.size() == cap / 2);
    r3.take(out);
    CHECK(out[0] == 100);
}

TEST_CASE("deque: an open reservation survives the ring wrapping and the buffer growing", "[deque]") {
    ChaseLevDeque<std::uint64_t> dq(8);
    auto owner = dq.owner();
    for (std::uint64_t i = 1; i <= 8; ++i) owner.push(i);  // full ring of 8
    auto r = owner.reserve_oldest(64);
    REQUIRE(r.size() == 4);  // 1..4 reserved; top is past them, bottom at 8
    // Four pushes would fit in the ring by top alone and overwrite slots 1..4; with the
    // reservation open they must not: the buffer grows instead, and the old one is kept.
    for (std::uint64_t i = 9; i <= 12; ++i) owner.push(i);
    CHECK(owner.capacity() > 8);
    CHECK(owner.retired_buffers() == 1);  // not freed: the reservation names it
    std::uint64_t out[4] = {};
    r.take(out);
    for (std::uint64_t i = 0; i < 4; ++i) CHECK(out[i] == i + 1);
    // Taken: the next pop reclaims the retired buffer (no thief is active).
    CHECK(*owner.pop() == 12);
    CHECK(owner.retired_buffers() == 0);
    for (std::uint64_t i = 11; i >= 5; --i) CHECK(*owner.pop() == i);
    CHECK_FALSE(owner.pop().has_value());
}

namespace {
// The owner pushes `items` unique values in bursts; between bursts it pops some and reserves
// the oldest ones (reserve_oldest), handing each reservation to a receiver thread that takes
// it while the owner goes on pushing (wrapping and growing the ring), as the pool does for a
// hungry thief; meanwhile `thieves` threads steal singly. Returns per-item take counts (from
// every path).
template <class Fences>
std::vector<std::uint32_t> contend_with_batches(std::size_t items, unsigned thieves, std::size_t initial_capacity,
                                                std::size_t& batched) {
    using Deque = ChaseLevDeque<std::uint64_t, Fences>;
    Deque dq(initial_capacity);
    auto owner = dq.owner();
    std::vector<std::atomic<std::uint32_t>> taken(items + 1);
    std::atomic<bool> done{false};
    auto take = [&](std::uint64_t v) { taken[v].fetch_add(1, std::memory_order_relaxed); };
    std::vector<std::thread> pool;
    for (unsigned t = 0; t < thieves; ++t)
        pool.emplace_back([&, thief = dq.stealer()]() mutable {
            for (;;) {
                const bool finished = done.load(std::memory_order_acquire);
                auto s = thief.steal();
                if (s.status == Steal<std::uint64_t>::Status::success) take(s.value);
                else if (s.status == Steal<std::uint64_t>::Status::empty) {
                    if (finished) break;  // empty after the owner stopped pushing: drained
                    std::this_thread::yield();
                }
            }
        });
    // One reservation in flight: the owner stores it and raises `full` (release); the receiver
    // takes it and lowers `full` (release) before checking it is ascending.
    typename Deque::Reservation handed;
    std::atomic<bool> full{false}, receiver_done{false};
    std::size_t not_ascending = 0, received = 0;
    std::thread receiver([&] {
        std::uint64_t out[64];
        for (;;) {
            if (!full.load(std::memory_order_acquire)) {
                if (receiver_done.load(std::memory_order_acquire) && !full.load(std::memory_order_acquire)) break;
                std::this_thread::yield();
                continue;
            }
            const std::size_t k = handed.size();
            handed.take(out);
            full.store(false, std::memory_order_release);
            for (std::size_t i = 0; i < k; ++i) take(out[i]);
            for (std::size_t i = 1; i < k; ++i) not_ascending += out[i] <= out[i - 1];  // oldest first
            received += k;
        }
    });
    batched = 0;
    std::size_t over_cap = 0;  // checked after the threads are joined
    std::uint64_t next = 1;
    std::size_t burst = 1, round = 0;
    while (next <= items) {
        for (std::size_t i = 0; i < burst && next <= items; ++i) owner.push(next++);
        // Alternate the owner's operations so reservations race pops, pushes and steals
        // alike, with caps from 1 to 64; one is handed over only when the last was taken.
        if (!full.load(std::memory_order_acquire)) {
            const std::size_t cap = std::size_t{1} << (round % 7);
            auto r = owner.reserve_oldest(cap);
            over_cap += r.size() > cap;
            if (r.size() != 0) {
                batched += r.size();
                handed = r;
                full.store(true, std::memory_order_release);
            }
        }
        if (round % 3 != 0)
            for (std::size_t i = 0; i < burst / 3; ++i)
                if (auto v = owner.pop()) take(*v);
        burst = burst * 2 > 2048 ? 1 : burst * 2;
        ++round;
    }
    receiver_done.store(true, std::memory_order_release);
    receiver.join();
    done.store(true, std::memory_order_release);
    while (auto v = owner.pop()) take(*v);
    for (auto& t : pool) t.join();
    CHECK(over_cap == 0);
    CHECK(not_ascending == 0);
    CHECK(received == batched);
    std::vector<std::uint32_t> out(items + 1);
    for (std::size_t i = 0; i <= items; ++i) out[i] = taken[i].load();
    return out;
}
}  // namespace

TEMPLATE_TEST_CASE("deque: reservations taken by another thread race thieves, pops and growth; every item exactly once",
                   "[deque][concurrency]", SymmetricFences, AsymmetricFences) {
    const std::size_t items =
        (std::is_same_v<TestType, SymmetricFences> ? scaled(200000) : scaled(20000)) * stress_scale();
    for (unsigned thieves : {1u, 2u, 4u, 8u, 32u}) {
        for (std::size_t capacity : {std::size_t{2}, std::size_t{256}}) {  // 2: reservations race growth
            INFO("thieves=" << thieves << " capacity=" << capacity);
            std::size_t batched = 0;
            const auto taken = contend_with_batches<TestType>(items, thieves, capacity, batched);
            CHECK(taken[0] == 0);
            std::size_t bad = 0;
            for (std::size_t i = 1; i <= items; ++i) bad += taken[i] != 1;
            REQUIRE(bad == 0);
            CHECK(batched > 0);  // the reservation path ran (bursts of up to 2048 fill the deque)
        }
    }
}

namespace {
struct PokeCount {
    int calls = 0;
    std::size_t size_seen = 0;
    ChaseLevDeque<std::uint64_t>::Owner* owner = nullptr;
    static void hook(void* self) {
        auto* p = static_cast<PokeCount*>(self);
        ++p->calls;
        p->size_seen = p->owner->size_hint();  // runs after the push that noticed the poke
    }
};
}  // namespace

TEST_CASE("deque: a poke calls the owner's hook from its next push, once", "[deque]") {
    ChaseLevDeque<std::uint64_t> dq(4);
    auto owner = dq.owner();
    auto thief = dq.stealer();
    PokeCount count;
    count.owner = &owner;
    owner.on_poke(&PokeCount::hook, &count);
    // No poke: pushes through growth (the cold path) never call the hook.
    for (std::uint64_t i = 1; i <= 20; ++i) owner.push(i);
    CHECK(count.calls == 0);
    thief.poke();
    CHECK(count.calls == 0);  // nothing happens until the owner pushes
    CHECK(*owner.pop() == 20);
    CHECK(count.calls == 0);  // pops do not look
    owner.push(21);
    CHECK(count.calls == 1);
    CHECK(count.size_seen == 20);  // after the push completed
    owner.push(22);
    CHECK(count.calls == 1);  // consumed: one call per poke
    thief.poke();
    thief.poke();
    owner.push(23);
    owner.push(24);
    CHECK(count.calls == 2);  // two pokes before one push: one call
    // The ring's room is still measured right after a poke: everything comes back in order.
    for (std::uint64_t i = 24; i >= 21; --i) CHECK(*owner.pop() == i);
    for (std::uint64_t i = 19; i >= 1; --i) CHECK(*owner.pop() == i);
    CHECK_FALSE(owner.pop().has_value());
}
