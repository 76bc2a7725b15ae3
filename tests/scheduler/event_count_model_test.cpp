// tests/scheduler/event_count_model_test.cpp — every interleaving of the event count's sleep/wake
// protocol (scheduler/src/event_count.hpp) and of how the idle loop, WaitCounter and the pool use it.
//
// Design note
// -----------
// An explicit-state explorer written for this one protocol. A state is every thread's program
// counter and live locals plus the shared words; a breadth-first search with a visited set
// enumerates every reachable state, so the first violation it meets comes with a shortest trace,
// printed step by step (as a warning where a test expects one).
//
// Modelled, one step per shared access, transcribed from event_count.hpp, idle_loop.hpp and
// work_stealing_pool.cpp as of 298aa8d:
//   prepare_wait  state_.fetch_add(kSleeper) | e = epoch_.load()
//   leave         s = state_.load() | CAS {sleepers - 1, signals - 1 if any} (a failure reloads s);
//                 returns whether it took a signal. cancel_wait() is leave().
//   commit_wait   s = state_.load() | while signals(s): CAS take one -> true |
//                 { epoch_.load() != e: break | futex_wait(epoch_, e) } | return leave()
//   notify_one    signal_one: s = state_.load() | signals == sleepers: return | CAS signals + 1 |
//                 epoch_.fetch_add(1) | futex_wake_one.   notify_hint: one load more before it.
//   notify_all    broadcast (so is notify_all_after_fence): sleepers(state_.load()) == 0: return |
//                 epoch_.fetch_add(1) | futex_wake_all
//   idle loop     spin_then_park: while (!done()) { took = false; scan each queue (take a job and
//                 run it); prepare_wait; done() || a queue non-empty ? took = cancel_wait()
//                 : took = commit_wait(e) }; if (took) notify_one(). A worker's done() is false
//                 (no stop_), so it has no step.
//   roles         worker: the idle loop. submitter: pushes jobs, each followed by notify_one, _all
//                 or _hint (a hinting one then runs the worker loop, as a worker that pushed onto
//                 its own deque does). waiter: the loop with done() = "counter zero" (run_until).
//                 finisher: WaitCounter::done(), a fetch_sub, then notify_waiters() = broadcasts
//                 on idle_ and slot0_waiters_. outside: WorkStealingPool::wait(), CAS for slot 0
//                 and run as it, else prepare_wait on slot0_waiters_, re-check "counter zero or
//                 slot 0 free", cancel or commit, pass a taken signal on, retry. holder: the loop
//                 on slot 0, then release_caller_slot() (store, broadcast on slot0_waiters_).
//                 The slot-0 thread does not see workers-only queues (resume jobs); submit_shared()
//                 announces those with notify_all. A job runs its body (a WaitCounter decrement)
//                 on the thread that took it.
//   futex         futex_wait compares and blocks in one step; futex_wake_one wakes any one blocked
//                 thread of that word (the search branches over which); futex_wake_all all of
//                 them; spurious returns are an option.
// Two more protocols for the explorer to refute: Protocol::old_waking_flag, the one before
// d200b27 (`git show d200b27~1:scheduler/src/event_count.hpp`: sleepers_, waking_, epoch_, each
// access a step), and Mutation::first_version, the signal-counting one of d200b27..34781e5:
// notify_all adds min(unsignalled, all) signals and calls futex_wake_one when it added one, and
// no thread passes a taken signal on. Its two lost wake-ups (bug 1: a helping waiter whose
// counter reached zero takes a worker's signal and leaves; bug 2: the slot-0 thread takes
// notify_all's only signal for a resume job) are printed by "...the first signal-counting...".
//
// Abstracted. Sequential consistency only: every access is one atomic step in one order, fences
// are no-ops; whether the C++ orderings give the SC outcomes is the hand argument in
// event_count.hpp. So notify_hint() cannot miss anything here: in C++ its relaxed load of state_
// may be satisfied before its push is visible (store buffering against the sleeper's fetch_add
// and re-check), a window SC does not have; event_count.hpp's notify_hint paragraph argues that
// the process barrier in prepare_wait() closes it, and the perturbation build and TSan exercise
// the real code. Queues are counters with an atomic take (the deques have their own tests); the
// spin phase, stop_, fibers and suspended WaitCounters are left out. A spurious failure of
// compare_exchange_weak reloads the value it held: no change, no transition.
//
// Reductions, none of which hides a violation. Local control flow runs at once (settle()) and
// dead locals are cleared. Threads with the same program are interchangeable: a state is stored
// with their slots sorted (symmetry), and a trace is replayed on unsorted states, so its names
// are real. Without a thread on slot0_waiters_, notify_waiters() skips that half: a load of a
// word nobody else touches.
//
// The property. A state is quiescent when every thread is blocked in futex_wait or finished; it
// is a lost wake-up unless every queue is empty and every blocked thread is a worker. Checked in
// every state: signals <= sleepers; sleepers == the threads between their increment and their
// leave (a ghost bit each); no WaitCounter below zero. The state space is finite although
// workers loop forever (their loop is a cycle in the graph): jobs and notifications are.
//
// Can it fail. State counts computed by hand (with and without symmetry); a floor on the states
// every case explored; the old protocol and the first version must lose their wake-ups; every
// Mutation must be caught. SETTEE_MODEL_VERBOSE=1 prints each configuration's counts, the traces
// and the mutation table; SETTEE_MODEL_MAX_STATES caps a search (default 2M; a capped search
// fails). [model] takes about a second; "[.stress][model-large]" has the large configurations.
// Not caught, so not in the table: signal_one() throttling on any pending signal (it costs
// parallelism, not a wake-up: the taker scans until the queues are empty), and dropping a signal
// taken in commit_wait() (the waiter's counter reached zero after its re-check, and the
// broadcast that follows wakes the sleeper it robbed).
//
// Length: ~1200 lines, twice the house limit. The explorer is ~250 of them; the rest is two
// protocol transcriptions whose every step also prints its trace line, the pool's roles, and the
// configurations; pieces of one unit that nothing else would include.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cassert>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <tuple>
#include <type_traits>
#include <vector>

#include "test_support.hpp"

