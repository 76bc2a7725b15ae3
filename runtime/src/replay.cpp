// runtime/src/replay.cpp — running a compiled graph's plan on an Executor.
//
// Design note
// -----------
// Problem: run every task exactly once, each after all its predecessors, with no allocation, no
// lock, and as few atomic read-modify-writes and queue round trips per task as possible; then
// wake the thread waiting in run() exactly once, after the last task, without touching graph
// memory afterwards (the waiter may destroy the graph the moment it returns).
//
// DagPlan (fine, affinity, coarse). Each node embeds its Job and a predecessor counter. A
// finishing node decrements its successors' counters (acq_rel fetch_sub: the release publishes
// its writes, the acquire of the decrement reaching zero collects every predecessor's); a node
// with a single predecessor is released without any RMW (nobody else can release it). Of the
// released successors one is kept and run inline by the same job (continuation passing: no
// queue round trip along chains), the others are submitted. A released node resets its own
// counter to its initial value before it runs: nobody touches that counter again in this run,
// so the next run finds it ready and no reset pass over the graph is needed.
//
//   root chunk --runs--> r0 -> a -> b (inline)            completion: units_left counts sinks;
//                         \--> c   (submitted)            each job subtracts the sinks it ran
//                                                         (one RMW per job, not per sink); the
//                                                         subtraction reaching 0 calls done().
//
// Lifetime: a job touches graph memory only while some of the graph's work is provably still
// outstanding. While a job has not yet subtracted its sinks, or has successors left to
// decrement, units_left cannot reach zero; after its last decrement that did not release
// anything, and after its non-final subtraction, it touches nothing but its stack.
//
// Roots are run by RootChunk jobs: run() submits one chunk covering all chunks; a chunk hands
// the second half of its range to a new submission and keeps halving (a binary spawn tree of
// jobs preallocated per root), so the roots spread over the workers by stealing, and a thread
// outside the pool submits one job, not thousands.
//
// Fan-outs. A node with at least DagPlan::kFanMin successors that releases two or more it
// does not keep (it keeps one; under affinity only one that ran on this worker, so possibly
// none) does not submit them one by one: it writes them into its own fan
// slots (DagPlan::fan, built on the first run; each node is released once per run, so its
// slots and its fan fields have one writer) and submits only the first, the head, carrying the
// range of the rest (DagNode::fan_lo/fan_hi). The job that runs a node with a range first hands
// it on by halving, as a root chunk does: the node in the middle of the range takes the upper
// half and is submitted, then the middle of the lower half, and so on; then it runs its own
// node. A thief takes the oldest submission, the largest half, so a fan-out of k tasks costs
// about log k steals instead of one per task. Under affinity the released nodes are grouped
// by the worker of their last run (sorted by worker, then node: no allocation) and each group
// goes to its worker with one submit_to, not one per task. Lifetime: a job with a range holds
// unrun nodes, so the run cannot complete while it splits. The slots are written before the
// submit that publishes the head, and each split-off node's fields before its own submit.
//
// Relaxed accumulates (fine and affinity only) take their class's ExclusionToken before they
// run; a node that finds it held parks on it and is submitted by the holder's release.
//
// ListPlan (static partition). One runner job per worker list runs the list in order. Only
// cross-list edges are counted, and only those not implied by an earlier counted one (plans.cpp):
// a position with counted predecessors has counter = their number + 1, the +1 being the runner's
// arrival. Everything is indexed by position (execution order within the list), so the runner
// streams through closures, counters and cross-edge offsets; tasks of the graph's own numbering
// are looked up only for the task's context.
//
// On arrival the runner first polls the counter for a short bounded time (wait_cross): reading
// 1 means every counted predecessor has decremented, and none will touch the counter again, so
// the runner resets it and runs without any RMW of its own. Only when the poll times out does it
// take its arrival token (fetch_sub); if that does not reach zero it parks (returns, cursor
// saved) and the cross-list predecessor whose decrement reaches zero resubmits the runner
// (submit_to its worker). The token is taken at most once per position and run, so exactly one
// of the runner and the predecessors sees zero: a runner is never resumed twice or lost. The
// poll only reads, so it cannot change who sees zero. Lists are in a global topological order
// (the list scheduler's assignment order, or the level order), so the earliest unrun task is always runnable: no
// deadlock. The poll yields the CPU after 2 us, so a producer that shares this CPU (more
// runnable threads than cores) gets to run, and gives up after 50 us. Measured on the 2-vCPU
// machine with 1e5-task random, layered and wavefront DAGs (median ns/task over 40 replays,
// 2 workers, under outside load): without the yield some runs settled at 300-400 ns/task
// whatever the poll length (each wait lasting the whole poll: the producer was not running);
// with it, a 50 us poll gave medians of 15-73, a 5 us one 40-112, and parking at once (an
// earlier batch) 31-119. Apart from the collapse the yield removes, these differences are
// within the noise of a shared machine.
//
// Inline executors. An executor whose submit() runs the job at once (the serial one) would
// turn every fan-out into recursion, deep enough to overflow on long ladders. So submissions
// made while releasing successors are marked in a thread-local flag; a runtime job entered
// under that flag only pushes itself onto a thread-local list and returns, and the job that
// submitted it drains the list when it is done (only the outermost drain loops, so the stack
// stays shallow). A run started inside a drained job (TaskContext::run on the serial executor)
// runs the deferred jobs itself before it waits: they include its own. Thread-local state is
// touched only inside non-inlined functions: a job can be resumed on another thread after a
// fiber switch, and a cached TLS address would then be the old thread's.
//
// Inline runs. A sub-graph too narrow for two workers (run_impl decides, from its work / span)
// is run by run_inline(): its tasks in topological order on the calling thread, no job, no
// counter, no wait; the calling task's thread is the only one touching the sub-graph's state.
//
// Hazards: a task that suspends (TaskContext::run) may continue on another worker; everything
// here re-reads current_worker() after a task ran. A skipped task (cancelled run) is still
// released and counted, so a cancelled run completes like a normal one.
#include "replay.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>
#if defined(_MSC_VER)
#include <intrin.h>
#endif

