// tests/install/main.cpp — an embedder's program: builds executors through the public seam,
// runs work on them and checks the answers. Exits 0 when every check passes.
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>

#include <settee/scheduler/scheduler.hpp>

namespace {

namespace ss = settee::scheduler;

// A job that adds its value into a shared sum, then reports to its counter.
struct AddJob : ss::Job {
    std::atomic<std::int64_t>* sum = nullptr;
    std::int64_t value = 0;
    ss::WaitCounter* pending = nullptr;

    AddJob() {
        fn = [](ss::Job& j) noexcept {
            auto& self = static_cast<AddJob&>(j);
            self.sum->fetch_add(self.value, std::memory_order_relaxed);
            self.pending->done();  // last access to anything this job does not own
        };
    }
};

std::int64_t fib(ss::Executor& exec, int n) {
    if (n < 2) return n;
    if (n < 12) return fib(exec, n - 1) + fib(exec, n - 2);
    std::int64_t a = 0;
    std::int64_t b = 0;
    ss::fork_join(exec, [&] { a = fib(exec, n - 1); }, [&] { b = fib(exec, n - 2); });
    return a + b;
}

bool check(std::string_view strategy) {
    ss::Options options;
    options.strategy = ss::parse_strategy(strategy);
    options.threads = 2;
    const std::unique_ptr<ss::Executor> exec = ss::make_executor(options);

    constexpr int kJobs = 1000;
    static AddJob jobs[kJobs];
    std::atomic<std::int64_t> sum{0};
    ss::WaitCounter pending{*exec, kJobs};
    for (int i = 0; i < kJobs; ++i) {
        jobs[i].sum = &sum;
        jobs[i].value = i + 1;
        jobs[i].pending = &pending;
        exec->submit(jobs[i]);
    }
    exec->wait(pending);
    const std::int64_t want_sum = std::int64_t{kJobs} * (kJobs + 1) / 2;

    const std::int64_t got_fib = fib(*exec, 25);
    const std::int64_t want_fib = 75025;

    const bool ok = sum.load() == want_sum && got_fib == want_fib;
    std::printf("%-12s %-12s concurrency %u: sum %lld (want %lld), fib(25) %lld (want %lld): %s\n",
                std::string(strategy).c_str(), exec->name(), exec->concurrency(),
                static_cast<long long>(sum.load()), static_cast<long long>(want_sum),
                static_cast<long long>(got_fib), static_cast<long long>(want_fib), ok ? "ok" : "WRONG");
    return ok;
}

}  // namespace

int main() {
    bool ok = true;
    for (const char* strategy : {"ws", "ws-locality", "central", "serial"}) ok = check(strategy) && ok;
    std::printf("hwloc: %s, fibers: %s, default threads: %u\n", ss::has_hwloc() ? "yes" : "no",
                ss::has_fibers() ? "yes" : "no", ss::default_thread_count());
    std::puts(ok ? "settee consumer: all checks passed" : "settee consumer: FAILED");
    return ok ? 0 : 1;
}