namespace {
namespace ecm {

using u8 = std::uint8_t;

enum class Protocol : u8 { current, old_waking_flag };

/// Deliberate bugs, each of which the explorer must catch.
enum class Mutation : u8 {
    none,
    first_version,                  // d200b27..34781e5: signal-counting notify_all, no forwarding
    notify_all_counts_signals,      // its first half alone
    no_forwarding,                  // its second half alone
    commit_ignores_pending_signal,  // commit_wait() sleeps without taking a pending signal
    leave_keeps_signal,             // leave() decrements sleepers only
    signal_skips_epoch_bump,        // signal_one() wakes without bumping epoch_
    broadcast_skips_epoch_bump,     // broadcast() wakes without bumping epoch_
    commit_rereads_epoch,           // commit_wait() compares against a fresh epoch_ load
    no_recheck_after_prepare,       // the idle loop commits right after prepare_wait()
    slot0_waits_on_idle,            // outside threads sleep on idle_ and drop what they take
    outside_skips_slot_recheck,     // wait() re-checks only the counter after prepare_wait()
    waiters_woken_one,              // notify_waiters() wakes one sleeper of idle_, not all
};

enum class Notify : u8 { one, all, hint };
enum class Role : u8 { worker, submitter, waiter, holder, outside, finisher };

struct Queue {
    const char* name = "jobs";
    int counter = -1;           // the WaitCounter a job of this queue counts down, or -1
    bool workers_only = false;  // resume jobs: the slot-0 thread cannot run them
};
struct Submit {
    int queue = 0;
    Notify how = Notify::one;
};
struct ThreadSpec {
    Role role = Role::worker;
    const char* name = "W";
    int counter = -1;             // waiter/holder/outside: waits for it; finisher: counts it down
    std::vector<Submit> submits;  // submitter
    bool then_work = false;       // submitter: runs the worker loop afterwards
    bool slot0 = false;           // waiter: on slot 0 (does not see workers-only queues)
};
struct Spec {
    const char* name = "";
    Protocol protocol = Protocol::current;
    Mutation mutation = Mutation::none;
    std::vector<Queue> queues{Queue{}};
    std::vector<int> counters;  // initial WaitCounter values
    bool slot0_busy = false;    // a holder starts on slot 0
    bool spurious_wakeups = false;
    bool symmetry = true;
    std::vector<ThreadSpec> threads;
};

constexpr int kMaxThreads = 5, kMaxQueues = 3, kMaxCounters = 2, kEcs = 2;  // ec 0: idle_, 1: slot0_waiters_
constexpr u8 kAll = 255;
const char* const kEcName[kEcs] = {"idle_", "slot0_waiters_"};

// Program counters, in four groups: the current EventCount (pw_ prepare_wait, cw_ commit_wait,
// lv_ leave, sg_ signal_one, bc_ broadcast), the old one (o_), the roles, and local control flow
// (loc_: settle() runs those at once, so they never appear in a stored state).
enum Pc : u8 {
    done, pw_add, pw_epoch, cw_load, cw_take, cw_reread, cw_epoch, cw_futex, cw_blocked, lv_load, lv_cas, sg_load,
    sg_cas, sg_bump, sg_wake, hint_load, bc_load, bc_bump, bc_wake,
    o_pw_add, o_pw_epoch, o_cancel_sub, o_cw_epoch, o_cw_futex, o_cw_blocked, o_cw_sub, o_clr_load, o_clr_store,
    o_n_load, o_n_xchg, o_n_bump, o_n_wake, o_na_load, o_na_bump, o_na_wake,
    idle_top, idle_scan, idle_rchk_done, idle_rchk_q, body_dec, sub_push, out_entry, out_cas, out_rchk_c,
    out_rchk_busy, out_after, rel_store,
    loc_idle_loop, loc_idle_exit, loc_commit, loc_body_notify2, loc_sub_next, loc_out_fwd
};

struct ThreadState {
    u8 pc, ret, ec, sl, sg, e, arg, k, cont, announced, took;
};
struct EcState {
    u8 sleepers, signals, epoch, waking;
};
struct State {
    ThreadState t[kMaxThreads];
    EcState ec[kEcs];
    u8 queue[kMaxQueues];
    u8 counter[kMaxCounters];
    u8 slot0_busy;
    bool operator==(const State& o) const { return std::memcmp(this, &o, sizeof(State)) == 0; }
};
static_assert(std::has_unique_object_representations_v<State>, "states are compared as bytes");

std::uint64_t hash_state(const State& s) {
    unsigned char b[sizeof(State)];
    std::memcpy(b, &s, sizeof(State));
    std::uint64_t h = 0x9e3779b97f4a7c15ull;
    for (std::size_t i = 0; i < sizeof(State); i += 8) {
        std::uint64_t w = 0;
        std::memcpy(&w, b + i, std::min<std::size_t>(8, sizeof(State) - i));
        h = (h ^ w) * 0xff51afd7ed558ccdull;
        h ^= h >> 32;
    }
    return h;
}

template <class... A>
std::string fmt(const char* f, A... a) {
    if constexpr (sizeof...(A) == 0) {
        return f;
    } else {
        char buf[256];
        std::snprintf(buf, sizeof buf, f, a...);
        return buf;
    }
}

bool same_program(const ThreadSpec& a, const ThreadSpec& b) {
    auto same = [](const Submit& x, const Submit& y) { return x.queue == y.queue && x.how == y.how; };
    return a.role == b.role && a.counter == b.counter && a.then_work == b.then_work && a.slot0 == b.slot0 &&
           std::equal(a.submits.begin(), a.submits.end(), b.submits.begin(), b.submits.end(), same);
}

struct Succ {
    State state;
    int thread;
    std::string what;
};

class Model {
public:
    explicit Model(const Spec& spec) : spec_(spec) {
        assert(threads() <= kMaxThreads && spec.queues.size() <= kMaxQueues && spec.counters.size() <= kMaxCounters);
        for (int i = 0; i < threads(); ++i) {
            assert(next_visible(i, 0) >= 0 && "every thread that scans needs a queue it can see");
            group_[i] = i;
            for (int j = 0; j < i && spec.symmetry; ++j)
                if (same_program(spec.threads[j], spec.threads[i])) {
                    group_[i] = group_[j];
                    break;
                }
            if (spec.threads[i].role == Role::holder || spec.threads[i].role == Role::outside) uses_slot0_ec_ = true;
        }
    }

    [[nodiscard]] State initial() const {
        State s{};
        for (std::size_t c = 0; c < spec_.counters.size(); ++c) s.counter[c] = static_cast<u8>(spec_.counters[c]);
        s.slot0_busy = spec_.slot0_busy ? 1 : 0;
        for (int i = 0; i < threads(); ++i) {
            ThreadState& th = s.t[i];
            const ThreadSpec& ts = spec_.threads[i];
            th.pc = ts.role == Role::submitter  ? (ts.submits.empty() ? loc_sub_next : sub_push)
                    : ts.role == Role::outside  ? out_entry
                    : ts.role == Role::finisher ? body_dec
                                                : loc_idle_loop;
            if (ts.role == Role::finisher) th.k = static_cast<u8>(ts.counter);
            settle(s, i);
        }
        return s;
    }

    /// Sorts the slots of interchangeable threads, so that symmetric states are one.
    void canonicalize(State& s) const {
        for (int i = 1; i < threads(); ++i)
            for (int j = i;
                 j > 0 && group_[j - 1] == group_[j] && std::memcmp(&s.t[j - 1], &s.t[j], sizeof(ThreadState)) > 0; --j)
                std::swap(s.t[j - 1], s.t[j]);
    }

    void successors(const State& s, bool describe, std::vector<Succ>& out) const {
        for (int i = 0; i < threads(); ++i) {
            const u8 pc = s.t[i].pc;
            if (pc == done) continue;
            if (!blocked(pc)) {
                step(s, i, describe, out);
            } else if (spec_.spurious_wakeups) {
                State n = s;
                n.t[i].pc = woken_pc(pc);
                out.push_back(Succ{n, i, describe ? "futex_wait returns spuriously" : ""});
            }
        }
    }

    [[nodiscard]] bool quiescent(const State& s) const {
        for (int i = 0; i < threads(); ++i)
            if (s.t[i].pc != done && !blocked(s.t[i].pc)) return false;
        return true;
    }