#include "compiled_data.hpp"
#include "settee/runtime/task_context.hpp"
#include "settee/scheduler/executor.hpp"
#include "settee/scheduler/wait_counter.hpp"

#if defined(_MSC_VER)
#define SETTEE_RUNTIME_NOINLINE __declspec(noinline)
#else
#define SETTEE_RUNTIME_NOINLINE __attribute__((noinline))
#endif

namespace settee::runtime::detail {

using scheduler::Executor;
using scheduler::Job;

namespace {

thread_local bool t_releasing = false;
thread_local bool t_draining = false;
thread_local Job* t_deferred = nullptr;

/// Pause hint inside spin loops.
inline void cpu_relax() noexcept {
#if defined(_MSC_VER) && (defined(_M_X64) || defined(_M_IX86))
    _mm_pause();
#elif defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#elif defined(__aarch64__)
    asm volatile("yield" ::: "memory");
#endif
}

/// How long a list runner polls a not-yet-released position before it parks (ns), yielding
/// its CPU after the first kCrossYieldNs. As long as an idle worker spins before it sleeps:
/// parking earlier frees nothing (the worker spins anyway, its steal attempts interrupt the
/// producer's CPU) and costs a resubmission. Measured, see the design note.
constexpr std::int64_t kCrossSpinNs = 50000;
constexpr std::int64_t kCrossYieldNs = 2000;

SETTEE_RUNTIME_NOINLINE bool releasing() noexcept { return t_releasing; }

SETTEE_RUNTIME_NOINLINE void defer(Job& job) noexcept {
    job.next = t_deferred;
    t_deferred = &job;
}

SETTEE_RUNTIME_NOINLINE Job* pop_deferred() noexcept {
    Job* j = t_deferred;
    if (j != nullptr) t_deferred = j->next;
    return j;
}

SETTEE_RUNTIME_NOINLINE void submit_released(Executor& exec, Job& job) noexcept {
    t_releasing = true;
    exec.submit(job);
    t_releasing = false;
}

SETTEE_RUNTIME_NOINLINE void submit_released_to(Executor& exec, Job& job, unsigned worker) noexcept {
    t_releasing = true;
    exec.submit_to(job, worker);
    t_releasing = false;
}

SETTEE_RUNTIME_NOINLINE bool begin_drain() noexcept {
    if (t_draining || t_deferred == nullptr) return false;
    t_draining = true;
    return true;
}

SETTEE_RUNTIME_NOINLINE void end_drain() noexcept { t_draining = false; }

/// Runs the jobs deferred on this thread. Only the outermost drain loops: a deferred job that
/// defers more leaves them to it, so the stack stays two jobs deep however long the ladder.
void drain_deferred() noexcept {
    if (!begin_drain()) return;
    while (Job* j = pop_deferred()) j->fn(*j);
    end_drain();
}

std::int64_t now_ns() noexcept {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

/// Subtracts `units` finished completion units; the subtraction reaching zero ends the run.
void finish_units(RunState& run, std::uint32_t units) noexcept {
    if (units == 0) return;
    scheduler::WaitCounter* const done = run.done;  // read before: see "Lifetime"
    // acq_rel: the release publishes this job's work; the final subtraction acquires every
    // other job's (release sequence on units_left) before done() releases it all to the waiter.
    if (run.units_left.fetch_sub(units, std::memory_order_acq_rel) == units) done->done();
}

/// Runs t and records its worker (and, when tracing, its times). `me` caches the calling job's
/// worker (-2: not looked up yet): it changes only when a task suspends, which happens through
/// TaskContext::run, and that marks `moved`.
SETTEE_RUNTIME_NOINLINE void execute_recorded(RunState& run, std::uint32_t t, int& me) noexcept {
    CompiledData& g = *run.graph;
    const int worker = run.trace || me == -2 ? run.exec->current_worker() : me;
    const std::int64_t start = run.trace ? now_ns() : 0;
    bool moved = false;
    TaskContext ctx(run, run.view, t, &moved);
    const TaskFn f = g.tasks.fns[t];
    try {
        f.invoke(f.payload, ctx);
    } catch (...) {
        run.fail(std::current_exception());
    }
    if (run.trace) g.trace[t] = TraceSlot{start, now_ns(), worker};
    g.ran_on[t] = static_cast<std::int16_t>(worker);
    me = moved ? run.exec->current_worker() : worker;
}

/// Runs task t, whose closure is f, unless the run is cancelled. `me`: see execute_recorded.
inline void execute_task(RunState& run, std::uint32_t t, const TaskFn f, int& me) noexcept {
    // relaxed: a hint; a task that misses a concurrent cancellation simply runs.
    if (run.cancelled.load(std::memory_order_relaxed)) {
        if (run.trace) run.graph->trace[t].start_ns = -1;
        return;
    }
    if (run.record_worker) {
        execute_recorded(run, t, me);
        return;
    }
    TaskContext ctx(run, run.view, t);
    try {
        f.invoke(f.payload, ctx);
    } catch (...) {
        run.fail(std::current_exception());
    }
}

inline void execute_task(RunState& run, std::uint32_t t, int& me) noexcept {
    execute_task(run, t, run.graph->tasks.fns[t], me);
}

/// Spins briefly until only the runner's arrival token is left on a list position's counter
/// (every counted cross-list predecessor has finished). True: the position is released, with
/// no RMW of the runner; false: still waiting, the caller takes its token and may park.
bool wait_cross(std::atomic_ref<std::int32_t> counter) noexcept {
    // acquire: reading 1 reads the value the last predecessor's fetch_sub wrote, so it
    // synchronises with every predecessor's release (their RMWs form one release sequence).
    if (counter.load(std::memory_order_acquire) == 1) return true;
    const std::int64_t start = now_ns();
    for (std::int64_t now = start; now - start < kCrossSpinNs; now = now_ns()) {
        for (int i = 0; i < 16; ++i) {
            cpu_relax();
            if (counter.load(std::memory_order_acquire) == 1) return true;  // acquire: as above
        }
        // Past the first microseconds the producer may be waiting for this very CPU (more
        // runnable threads than cores): let it run.
        if (now - start > kCrossYieldNs) std::this_thread::yield();
    }
    return false;
}

/// Submits released node s, to its previous worker under affinity.
void submit_node(DagPlan& p, RunState& run, std::uint32_t s) noexcept {
    DagNode& node = p.nodes[s];
    if (run.affinity) {
        const int w = run.graph->ran_on[s];
        // The record may come from a run on an executor with more workers.
        if (w >= 0 && static_cast<unsigned>(w) < run.workers) {
            submit_released_to(*run.exec, node, static_cast<unsigned>(w));
            return;
        }
    }
    submit_released(*run.exec, node);
}

/// Hands on the `count` released nodes in fan slots [lo, lo + count): see "Fan-outs".
void submit_fan(DagPlan& p, RunState& run, std::uint32_t lo, std::uint32_t count) noexcept {
    std::uint32_t* const fan = p.fan.get();
    auto submit_group = [&](std::uint32_t b, std::uint32_t e, int worker) {
        DagNode& head = p.nodes[fan[b]];
        head.fan_lo = b + 1;
        head.fan_hi = e;
        if (worker >= 0)
            submit_released_to(*run.exec, head, static_cast<unsigned>(worker));
        else
            submit_released(*run.exec, head);
    };
    if (!run.affinity) {
        submit_group(lo, lo + count, -1);
        return;
    }
    // Affinity: one group per worker of the nodes' last runs (unknown or out of range: any).
    const std::int16_t* const ran_on = run.graph->ran_on.data();
    const int workers = static_cast<int>(run.workers);
    auto target = [&](std::uint32_t node) {
        const int w = ran_on[node];
        return w >= 0 && w < workers ? w : -1;
    };
    std::sort(fan + lo, fan + lo + count, [&](std::uint32_t a, std::uint32_t b) {
        const int ta = target(a), tb = target(b);
        return ta != tb ? ta < tb : a < b;
    });
    for (std::uint32_t b = lo, e = lo; b < lo + count; b = e) {
        const int w = target(fan[b]);
        for (e = b + 1; e < lo + count && target(fan[e]) == w; ++e) {
        }
        submit_group(b, e, w);
    }
}

/// Before node `n` runs: hands on its fan range by halving (the largest half first, so a thief
/// takes the most work with one steal), each split-off node carrying the range above it.
void split_fan(DagPlan& p, RunState& run, DagNode& n) noexcept {
    std::uint32_t lo = n.fan_lo, hi = n.fan_hi;
    n.fan_lo = n.fan_hi = 0;
    const std::uint32_t* const fan = p.fan.get();
    while (hi > lo) {
        const std::uint32_t mid = lo + (hi - lo) / 2;
        DagNode& m = p.nodes[fan[mid]];
        m.fan_lo = mid + 1;
        m.fan_hi = hi;
        submit_released(*run.exec, m);
        hi = mid;
    }
}

/// Runs node i (already released), then keeps running one released successor at a time.
/// Adds the sinks it ran to `sinks`.
template <bool kIdentity>
void run_from(DagPlan& p, std::uint32_t i, bool holding, std::uint32_t& sinks) noexcept {
    RunState& run = *p.run;
    DagNode* const nodes = p.nodes.get();
    std::int32_t* const pending = p.pending.get();
    const std::int32_t* const init = p.init.get();
    int me = -2;  // this job's worker, when looked up (affinity, recording); see execute_recorded
    for (;;) {
        DagNode& n = nodes[i];
        // relaxed: no other thread touches a released node's counter in this run; the next run
        // reaches it only through the completion of this one.
        std::atomic_ref<std::int32_t>(pending[i]).store(init[i], std::memory_order_relaxed);
        if constexpr (kIdentity) {
            std::uint32_t cls = kNone;
            if (p.exclusion != nullptr && (cls = p.exclusion[i]) != kNone && !holding) {
                n.fn = &dag_resume_job;
                if (!p.tokens[cls].acquire_or_wait(n)) return;  // the holder will hand it over
                n.fn = &dag_node_job;
            }
            execute_task(run, i, me);
            if (cls != kNone)
                if (Job* next_holder = p.tokens[cls].release()) submit_released(*run.exec, *next_holder);
            holding = false;
        } else {
            const std::uint32_t* m = p.members.data() + p.member_off[i];
            const std::uint32_t* const m_end = p.members.data() + p.member_off[i + 1];
            for (; m != m_end; ++m) execute_task(run, *m, me);
        }

        const std::uint32_t* s = p.succ + p.succ_off[i];
        const std::uint32_t* const s_end = p.succ + p.succ_off[i + 1];
        if (s == s_end) {
            ++sinks;
            return;
        }
        std::uint32_t next = kNone;
        // Released successors not kept go to this node's fan slots, when it has them.
        const std::uint32_t base = p.fan_base.empty() ? kNone : p.fan_base[i];
        std::uint32_t others = 0;
        for (; s != s_end; ++s) {
            // acq_rel: see the design note (release our writes; acquire the other predecessors').
            if (init[*s] != 1 && std::atomic_ref<std::int32_t>(pending[*s]).fetch_sub(1, std::memory_order_acq_rel) != 1)
                continue;
            bool keep = next == kNone;
            if (keep && run.affinity) {
                const int w = run.graph->ran_on[*s];
                if (w >= 0 && static_cast<unsigned>(w) < run.workers) {
                    if (me == -2) me = run.exec->current_worker();
                    keep = w == me;
                }
            }
            if (keep)
                next = *s;
            else if (base != kNone)
                p.fan[base + others++] = *s;
            else
                submit_node(p, run, *s);
        }
        if (others == 1)
            submit_node(p, run, p.fan[base]);
        else if (others > 1)
            submit_fan(p, run, base, others);
        if (next == kNone) return;
        i = next;
    }
}

}  // namespace

void run_deferred_jobs() noexcept {
    while (Job* j = pop_deferred()) j->fn(*j);
}

void RunState::fail(std::exception_ptr e) noexcept {
    if (!failed.exchange(true)) error = std::move(e);
    // relaxed: cancellation is a hint to skip work; the error itself reaches the waiter through
    // the completion chain (finish_units, WaitCounter::done).
    cancelled.store(true, std::memory_order_relaxed);
}

void dag_node_job(Job& job) noexcept {
    if (releasing()) {
        defer(job);
        return;
    }
    DagNode& n = static_cast<DagNode&>(job);
    DagPlan& p = *n.plan;
    RunState& run = *p.run;
    const auto i = static_cast<std::uint32_t>(&n - p.nodes.get());
    if (n.fan_hi != n.fan_lo) split_fan(p, run, n);
    std::uint32_t sinks = 0;
    if (p.identity)
        run_from<true>(p, i, false, sinks);
    else
        run_from<false>(p, i, false, sinks);
    finish_units(run, sinks);
    drain_deferred();
}

void dag_resume_job(Job& job) noexcept {
    if (releasing()) {
        defer(job);
        return;
    }
    DagNode& n = static_cast<DagNode&>(job);
    DagPlan& p = *n.plan;
    RunState& run = *p.run;
    n.fn = &dag_node_job;
    std::uint32_t sinks = 0;
    run_from<true>(p, static_cast<std::uint32_t>(&n - p.nodes.get()), true, sinks);
    finish_units(run, sinks);
    drain_deferred();
}

void root_chunk_job(Job& job) noexcept {
    if (releasing()) {
        defer(job);
        return;
    }
    RootChunk& c = static_cast<RootChunk&>(job);
    DagPlan& p = *c.plan;
    RunState& run = *p.run;
    const std::uint32_t self = static_cast<std::uint32_t>(&c - p.chunks.data());
    // Split: hand the upper half of [self, split_end) to a fresh chunk job, repeatedly.
    std::uint32_t end = c.split_end;
    while (end - self > 1) {
        const std::uint32_t mid = self + (end - self) / 2;
        p.chunks[mid].split_end = end;
        submit_released(*run.exec, p.chunks[mid]);
        end = mid;
    }
    const std::uint32_t b = c.begin, e = c.end;
    std::uint32_t sinks = 0;
    for (std::uint32_t k = b; k < e; ++k) {
        if (p.identity)
            run_from<true>(p, p.root_seq[k], false, sinks);
        else
            run_from<false>(p, p.root_seq[k], false, sinks);
    }
    finish_units(run, sinks);
    drain_deferred();
}

void list_runner_job(Job& job) noexcept {
    if (releasing()) {
        defer(job);
        return;
    }
    ListRunner& r = static_cast<ListRunner&>(job);
    ListPlan& p = *r.plan;
    RunState& run = *p.run;
    const std::uint32_t end = p.list_off[r.list + 1];
    const std::uint32_t* const tasks = p.tasks.data();
    const TaskFn* const fns = p.fns.data();
    const std::int32_t* const init = p.init.data();
    std::int32_t* const pending = p.pending.get();
    const std::uint32_t* const cross_off = p.cross_off.data();
    const CrossEdge* const cross = p.cross.data();
    int me = -2;
    for (std::uint32_t k = r.cursor; k < end; ++k) {
        if (init[k] != 0) {
            std::atomic_ref<std::int32_t> counter(pending[k]);
            if (!r.arrived && !wait_cross(counter)) {
                r.arrived = true;
                r.cursor = k;
                // acq_rel: releases cursor/arrived to the predecessor that will resubmit us,
                // acquires the writes of the predecessors that already finished.
                if (counter.fetch_sub(1, std::memory_order_acq_rel) != 1) {
                    drain_deferred();
                    return;  // parked: the last cross-list predecessor resubmits this runner
                }
            }
            r.arrived = false;
            // relaxed: position k is released; nobody else touches its counter again in this run.
            counter.store(init[k], std::memory_order_relaxed);
        }
        execute_task(run, tasks[k], fns[k], me);
        for (std::uint32_t x = cross_off[k]; x < cross_off[k + 1]; ++x) {
            const CrossEdge c = cross[x];
            // acq_rel: as in run_from; reaching zero means the consumer's runner has arrived
            // and parked (it took its token instead of seeing 1 in wait_cross).
            if (std::atomic_ref<std::int32_t>(pending[c.pos]).fetch_sub(1, std::memory_order_acq_rel) == 1)
                submit_released_to(*run.exec, p.runners[c.list], c.list % run.workers);
        }
    }
    finish_units(run, 1);
    drain_deferred();
}

void run_inline(RunState& run) noexcept {
    // One thread, a topological order: every predecessor has run before each task, and no two
    // tasks overlap, so exclusion classes need no tokens. A task that throws marks the run
    // cancelled (execute_task), and the rest are skipped, as in a submitted run.
    int me = -2;
    for (const std::uint32_t t : run.graph->topo) execute_task(run, t, me);
}

void start_dag(DagPlan& p, RunState& run, unsigned workers) noexcept {
    const auto roots = static_cast<std::uint32_t>(p.roots.size());
    if (roots == 0) return;
    Executor& exec = *run.exec;
    std::uint32_t chunk_count = 0;
    auto add_chunks = [&](std::uint32_t b, std::uint32_t e, std::uint32_t grain) {
        for (std::uint32_t k = b; k < e; k += grain) {
            RootChunk& c = p.chunks[chunk_count++];
            c.begin = k;
            c.end = std::min(e, k + grain);
        }
    };
    auto grain_for = [&](std::uint32_t count) {
        if (workers <= 1) return std::max<std::uint32_t>(count, 1);
        return std::clamp<std::uint32_t>(count / (8 * workers), 1, 256);
    };

    if (!run.affinity) {
        add_chunks(0, roots, grain_for(roots));
        p.chunks[0].split_end = chunk_count;
        exec.submit(p.chunks[0]);
        return;
    }
    // Affinity: order the roots by the worker that ran them last (bucket `workers` = unknown),
    // then submit each worker's chunks to it.
    std::vector<std::uint32_t>& count = p.bucket;  // sized workers + 1 by run()
    std::fill(count.begin(), count.begin() + workers + 1, 0u);
    auto bucket_of = [&](std::uint32_t r) {
        const int w = run.graph->ran_on[r];
        return w >= 0 && static_cast<unsigned>(w) < workers ? static_cast<unsigned>(w) : workers;
    };
    for (const std::uint32_t r : p.roots) ++count[bucket_of(r)];
    std::uint32_t acc = 0;
    for (unsigned w = 0; w <= workers; ++w) acc += std::exchange(count[w], acc);  // exclusive prefix
    for (const std::uint32_t r : p.roots) p.root_seq[count[bucket_of(r)]++] = r;
    // count[w] is now the end of bucket w.
    std::uint32_t begin = 0;
    for (unsigned w = 0; w <= workers; ++w) {
        const std::uint32_t end = count[w];
        if (end == begin) continue;
        const std::uint32_t first = chunk_count;
        add_chunks(begin, end, grain_for(end - begin));
        p.chunks[first].split_end = chunk_count;
        if (w < workers)
            exec.submit_to(p.chunks[first], w);
        else
            exec.submit(p.chunks[first]);
        begin = end;
    }
}

void start_list(ListPlan& p, RunState& run) noexcept {
    Executor& exec = *run.exec;
    for (std::uint32_t w = 0; w < p.workers; ++w) {
        ListRunner& r = p.runners[w];
        r.cursor = p.list_off[w];
        r.arrived = false;
    }
    for (std::uint32_t w = 0; w < p.workers; ++w)
        if (p.list_off[w + 1] != p.list_off[w]) exec.submit_to(p.runners[w], w % exec.concurrency());
}

}  // namespace settee::runtime::detail
