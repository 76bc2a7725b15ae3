// Storage bound at run time: typed buffers reached through ctx.data<T>(), rebound when their
// storage moves; running with storage unbound or moved away throws naming the buffer; a
// Reduction without a baked pointer adds into whatever storage is bound.
#include <catch2/catch.hpp>

#include <array>
#include <cstring>
#include <numeric>
#include <span>
#include <stdexcept>
#include <vector>

#include "settee/runtime/runtime.hpp"
#include "test_executors.hpp"

using namespace settee::runtime;
using namespace settee::runtime::test;

TEST_CASE("tasks reach bound storage, and a moved container must be bound again", "[concurrency][binding]") {
    constexpr std::size_t n = 96;
    constexpr std::uint64_t blocks = 8;
    Graph g("bound");
    const DataHandle x = g.buffer<double>("x", n);
    const DataHandle y = g.buffer<double>("y", n);
    for (std::uint64_t b = 0; b < blocks; ++b) {
        const DataHandle xb = x.block(b, blocks), yb = y.block(b, blocks);
        g.emit("axpy", [xb, yb](TaskContext& ctx) {
             const std::span<const double> in = ctx.data<const double>(xb);
             const std::span<double> out = ctx.data<double>(yb);
             for (std::size_t i = 0; i < out.size(); ++i) out[i] += 2.0 * in[i];
         }).read(xb).read_write(yb);
    }
    CompiledGraph c = g.compile();
    auto serial = ExecutorConfig{settee::scheduler::ExecutorKind::serial, 1}.make();

    std::vector<double> xs(n), ys(n, 1.0);
    std::iota(xs.begin(), xs.end(), 0.0);
    CHECK_THROWS_WITH(c.run(*serial), Catch::Contains("'x'") && Catch::Contains("not bound"));
    c.bind(x, std::span<const double>(xs));
    CHECK_THROWS_WITH(c.run(*serial), Catch::Contains("'y'") && Catch::Contains("not bound"));
    CHECK(ys[5] == 1.0);  // nothing ran
    c.bind(y, ys);
    CHECK(c.bound(y));

    int k = 0;
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            // Reallocate y: the old storage stays alive (so its address cannot be reused) and
            // must not be written.
            std::vector<double> old = std::move(ys);
            ys.assign(n, static_cast<double>(k));
            CHECK_THROWS_WITH(c.run(*exec, s), Catch::Contains("'y'") && Catch::Contains("bind it again"));
            const std::vector<double> old_copy = old;
            c.bind(y, ys);
            c.run(*exec, s);
            INFO(cfg.describe() << " " << to_string(s));
            for (std::size_t i = 0; i < n; ++i) REQUIRE(ys[i] == static_cast<double>(k) + 2.0 * static_cast<double>(i));
            REQUIRE(old == old_copy);
            ++k;
        }
    }

    // A resize that keeps the address is a change too.
    ys.reserve(2 * n);
    c.bind(y, ys);
    ys.push_back(0.0);
    CHECK_THROWS_WITH(c.run(*serial), Catch::Contains("'y'"));
    ys.pop_back();
    c.run(*serial);
    c.unbind(y);
    CHECK_FALSE(c.bound(y));
    CHECK_THROWS_WITH(c.run(*serial), Catch::Contains("'y'") && Catch::Contains("not bound"));
}

TEST_CASE("binding and reaching storage check type, size and constness, naming the buffer", "[binding]") {
    Graph g("checks");
    const DataHandle x = g.buffer<double>("x", 4);
    const DataHandle plain = g.buffer("plain", 4);
    CHECK_THROWS_AS(g.buffer<double>("unsized", DataHandle::kUnbounded), std::invalid_argument);
    g.emit("as float", [x](TaskContext& ctx) { (void)ctx.data<float>(x); }).read(x);
    CompiledGraph as_float = g.compile();
    std::vector<double> d(4);
    std::vector<float> f(4);
    std::vector<double> small(3);
    CHECK_THROWS_WITH(as_float.bind(x, f), Catch::Contains("'x'"));
    CHECK_THROWS_WITH(as_float.bind(x, small), Catch::Contains("'x'") && Catch::Contains("3"));
    CHECK_THROWS_WITH(as_float.bind(plain, d), Catch::Contains("'plain'") && Catch::Contains("element type"));
    as_float.bind(x, d);
    auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::work_stealing, 2}.make();
    CHECK_THROWS_WITH(as_float.run(*exec), Catch::Contains("'x'") && Catch::Contains("float"));

    Graph h("const");
    const DataHandle z = h.buffer<double>("z", 4);
    h.emit("writes z", [z](TaskContext& ctx) { ctx.data<double>(z)[0] = 1; }).write(z);
    CompiledGraph writes = h.compile();
    const std::vector<double> cz(4, 0.0);
    writes.bind(z, cz);  // a const container binds read-only
    CHECK_THROWS_WITH(writes.run(*exec), Catch::Contains("'z'") && Catch::Contains("read-only"));
    std::array<double, 4> az{};
    writes.bind(z, az);
    writes.run(*exec);
    CHECK(az[0] == 1);
}

TEST_CASE("inside a task, data() refuses a handle of another graph and an untyped buffer", "[binding]") {
    // Both graphs' first buffer has index 0, of the same element type and size: only the
    // handle's table tag tells them apart, so the lookup must check it (also on its inline path).
    Graph a("a");
    const DataHandle xa = a.buffer<double>("xa", 4);
    a.emit("touch", [](TaskContext&) {}).read(xa);
    Graph b("b");
    const DataHandle xb = b.buffer<double>("xb", 4);
    const DataHandle untyped = b.buffer("untyped", 4);
    bool foreign = true;
    b.emit("reads", [&foreign, xa, xb, untyped](TaskContext& ctx) {
         if (foreign) (void)ctx.data<const double>(xa);
         else (void)ctx.data<const double>(untyped);
         (void)ctx.data<const double>(xb);
     })
        .read(xb)
        .read(untyped);
    CompiledGraph cb = b.compile();
    std::vector<double> storage(4, 1.0);
    cb.bind(xb, storage);
    auto exec = ExecutorConfig{settee::scheduler::ExecutorKind::work_stealing, 2}.make();
    CHECK_THROWS_WITH(cb.run(*exec), Catch::Contains("of another graph"));
    foreign = false;
    CHECK_THROWS_WITH(cb.run(*exec), Catch::Contains("'untyped'") && Catch::Contains("element type"));
}

TEST_CASE("a reduction without a pointer adds into the storage bound at run time", "[concurrency][binding][accumulate]") {
    constexpr std::size_t n = 40;
    Graph g("reduce bound");
    const DataHandle fh = g.buffer<double>("force", n);
    Reduction<double> r(g, "forces", fh, {.blocks = 3});
    for (int c = 0; c < 6; ++c)
        r.contribute("contributor", [c](std::span<double> slot) {
            for (std::size_t i = 0; i < slot.size(); ++i) slot[i] += static_cast<double>(c + 1) * static_cast<double>(i);
        });
    r.finish();
    CompiledGraph compiled = g.compile();
    std::vector<double> force;
    int k = 0;
    for (const ExecutorConfig& cfg : few_executor_configs()) {
        auto exec = cfg.make();
        for (const Strategy s : all_strategies) {
            force.assign(n, static_cast<double>(k));  // fresh storage each time
            compiled.bind(fh, force);
            compiled.run(*exec, s);
            INFO(cfg.describe() << " " << to_string(s));
            for (std::size_t i = 0; i < n; ++i) REQUIRE(force[i] == static_cast<double>(k) + 21.0 * static_cast<double>(i));
            ++k;
        }
    }
}