    /// Empty when the state is fine, else what is wrong with it.
    [[nodiscard]] std::string violation(const State& s) const {
        for (int e = 0; e < kEcs; ++e) {
            int announced = 0;
            for (int i = 0; i < threads(); ++i) announced += s.t[i].announced != 0 && s.t[i].ec == e;
            if (s.ec[e].signals > s.ec[e].sleepers)
                return fmt("invariant broken: signals (%d) > sleepers (%d) on %s", s.ec[e].signals, s.ec[e].sleepers,
                           kEcName[e]);
            if (s.ec[e].sleepers != announced)
                return fmt("invariant broken: sleepers (%d) != threads announced on %s (%d)", s.ec[e].sleepers,
                           kEcName[e], announced);
        }
        for (std::size_t c = 0; c < spec_.counters.size(); ++c)
            if (s.counter[c] > spec_.counters[c]) return fmt("WaitCounter C%zu below zero", c);
        if (!quiescent(s)) return {};
        for (std::size_t q = 0; q < spec_.queues.size(); ++q)
            if (s.queue[q] != 0)
                return fmt("lost wake-up: every thread is blocked or finished, %d job(s) left in %s", s.queue[q],
                           spec_.queues[q].name);
        for (int i = 0; i < threads(); ++i)
            if (blocked(s.t[i].pc) && done_counter(i) >= 0)
                return fmt("lost wake-up: %s sleeps for ever (C%d = %d)", name(i), done_counter(i),
                           s.counter[done_counter(i)]);
        return {};
    }

    [[nodiscard]] std::string summary(const State& s) const {
        std::string out;
        for (int e = 0; e < (uses_slot0_ec_ ? 2 : 1); ++e) {
            out += fmt(old() ? "%s{sleepers_ %d waking_ %d epoch_ %d" : "%s{sleepers %d signals %d epoch %d",
                       kEcName[e], s.ec[e].sleepers, old() ? s.ec[e].waking : s.ec[e].signals, s.ec[e].epoch);
            std::string b;
            for (int i = 0; i < threads(); ++i)
                if (blocked(s.t[i].pc) && s.t[i].ec == e) b += std::string(b.empty() ? "" : ",") + name(i);
            out += b.empty() ? "} " : " blocked: " + b + "} ";
        }
        for (std::size_t q = 0; q < spec_.queues.size(); ++q) out += fmt("%s=%d ", spec_.queues[q].name, s.queue[q]);
        for (std::size_t c = 0; c < spec_.counters.size(); ++c) out += fmt("C%zu=%d ", c, s.counter[c]);
        if (uses_slot0_ec_) out += fmt("slot0_busy=%d", s.slot0_busy);
        return out;
    }

    [[nodiscard]] std::string threads_line(const State& s) const {
        std::string out;
        for (int i = 0; i < threads(); ++i)
            out += fmt("%s%s %s", i ? ", " : "", name(i),
                       s.t[i].pc == done    ? "finished"
                       : blocked(s.t[i].pc) ? (std::string("blocked on ") + kEcName[s.t[i].ec]).c_str()
                                            : "running");
        return out;
    }

    [[nodiscard]] int threads() const { return static_cast<int>(spec_.threads.size()); }
    [[nodiscard]] const char* name(int i) const { return spec_.threads[i].name; }
    static bool blocked(u8 pc) { return pc == cw_blocked || pc == o_cw_blocked; }

private:
    [[nodiscard]] bool old() const { return spec_.protocol == Protocol::old_waking_flag; }
    [[nodiscard]] bool mut(Mutation m) const { return spec_.mutation == m; }
    static u8 woken_pc(u8 pc) { return pc == cw_blocked ? cw_epoch : o_cw_epoch; }
    [[nodiscard]] u8 slot0_ec() const { return mut(Mutation::slot0_waits_on_idle) ? 0 : 1; }
    [[nodiscard]] bool forwards() const { return !mut(Mutation::first_version) && !mut(Mutation::no_forwarding); }
    [[nodiscard]] bool all_counts_signals() const {
        return mut(Mutation::first_version) || mut(Mutation::notify_all_counts_signals);
    }
    [[nodiscard]] int done_counter(int i) const {
        const Role r = spec_.threads[i].role;
        return r == Role::waiter || r == Role::holder || r == Role::outside ? spec_.threads[i].counter : -1;
    }
    [[nodiscard]] int next_visible(int i, int from) const {
        const ThreadSpec& t = spec_.threads[i];
        const bool slot0 = t.slot0 || t.role == Role::holder || t.role == Role::outside;
        for (int q = from; q < static_cast<int>(spec_.queues.size()); ++q)
            if (!(slot0 && spec_.queues[q].workers_only)) return q;
        return -1;
    }

    // ---- calls into the EventCount: local control flow; the callee's first access is the next step
    void enter_prepare(ThreadState& th, u8 ec, u8 ret) const {
        th.ec = ec;
        th.ret = ret;
        th.pc = old() ? o_pw_add : pw_add;
    }
    void enter_cancel(ThreadState& th, u8 ret) const {
        th.ret = ret;
        th.pc = old() ? o_cancel_sub : lv_load;
    }
    void enter_commit(ThreadState& th, u8 ret) const {
        th.ret = ret;
        th.pc = old() ? o_cw_epoch : cw_load;
    }
    void enter_notify(ThreadState& th, u8 ec, Notify how, u8 ret) const {
        th.ec = ec;
        th.ret = ret;
        th.arg = 1;
        if (old())
            th.pc = how == Notify::one ? o_n_load : o_na_load;  // (its notify_hint is not modelled)
        else if (how == Notify::all && all_counts_signals())
            th.pc = sg_load, th.arg = kAll;  // the first version's signal(kAll)
        else
            th.pc = how == Notify::hint ? hint_load : how == Notify::one ? sg_load : bc_load;
    }
    static void ret_ec(ThreadState& th) {
        th.pc = th.ret;
        th.ret = th.sl = th.sg = th.arg = 0;
        if (!th.announced) th.ec = th.e = 0;
    }
    [[nodiscard]] u8 after_signal_check() const { return mut(Mutation::commit_rereads_epoch) ? cw_reread : cw_epoch; }

    // signal_one() (arg 1) or the first version's signal(kAll): return, or go to the CAS.
    void signal_decide(ThreadState& th) const {
        if (th.sg == th.sl)
            ret_ec(th);
        else
            th.pc = sg_cas;
    }

    /// Runs the local control flow of thread i up to its next shared access.
    void settle(State& n, int i) const {
        ThreadState& th = n.t[i];
        const ThreadSpec& ts = spec_.threads[i];
        for (;;) {
            switch (th.pc) {
                case loc_idle_loop:  // while (!done()) { took = false; run_one() ...
                    th.k = 0;
                    if (done_counter(i) >= 0) {
                        th.pc = idle_top;
                    } else {
                        th.took = 0;
                        th.pc = idle_scan;
                        th.k = static_cast<u8>(next_visible(i, 0));
                    }
                    continue;
                case loc_idle_exit: {  // ... } if (took) notify_one(); then the caller's own exit
                    const u8 exit = ts.role == Role::waiter ? done : rel_store;
                    if (th.took && forwards()) {
                        enter_notify(th, 0, Notify::one, exit);
                    } else {
                        th.pc = exit;
                    }
                    th.took = 0;
                    continue;
                }
                case loc_commit: enter_commit(th, loc_idle_loop); continue;
                case loc_body_notify2: {  // notify_waiters(), second half: slot0_waiters_
                    const u8 r = th.cont;
                    th.cont = 0;
                    if (uses_slot0_ec_)
                        enter_notify(th, slot0_ec(), Notify::all, r);
                    else
                        th.pc = r;
                    continue;
                }
                case loc_sub_next:
                    if (++th.k < ts.submits.size()) {
                        th.pc = sub_push;
                    } else {
                        th.k = 0;
                        th.pc = ts.then_work ? loc_idle_loop : done;
                    }
                    continue;
                case loc_out_fwd:  // wait(): if (took_signal) slot0_waiters_.notify_one();
                    if (th.took && forwards() && !mut(Mutation::slot0_waits_on_idle))
                        enter_notify(th, slot0_ec(), Notify::one, out_after);
                    else
                        th.pc = out_after;
                    th.took = 0;
                    continue;
                default: return;
            }
        }
    }

    void emit(State& n, int i, std::string what, std::vector<Succ>& out) const {
        settle(n, i);
        out.push_back(Succ{n, i, std::move(what)});
    }

    void wake(State n, int i, bool all, bool d, std::vector<Succ>& out) const {
        ThreadState& th = n.t[i];
        const u8 ec = th.ec;
        const std::string call =
            fmt("%s on %s", all ? "futex_wake_all(epoch_)" : "futex_wake_one(epoch_)", kEcName[ec]);
        std::vector<int> sleeping;
        for (int j = 0; j < threads(); ++j)
            if (blocked(n.t[j].pc) && n.t[j].ec == ec) sleeping.push_back(j);
        ret_ec(th);
        if (sleeping.empty() || all) {
            for (int j : sleeping) n.t[j].pc = woken_pc(n.t[j].pc);
            emit(n, i, d ? call + (sleeping.empty() ? ": nobody is blocked" : ": wakes every blocked thread") : "",
                 out);
            return;
        }
        for (int j : sleeping) {
            State m = n;
            m.t[j].pc = woken_pc(m.t[j].pc);
            emit(m, i, d ? call + ": wakes " + name(j) : "", out);
        }
    }

    void step(const State& s, int i, bool d, std::vector<Succ>& out) const {
        State n = s;
        ThreadState& th = n.t[i];
        EcState& E = n.ec[th.ec];
        const ThreadSpec& ts = spec_.threads[i];
        const char* ecn = kEcName[th.ec];
        std::string w;
        auto say = [&](const char* f, auto... a) {
            if (d) w += fmt(f, a...);
        };
        auto load_state = [&] { th.sl = E.sleepers, th.sg = E.signals; };
        const bool cas_ok = E.sleepers == th.sl && E.signals == th.sg;
        switch (th.pc) {
            // ---------------------------------------------------------------- EventCount (current)
            case pw_add:
                ++E.sleepers, th.announced = 1, th.pc = pw_epoch;
                say("prepare_wait(%s): state_.fetch_add(kSleeper) -> sleepers %d", ecn, E.sleepers);
                break;
            case pw_epoch:
                th.e = E.epoch;
                say("prepare_wait: e = epoch_.load() = %d", th.e);
                ret_ec(th);
                break;
            case cw_load:
                load_state();
                say("commit_wait: s = state_.load() = {sleepers %d, signals %d}", th.sl, th.sg);
                if (th.sg == 0 || mut(Mutation::commit_ignores_pending_signal))
                    th.sl = th.sg = 0, th.pc = after_signal_check();
                else
                    th.pc = cw_take;
                break;
            case cw_take:
                if (cas_ok) {
                    --E.sleepers, --E.signals, th.announced = 0, th.took = 1;
                    say("commit_wait: CAS succeeds: takes the pending signal, does not sleep (returns true)");
                    ret_ec(th);
                    break;
                }
                load_state();
                say("commit_wait: CAS fails, s = {sleepers %d, signals %d}", th.sl, th.sg);
                if (th.sg == 0) th.sl = 0, th.pc = after_signal_check();
                break;
            case cw_reread:
                th.e = E.epoch, th.pc = cw_epoch;
                say("commit_wait (mutant): e = epoch_.load() = %d", th.e);
                break;
            case cw_epoch:
                th.pc = E.epoch != th.e ? lv_load : cw_futex;
                say(E.epoch != th.e ? "commit_wait: epoch_.load() = %d != e: return leave()"
                                    : "commit_wait: epoch_.load() = %d == e",
                    E.epoch);
                break;
            case cw_futex:
                th.pc = E.epoch != th.e ? cw_epoch : cw_blocked;
                say(E.epoch != th.e ? "futex_wait(epoch_, %d): epoch_ is %d, returns at once"
                                    : "futex_wait(epoch_, %d): blocks",
                    th.e, E.epoch);
                break;
            case lv_load:
                load_state(), th.pc = lv_cas;
                say("leave: s = state_.load() = {sleepers %d, signals %d}", th.sl, th.sg);
                break;
            case lv_cas:
                if (cas_ok) {
                    const u8 take = th.sg != 0 && !mut(Mutation::leave_keeps_signal) ? 1 : 0;
                    E.sleepers = static_cast<u8>(th.sl - 1), E.signals = static_cast<u8>(th.sg - take);
                    th.announced = 0, th.took = take;
                    say("leave: CAS -> {sleepers %d, signals %d} succeeds%s", E.sleepers, E.signals,
                        take ? " (takes a signal: returns true)" : "");
                    ret_ec(th);
                    break;
                }
                load_state();
                say("leave: CAS fails, s = {sleepers %d, signals %d}", th.sl, th.sg);
                break;
            case sg_load:
                load_state();
                say("%s on %s: s = state_.load() = {sleepers %d, signals %d}",
                    th.arg == 1 ? "signal_one" : "signal(kAll)", ecn, th.sl, th.sg);
                signal_decide(th);
                if (th.pc != sg_cas) say(": every sleeper holds a signal, returns");
                break;
            case sg_cas: {
                const u8 added = th.arg == 1 ? 1 : static_cast<u8>(th.sl - th.sg);
                if (cas_ok) {
                    E.signals = static_cast<u8>(E.signals + added);
                    th.arg = added, th.pc = mut(Mutation::signal_skips_epoch_bump) ? sg_wake : sg_bump;
                    say("signal: CAS signals += %d succeeds -> signals %d", added, E.signals);
                    break;
                }
                load_state();
                say("signal: CAS fails, s = {sleepers %d, signals %d}", th.sl, th.sg);
                signal_decide(th);
                if (th.pc != sg_cas) say(": every sleeper holds a signal, returns");
                break;
            }
            case sg_bump:
                ++E.epoch, th.pc = sg_wake;
                say("signal: epoch_.fetch_add(1) -> %d", E.epoch);
                break;
            case sg_wake: wake(n, i, th.arg != 1, d, out); return;  // signal(kAll) woke all when it added > 1
            case hint_load:
                load_state();
                say("notify_hint: s = state_.load(relaxed) = {sleepers %d, signals %d}", th.sl, th.sg);
                if (th.sl == th.sg) {
                    say(": returns");
                    ret_ec(th);
                } else {
                    th.sl = th.sg = 0, th.pc = sg_load;
                }
                break;
            case bc_load:
                say("broadcast on %s: state_.load(): sleepers %d%s", ecn, E.sleepers,
                    E.sleepers == 0 ? ": returns" : "");
                if (E.sleepers == 0)
                    ret_ec(th);
                else
                    th.pc = mut(Mutation::broadcast_skips_epoch_bump) ? bc_wake : bc_bump;
                break;
            case bc_bump:
                ++E.epoch, th.pc = bc_wake;
                say("broadcast: epoch_.fetch_add(1) -> %d", E.epoch);
                break;
            case bc_wake: wake(n, i, true, d, out); return;
            // ---------------------------------------------------------------- EventCount (old)
            case o_pw_add:
                ++E.sleepers, th.announced = 1, th.pc = o_pw_epoch;
                say("prepare_wait(%s): sleepers_.fetch_add(1) -> %d", ecn, E.sleepers);
                break;
            case o_pw_epoch:
                th.e = E.epoch;
                say("prepare_wait: e = epoch_.load() = %d", th.e);
                ret_ec(th);
                break;
            case o_cancel_sub:
            case o_cw_sub:
                say("%s: sleepers_.fetch_sub(1) -> %d", th.pc == o_cw_sub ? "commit_wait" : "cancel_wait",
                    E.sleepers - 1);
                --E.sleepers, th.announced = 0, th.pc = o_clr_load;
                break;
            case o_cw_epoch:
                th.pc = E.epoch == th.e ? o_cw_futex : o_cw_sub;
                say("commit_wait: epoch_.load() = %d %s e", E.epoch, E.epoch == th.e ? "==" : "!=");
                break;
            case o_cw_futex:
                th.pc = E.epoch != th.e ? o_cw_epoch : o_cw_blocked;
                say(E.epoch != th.e ? "futex_wait(epoch_, %d): epoch_ is %d, returns at once"
                                    : "futex_wait(epoch_, %d): blocks",
                    th.e, E.epoch);
                break;
            case o_clr_load:
                say("clear_waking: waking_.load() = %d", E.waking);
                if (E.waking)
                    th.pc = o_clr_store;
                else
                    ret_ec(th);
                break;
            case o_clr_store:
                E.waking = 0;
                say("clear_waking: waking_.store(false)");
                ret_ec(th);
                break;
            case o_n_load:
            case o_na_load:
                say("%s: sleepers_.load() = %d%s", th.pc == o_n_load ? "notify_one" : "notify_all", E.sleepers,
                    E.sleepers == 0 ? ": returns" : "");
                if (E.sleepers == 0)
                    ret_ec(th);
                else
                    th.pc = th.pc == o_n_load ? o_n_xchg : o_na_bump;
                break;
            case o_n_xchg:
                say("notify_one: waking_.exchange(true) = %d%s", E.waking,
                    E.waking ? ": a wake-up is 'in flight', returns" : "");
                if (E.waking)
                    ret_ec(th);
                else
                    E.waking = 1, th.pc = o_n_bump;
                break;
            case o_n_bump:
            case o_na_bump:
                ++E.epoch, th.pc = th.pc == o_n_bump ? o_n_wake : o_na_wake;
                say("notify: epoch_.fetch_add(1) -> %d", E.epoch);
                break;
            case o_n_wake:
            case o_na_wake: wake(n, i, th.pc == o_na_wake, d, out); return;
            // ---------------------------------------------------------------- roles
            case idle_top:
            case idle_rchk_done: {
                const int c = done_counter(i);
                const bool zero = n.counter[c] == 0, top = th.pc == idle_top;
                say("%sdone(): C%d = %d%s", top ? "" : "re-check: ", c, n.counter[c],
                    !zero ? ""
                    : top ? ": leaves the wait loop"
                          : ": cancel_wait()");
                if (zero && top) {
                    th.pc = loc_idle_exit;
                } else if (zero) {
                    enter_cancel(th, loc_idle_loop);
                } else {
                    th.took = 0;  // top: took_signal = false; re-check: it is already
                    th.pc = top ? idle_scan : idle_rchk_q;
                    th.k = static_cast<u8>(next_visible(i, 0));
                }
                break;
            }
            case idle_scan: {
                const int q = th.k, nx = next_visible(i, q + 1);
                if (n.queue[q] > 0) {
                    --n.queue[q];
                    const int c = spec_.queues[q].counter;
                    say("run_one: takes a job from %s", spec_.queues[q].name);
                    if (c >= 0)
                        th.pc = body_dec, th.k = static_cast<u8>(c), th.cont = loc_idle_loop;
                    else
                        th.pc = loc_idle_loop;
                } else if (nx >= 0) {
                    th.k = static_cast<u8>(nx);
                    say("run_one: %s is empty", spec_.queues[q].name);
                } else {
                    say("run_one: %s is empty, nothing found: prepare_wait()", spec_.queues[q].name);
                    const bool recheck = !mut(Mutation::no_recheck_after_prepare);
                    const u8 ret = !recheck ? loc_commit : done_counter(i) >= 0 ? idle_rchk_done : idle_rchk_q;
                    th.k = ret == idle_rchk_q ? static_cast<u8>(next_visible(i, 0)) : 0;
                    enter_prepare(th, 0, ret);
                }
                break;
            }
            case idle_rchk_q: {
                const int q = th.k, nx = next_visible(i, q + 1);
                if (n.queue[q] > 0) {
                    say("re-check: %s = %d: cancel_wait()", spec_.queues[q].name, n.queue[q]);
                    th.k = 0;
                    enter_cancel(th, loc_idle_loop);
                } else if (nx >= 0) {
                    say("re-check: %s is empty", spec_.queues[q].name);
                    th.k = static_cast<u8>(nx);
                } else {
                    say("re-check: %s is empty, nothing visible: commit_wait(e)", spec_.queues[q].name);
                    th.k = 0;
                    enter_commit(th, loc_idle_loop);
                }
                break;
            }
            case body_dec: {
                const int c = th.k;
                const u8 was = n.counter[c];
                n.counter[c] = static_cast<u8>(was - 1), th.k = 0;
                say("WaitCounter C%d::done(): fetch_sub -> %d%s", c, n.counter[c],
                    was == 1 ? ": notify_waiters()" : "");
                if (was == 1)
                    enter_notify(th, 0, mut(Mutation::waiters_woken_one) ? Notify::one : Notify::all, loc_body_notify2);
                else
                    th.pc = th.cont, th.cont = 0;
                break;
            }
            case sub_push: {
                const Submit& sub = ts.submits[th.k];
                ++n.queue[sub.queue];
                static const char* const how[] = {"notify_one", "notify_all", "notify_hint"};
                say("submit: pushes a job to %s (now %d), then %s()", spec_.queues[sub.queue].name, n.queue[sub.queue],
                    how[static_cast<int>(sub.how)]);
                enter_notify(th, 0, sub.how, loc_sub_next);
                break;
            }
            case out_entry:
            case out_after:
                say("wait: counter C%d = %d%s", ts.counter, n.counter[ts.counter],
                    n.counter[ts.counter] == 0 ? ": returns" : "");
                th.pc = n.counter[ts.counter] == 0 ? done : out_cas;
                break;
            case out_cas:
                if (n.slot0_busy == 0) {
                    n.slot0_busy = 1, th.pc = loc_idle_loop;
                    say("wait: CAS caller_slot_busy_ false -> true succeeds: runs as slot 0");
                } else {
                    say("wait: CAS caller_slot_busy_ fails: prepare_wait() on %s", kEcName[slot0_ec()]);
                    enter_prepare(th, slot0_ec(), out_rchk_c);
                }
                break;
            case out_rchk_c:
                say("wait: re-check: C%d = %d%s", ts.counter, n.counter[ts.counter],
                    n.counter[ts.counter] == 0 ? ": cancel_wait()" : "");
                if (n.counter[ts.counter] == 0)
                    enter_cancel(th, loc_out_fwd);
                else if (mut(Mutation::outside_skips_slot_recheck))
                    enter_commit(th, loc_out_fwd);
                else
                    th.pc = out_rchk_busy;
                break;
            case out_rchk_busy:
                say(n.slot0_busy == 0 ? "wait: re-check: slot 0 is free: cancel_wait()"
                                      : "wait: re-check: slot 0 busy: commit_wait(e)");
                if (n.slot0_busy == 0)
                    enter_cancel(th, loc_out_fwd);
                else
                    enter_commit(th, loc_out_fwd);
                break;
            case rel_store:
                n.slot0_busy = 0;
                say("release_caller_slot: caller_slot_busy_.store(false), notify_all_after_fence()");
                enter_notify(th, slot0_ec(), Notify::all, done);
                break;
            default: return;  // done / blocked: no step
        }
        emit(n, i, std::move(w), out);
    }

    const Spec& spec_;
    int group_[kMaxThreads] = {};
    bool uses_slot0_ec_ = false;
};

/// Open-addressing set of the states stored in a vector (slot = index + 1).
class StateSet {
public:
    explicit StateSet(std::vector<State>& states) : states_(states), slots_(1u << 12) {}

    /// Appends `s` to the vector and returns true when it is new.
    bool insert(const State& s) {
        if ((states_.size() + 1) * 2 > slots_.size()) grow();
        std::size_t h = hash_state(s) & (slots_.size() - 1);
        for (; slots_[h] != 0; h = (h + 1) & (slots_.size() - 1))
            if (states_[slots_[h] - 1] == s) return false;
        states_.push_back(s);
        slots_[h] = static_cast<std::uint32_t>(states_.size());
        return true;
    }

private:
    void grow() {
        std::vector<std::uint32_t> bigger(slots_.size() * 2);
        for (std::uint32_t v : slots_) {
            if (v == 0) continue;
            std::size_t h = hash_state(states_[v - 1]) & (bigger.size() - 1);
            while (bigger[h] != 0) h = (h + 1) & (bigger.size() - 1);
            bigger[h] = v;
        }
        slots_.swap(bigger);
    }

    std::vector<State>& states_;
    std::vector<std::uint32_t> slots_;
};

struct Result {
    std::size_t states = 0, transitions = 0, quiescent = 0, depth = 0;
    bool complete = false;  // every reachable state explored, no violation
    bool limit_hit = false;
    std::string violation;
    std::vector<std::string> trace;

    [[nodiscard]] std::string report(const char* name) const {
        std::string out = fmt("%s: %zu states, %zu transitions, %zu quiescent, depth %zu", name, states, transitions,
                              quiescent, depth);
        if (!violation.empty()) out += "\n  VIOLATION: " + violation;
        return out;
    }
    [[nodiscard]] std::string trace_text() const {
        std::string out;
        for (const std::string& l : trace) out += l + "\n";
        return out;
    }
};

std::size_t state_limit(std::size_t fallback = 2'000'000) {
    const char* v = std::getenv("SETTEE_MODEL_MAX_STATES");
    return v != nullptr ? std::strtoull(v, nullptr, 10) : fallback;
}

/// Breadth-first search of every state reachable from the initial one; stops at the first
/// violation, whose trace is then a shortest one.
Result explore(const Spec& spec, std::size_t limit) {
    const Model m(spec);
    Result r;
    std::vector<State> states;
    std::vector<std::uint32_t> parent{0};
    StateSet seen(states);
    State first = m.initial();
    m.canonicalize(first);
    seen.insert(first);
    r.violation = m.violation(first);
    std::size_t bad = 0;
    std::vector<Succ> succ;
    for (std::size_t i = 0; i < states.size() && r.violation.empty(); ++i) {
        succ.clear();
        const State current = states[i];  // `states` may grow below
        m.successors(current, false, succ);
        r.transitions += succ.size();
        if (m.quiescent(current)) ++r.quiescent;
        for (Succ& sc : succ) {
            m.canonicalize(sc.state);
            if (!seen.insert(sc.state)) continue;
            parent.push_back(static_cast<std::uint32_t>(i));
            r.violation = m.violation(sc.state);
            if (!r.violation.empty()) {
                bad = states.size() - 1;
                break;
            }
            if (states.size() >= limit) {
                r.limit_hit = true;
                r.violation = "state limit reached (SETTEE_MODEL_MAX_STATES)";
                break;
            }
        }
    }
    r.states = states.size();
    for (std::size_t at = states.size() - 1; at != 0; at = parent[at]) ++r.depth;  // the last found is deepest
    r.complete = r.violation.empty();
    if (r.complete || r.limit_hit) return r;
    // The trace: replay the path on unsorted states, with descriptions, matching each step's
    // sorted successor against the stored one.
    std::vector<std::size_t> path;
    for (std::size_t at = bad;; at = parent[at]) {
        path.push_back(at);
        if (at == 0) break;
    }
    std::reverse(path.begin(), path.end());
    State actual = m.initial();
    r.trace = {spec.name, fmt("  %3d. %-4s %s", 0, "", "initial state"), "         " + m.summary(actual)};
    for (std::size_t p = 1; p < path.size(); ++p) {
        succ.clear();
        m.successors(actual, true, succ);
        for (const Succ& sc : succ) {
            State sorted = sc.state;
            m.canonicalize(sorted);
            if (!(sorted == states[path[p]])) continue;
            r.trace.push_back(fmt("  %3zu. %-4s %s", p, m.name(sc.thread), sc.what.c_str()));
            r.trace.push_back("         " + m.summary(sc.state));
            actual = sc.state;
            break;
        }
    }
    r.trace.push_back("  final: " + m.threads_line(actual));
    r.trace.push_back("  => " + r.violation);
    return r;
}

bool verbose() { return std::getenv("SETTEE_MODEL_VERBOSE") != nullptr; }

Result run(const Spec& spec, std::size_t limit = state_limit()) {
    Result r = explore(spec, limit);
    if (verbose()) {
        std::printf("%s\n%s", r.report(spec.name).c_str(), r.trace_text().c_str());
        std::fflush(stdout);
    }
    return r;
}

// ---- building blocks of the configurations (assignments, not designated initializers: every
// field keeps its default without -Wmissing-field-initializers)
ThreadSpec thread(Role role, const char* name, int counter = -1) {
    ThreadSpec t;
    t.role = role;
    t.name = name;
    t.counter = counter;
    return t;
}
ThreadSpec submitter(const char* name, std::vector<Submit> submits, bool then_work = false) {
    ThreadSpec t = thread(Role::submitter, name);
    t.submits = std::move(submits);
    t.then_work = then_work;
    return t;
}
ThreadSpec waiter(const char* name, int counter, bool slot0) {
    ThreadSpec t = thread(Role::waiter, name, counter);
    t.slot0 = slot0;
    return t;
}
Queue queue(const char* name, int counter, bool workers_only = false) {
    Queue q;
    q.name = name;
    q.counter = counter;
    q.workers_only = workers_only;
    return q;
}
std::vector<Submit> jobs(int n, Notify how, int queue = 0) { return std::vector<Submit>(n, Submit{queue, how}); }

/// Workers and submitters on idle_ alone.
Spec workers_spec(const char* name, std::vector<ThreadSpec> submitters, int workers, Protocol p = Protocol::current) {
    Spec s;
    s.name = name;
    s.protocol = p;
    static const char* const names[] = {"W1", "W2", "W3"};
    for (int i = 0; i < workers; ++i) s.threads.push_back(thread(Role::worker, names[i]));
    for (ThreadSpec& t : submitters) s.threads.push_back(std::move(t));
    return s;
}

/// Bug 1's configuration (n = 1): a helping waiter X shares idle_ with a worker; F brings C0 to
/// zero while N's n jobs are announced with notify_one.
Spec waiter_and_work_spec(int n = 1) {
    Spec s;
    s.name = n == 1 ? "WaitCounter + work on one idle_: waiter X, worker, finisher F, submitter N x1 notify_one"
                    : "WaitCounter + work on one idle_: waiter X, worker, finisher F, submitter N x2 notify_one";
    s.counters = {1};
    s.threads = {waiter("X", 0, true), thread(Role::worker, "W1"), thread(Role::finisher, "F", 0),
                 submitter("N", jobs(n, Notify::one))};
    return s;
}

/// X waits for C0, which N's first job (queue A) counts down; its second (B) is for anyone.
Spec waiter_job_spec() {
    Spec s;
    s.name = "WaitCounter + work on one idle_: waiter X, worker, submitter N (A for C0, then B) notify_one";
    s.queues = {queue("A", 0), queue("B", -1)};
    s.counters = {1};
    s.threads = {waiter("X", 0, false), thread(Role::worker, "W1"),
                 submitter("N", {Submit{0, Notify::one}, Submit{1, Notify::one}})};
    return s;
}

/// Bug 2's configuration: the slot-0 holder H waits for C0, which only a resume job (workers
/// only) counts down; submit_shared() announces it with `how` (notify_all; notify_one before d200b27).
Spec resume_spec(Notify how) {
    Spec s;
    s.name = how == Notify::all ? "pool: resume job for the slot-0 thread's counter, notify_all"
                                : "pool: resume job announced with notify_one (before d200b27)";
    s.queues = {queue("jobs", -1), queue("ready", 0, true)};  // "jobs" stays empty: H scans it
    s.counters = {1};
    s.slot0_busy = true;
    s.threads = {thread(Role::worker, "W1"), thread(Role::holder, "H", 0), submitter("N", jobs(1, how, 1))};
    return s;
}

/// Slot 0 held all along by a thread outside the model; O waits for C0 on slot0_waiters_.
Spec outside_spec(Mutation mutation = Mutation::none) {
    Spec s;
    s.name = "pool: outside waiter O while slot 0 stays held, worker, submitter x1 notify_one";
    s.mutation = mutation;
    s.queues = {queue("jobs", 0)};
    s.counters = {1};
    s.slot0_busy = true;
    s.threads = {thread(Role::worker, "W1"), thread(Role::outside, "O", 0), submitter("N", jobs(1, Notify::one))};
    return s;
}

/// H holds slot 0 and waits for C0 (<- J1), O waits for C1 (<- J2), with `workers` workers:
/// with `split`, N1 and N2 submit one each; else one submitter N pushes J1 then J2.
Spec slot0_spec(int workers, bool split) {
    Spec s;
    s.name = split     ? "pool: slot-0 holder H, outside waiter O, worker, submitters N1 (J1), N2 (J2)"
             : workers ? "pool: slot-0 holder H, outside waiter O, worker, submitter N (J1 then J2)"
                       : "pool without workers: slot-0 holder H, outside waiter O, submitter N (J1 then J2)";
    s.queues = {queue("J1", 0), queue("J2", 1)};
    s.counters = {1, 1};
    s.slot0_busy = true;
    s.threads = {thread(Role::holder, "H", 0), thread(Role::outside, "O", 1)};
    if (workers) s.threads.insert(s.threads.begin(), thread(Role::worker, "W1"));
    if (split)
        s.threads.push_back(submitter("N1", jobs(1, Notify::one, 0))),
            s.threads.push_back(submitter("N2", jobs(1, Notify::one, 1)));
    else
        s.threads.push_back(submitter("N", {Submit{0, Notify::one}, Submit{1, Notify::one}}));
    return s;
}

/// Whether the trace has a step of `thread` whose description starts with `what`.
bool has_step(const Result& r, const char* thread, const char* what) {
    const std::string head = fmt("%-4s %s", thread, what);
    return std::any_of(r.trace.begin(), r.trace.end(),
                       [&](const std::string& l) { return l.size() > 7 && l.compare(7, head.size(), head) == 0; });
}

struct Case {
    Spec spec;
    std::size_t min_states;  // a floor well below the count the search finds: it explored something
};

void check_holds(const std::vector<Case>& cases, std::size_t limit = state_limit()) {
    for (const Case& c : cases) {
        const Result r = run(c.spec, limit);
        INFO(r.report(c.spec.name));
        INFO(r.trace_text());
        CHECK(r.complete);
        CHECK(r.states >= c.min_states);
        CHECK(r.quiescent > 0);  // the search reached the end of the work
    }
}

}  // namespace ecm
}  // namespace


TEST_CASE("event count model: the explorer counts states an independent count predicts", "[model]") {
    using namespace ecm;
    // One worker, no job: one path of 8 states (initial; fetch_add; load epoch; re-check; load
    // state_; load epoch; futex_wait; blocked), the last quiescent.
    const Result one = run(workers_spec("1 worker, no job", {}, 1));
    CHECK(one.complete);
    CHECK(one.states == 8);
    CHECK(one.quiescent == 1);
    // k workers, no job: the shared words are functions of the positions, so the states are the
    // k-tuples of positions, 8^k; with symmetry, the multisets, C(8 + k - 1, k).
    for (const auto& [k, tuples, multisets] : {std::tuple{2, 64u, 36u}, std::tuple{3, 512u, 120u}}) {
        Spec s = workers_spec("k workers, no job", {}, k);
        const Result sym = run(s);
        s.symmetry = false;
        const Result all = run(s);
        CHECK(sym.complete);
        CHECK(all.complete);
        CHECK(sym.states == multisets);
        CHECK(all.states == tuples);
        CHECK(sym.quiescent == 1);
    }
}

TEST_CASE("event count model: the current protocol loses no wake-up", "[model]") {
    using namespace ecm;
    std::vector<Case> cases;
    cases.push_back(
        {workers_spec("notify_one: 1 submitter x2 jobs, 2 workers", {submitter("N", jobs(2, Notify::one))}, 2), 5000});
    cases.push_back({workers_spec("notify_one: 2 submitters x1 job, 2 workers",
                                  {submitter("N1", jobs(1, Notify::one)), submitter("N2", jobs(1, Notify::one))}, 2),
                     20000});
    cases.push_back(
        {workers_spec("notify_all: 1 submitter x2 jobs, 2 workers", {submitter("N", jobs(2, Notify::all))}, 2), 2000});
    cases.push_back({workers_spec("notify_one x1 + notify_all x1, 2 workers",
                                  {submitter("N1", jobs(1, Notify::one)), submitter("N2", jobs(1, Notify::all))}, 2),
                     20000});
    cases.push_back(
        {workers_spec("notify_hint x2 from a worker's own deque, then it works; + worker, + notify_one x1",
                      {submitter("P", jobs(2, Notify::hint), true), submitter("N", jobs(1, Notify::one))}, 1),
         10000});
    {
        Spec s = workers_spec("spurious wake-ups: notify_one, 1 submitter x2 jobs, 2 workers",
                              {submitter("N", jobs(2, Notify::one))}, 2);
        s.spurious_wakeups = true;
        cases.push_back({s, 5000});
    }
    {
        Spec s;
        s.name = "WaitCounter: a helping waiter, 2 finishers (C0 = 2)";
        s.counters = {2};
        s.threads = {waiter("X", 0, false), thread(Role::finisher, "F1", 0), thread(Role::finisher, "F2", 0)};
        cases.push_back({s, 50});
    }
    cases.push_back({waiter_and_work_spec(), 20000});  // bug 1's
    cases.push_back({waiter_and_work_spec(2), 100000});
    cases.push_back({waiter_job_spec(), 5000});
    cases.push_back({resume_spec(Notify::all), 2000});  // bug 2's
    cases.push_back({outside_spec(), 1000});
    cases.push_back({slot0_spec(0, false), 1000});
    check_holds(cases);
}

TEST_CASE("event count model: the old protocol (waking_ flag) loses a wake-up", "[model]") {
    using namespace ecm;
    // The smallest case: one worker, one submitter with two jobs. The worker announces itself,
    // the first notify_one() sets waking_ and bumps the epoch, the worker reads the bumped epoch
    // and sleeps without clearing waking_; the second notify_one() finds it set and returns
    // while the worker sleeps with the second job queued (371 states).
    const Result r = run(workers_spec("old protocol: notify_one, 1 submitter x2 jobs, 1 worker",
                                      {submitter("N", jobs(2, Notify::one))}, 1, Protocol::old_waking_flag));
    REQUIRE(r.violation.rfind("lost wake-up", 0) == 0);
    WARN("counterexample the explorer found in the old protocol:\n" << r.trace_text());
    const Result two = run(workers_spec("old protocol: notify_one, 2 submitters x1 job, 2 workers",
                                        {submitter("N1", jobs(1, Notify::one)), submitter("N2", jobs(1, Notify::one))},
                                        2, Protocol::old_waking_flag));
    CHECK(two.violation.rfind("lost wake-up", 0) == 0);
    // Without the throttle (notify_all never skips) the old protocol holds in the same bounds.
    const Result all = run(workers_spec("old protocol: notify_all, 1 submitter x2 jobs, 2 workers",
                                        {submitter("N", jobs(2, Notify::all))}, 2, Protocol::old_waking_flag));
    CHECK(all.complete);
    CHECK(all.states >= 1000);
}

TEST_CASE("event count model: the first signal-counting version loses both wake-ups", "[model]") {
    using namespace ecm;
    // d200b27..34781e5: notify_all counted signals, and a thread that took one never passed it on.
    Spec bug1 = waiter_and_work_spec();
    bug1.mutation = Mutation::first_version;
    const Result r1 = run(bug1);
    CHECK(r1.violation == "lost wake-up: every thread is blocked or finished, 1 job(s) left in jobs");
    CHECK(has_step(r1, "X", "leave: CAS -> {sleepers 1, signals 0} succeeds (takes a signal"));
    CHECK(has_step(r1, "X", "done(): C0 = 0: leaves the wait loop"));
    WARN("bug 1, a helping waiter takes the worker's signal and leaves:\n" << r1.trace_text());
    Spec bug2 = resume_spec(Notify::all);
    bug2.mutation = Mutation::first_version;
    const Result r2 = run(bug2);
    CHECK(r2.violation == "lost wake-up: every thread is blocked or finished, 1 job(s) left in ready");
    CHECK(has_step(r2, "N", "signal: CAS signals += 1 succeeds"));
    CHECK(has_step(r2, "H", "commit_wait: CAS succeeds: takes the pending signal"));
    WARN("bug 2, the slot-0 thread takes notify_all's only signal:\n" << r2.trace_text());
}

TEST_CASE("event count model: broken variants of the current protocol are caught", "[model]") {
    using namespace ecm;
    auto mutant = [](Spec s, Mutation m, const char* name) {
        s.mutation = m;
        s.name = name;
        return s;
    };
    const Spec basic = workers_spec("", {submitter("N", jobs(2, Notify::one))}, 2);
    const Spec all = workers_spec("", {submitter("N", jobs(1, Notify::all))}, 1);
    const std::vector<Spec> caught{
        mutant(waiter_and_work_spec(), Mutation::first_version, "first version, bug 1's configuration"),
        mutant(resume_spec(Notify::all), Mutation::first_version, "first version, bug 2's configuration"),
        mutant(waiter_and_work_spec(2), Mutation::no_forwarding, "a leaver drops the signal it took"),
        mutant(resume_spec(Notify::all), Mutation::notify_all_counts_signals, "notify_all counts signals"),
        resume_spec(Notify::one),
        mutant(waiter_job_spec(), Mutation::commit_ignores_pending_signal,
               "commit_wait() sleeps despite a pending signal"),
        mutant(basic, Mutation::leave_keeps_signal, "leave() keeps the signal"),
        mutant(basic, Mutation::signal_skips_epoch_bump, "signal_one() does not bump epoch_"),
        mutant(all, Mutation::broadcast_skips_epoch_bump, "broadcast() does not bump epoch_"),
        mutant(basic, Mutation::commit_rereads_epoch, "commit_wait() re-reads epoch_"),
        mutant(basic, Mutation::no_recheck_after_prepare, "no re-check after prepare_wait()"),
        mutant(outside_spec(), Mutation::slot0_waits_on_idle, "outside waiters sleep on idle_, drop signals"),
        mutant(slot0_spec(0, false), Mutation::outside_skips_slot_recheck, "wait() re-checks the counter only"),
        mutant(waiter_and_work_spec(), Mutation::waiters_woken_one, "notify_waiters() wakes one"),
    };
    for (const Spec& s : caught) {
        const Result r = run(s);
        INFO(r.report(s.name));
        INFO(r.trace_text());
        CHECK_FALSE(r.complete);
        CHECK_FALSE(r.limit_hit);
        if (verbose()) std::printf("| %-60s | %8zu | %s\n", s.name, r.states, r.violation.c_str());
    }
}

TEST_CASE("event count model: larger configurations", "[.stress][model-large]") {
    using namespace ecm;
    // Unset, ~8M states, 15 s and 0.7 GB: 2 workers with 2x2 jobs (with and without spurious
    // wake-ups), 3 workers, and the pool's slot-0 hand-over with a worker and one submitter.
    // SETTEE_STRESS_SCALE >= 10 adds the five-thread pool configuration (two submitters):
    // 39.7M states, about 2.5 CPU minutes and 5 GB.
    const std::size_t scale = settee::scheduler::test::stress_scale();
    const auto n1 = submitter("N1", jobs(2, Notify::one)), n2 = submitter("N2", jobs(2, Notify::one));
    std::vector<Case> cases;
    cases.push_back({workers_spec("notify_one: 2 submitters x2 jobs, 2 workers", {n1, n2}, 2), 400000});
    Spec spurious = workers_spec("spurious wake-ups: notify_one, 2 submitters x2 jobs, 2 workers", {n1, n2}, 2);
    spurious.spurious_wakeups = true;
    cases.push_back({spurious, 400000});
    cases.push_back({workers_spec("notify_one x2 + notify_all x1, 2 workers",
                                  {n1, submitter("N2", jobs(1, Notify::all))}, 2),
                     80000});
    cases.push_back(
        {workers_spec("notify_one: 1 submitter x3 jobs, 3 workers", {submitter("N", jobs(3, Notify::one))}, 3),
         800000});
    cases.push_back({slot0_spec(1, false), 2000000});
    if (scale >= 10) cases.push_back({slot0_spec(1, true), 20000000});
    check_holds(cases, state_limit(scale >= 10 ? 60'000'000 : 10'000'000));
}
