// tests/scheduler/batch_handover_model_test.cpp — every interleaving of the pool's batch hand-over
// (request/answer between an idle thief and a deque's owner, work_stealing_pool.hpp).
//
// Design note
// -----------
// A small explicit-state explorer for one protocol: a state is every thread's program counter
// and locals plus the shared words; a depth-first search with a visited set enumerates every
// reachable state. Modelled, one step per shared access, transcribed from request_batch() and
// answer_request() in work_stealing_pool.cpp:
//   thief i (tries `attempts` times, each try either a single steal or a request):
//     hint: V.request != 0 -> single steal (one atomic step on the deque) | seen = count_i |
//     CAS V.request 0 -> i+1 (failure: single steal) | spin: count_i != seen -> take; or time
//     out | CAS V.request i+1 -> 0: success -> try over; failure -> wait: count_i != seen ->
//     take (blocks until then) | take: batch_i names k jobs; k > 0 only for an open
//     reservation held for i, which take() ends.
//   owner V (runs `ops` operations, or stops for good at the top of one: a long job, or its
//     thread left slot 0): pop one job or push one, then the hint (in the pool: the poke
//     hook of its next push, or the load in its next scan): V.request != 0 -> from =
//     exchange(V.request, 0) | from != 0: batch_from = reserve_oldest (min(cap, n/2) of its n
//     jobs, none while a reservation is open) | count_from += 1.
// Abstracted: sequential consistency (whether the C++ orderings give the SC outcomes is argued
// in work_stealing_pool.hpp), the deque as a job count with atomic pop/steal/reserve (its own
// tests cover it), the spin's clock as a free choice (a thief may time out whenever its load saw
// no answer). No thread sleeps inside the hand-over, so there is no wake-up to lose here; the
// event-count model covers sleeping.
//
// The properties. In every state: an answer exists only for a thief that is waiting for one
// (count_i - consumed_i is 1 only at the spin, withdraw and wait steps, else 0); an open
// reservation is named by exactly one unread answer. In every terminal state (no thread can
// step): every thief finished (none waits forever for an answer), no reservation is open, and
// the jobs add up (in the deque + popped + stolen + taken in batches == initial + pushed).
// Can it fail: each Mutation below breaks one rule of the protocol and must be caught; the
// state count of the correct protocol has a floor.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>
#include <vector>

namespace {
namespace bhm {

using u8 = std::uint8_t;

enum class Mutation : u8 {
    none,
    withdraw_blind_store,         // the withdrawal stores 0 and leaves, whatever the owner did
    leave_after_failed_withdraw,  // a failed withdrawal leaves without waiting for the answer
    post_blind_store,             // the post stores i+1 over another thief's request
    owner_reads_then_clears,      // the owner loads the word, then stores 0 (not one exchange)
};

constexpr int kMaxThieves = 3;

enum ThiefPc : u8 { t_top, t_hint, t_seen, t_post, t_spin, t_withdraw, t_wait, t_take, t_done };
enum OwnerPc : u8 { o_top, o_hint, o_clear, o_reserve, o_answer, o_done };

struct State {
    // Shared.
    u8 request = 0;          // 0 or thief index + 1
    u8 jobs = 0;             // in V's deque
    u8 open = 0;             // 0, or 1 + the thief an open reservation was answered to
    u8 open_k = 0;           // its size
    u8 bad = 0;              // a take() that did not match the open reservation
    std::array<u8, kMaxThieves> count{}, batch{};  // each thief's answer word and batch size
    // Owner.
    u8 opc = o_top, ops_left = 0, pushes_left = 0, from = 0, popped = 0, pushed = 0;
    // Thieves.
    std::array<u8, kMaxThieves> pc{}, tries_left{}, seen{}, consumed{}, stolen{}, taken{};

    [[nodiscard]] std::vector<u8> key() const {
        std::vector<u8> k{request, jobs, open, open_k, bad, opc, ops_left, pushes_left, from, popped, pushed};
        for (int i = 0; i < kMaxThieves; ++i)
            for (u8 v : {count[i], batch[i], pc[i], tries_left[i], seen[i], consumed[i], stolen[i], taken[i]})
                k.push_back(v);
        return k;
    }
};

struct ModelConfig {
    int thieves = 2;
    u8 jobs = 4;      // initially in V's deque
    u8 ops = 4;       // owner operations
    u8 pushes = 2;    // of which at most this many are pushes
    u8 tries = 2;     // per thief
    u8 cap = 2;       // kBatchMax
    Mutation mutation = Mutation::none;
};

struct Result {
    std::size_t states = 0;
    std::string violation;  // empty: none found
};

class Explorer {
public:
    explicit Explorer(const ModelConfig& c) : c_(c) {}

    Result run() {
        State s;
        s.jobs = c_.jobs;
        s.ops_left = c_.ops;
        s.pushes_left = c_.pushes;
        for (int i = 0; i < c_.thieves; ++i) s.tries_left[i] = c_.tries;
        std::vector<State> stack{s};
        std::set<std::vector<u8>> seen{s.key()};
        while (!stack.empty() && result_.violation.empty()) {
            const State cur = stack.back();
            stack.pop_back();
            ++result_.states;
            check_invariants(cur);
            std::vector<State> next = successors(cur);
            if (next.empty()) check_terminal(cur);
            for (State& n : next)
                if (seen.insert(n.key()).second) stack.push_back(n);
        }
        return result_;
    }

private:
    void fail(const State& s, const std::string& what) {
        if (!result_.violation.empty()) return;
        char buf[256];
        std::snprintf(buf, sizeof buf, "%s (request=%d jobs=%d open=%d owner pc=%d", what.c_str(), s.request,
                      s.jobs, s.open, s.opc);
        result_.violation = buf;
        for (int i = 0; i < c_.thieves; ++i) {
            std::snprintf(buf, sizeof buf, " T%d pc=%d count=%d consumed=%d", i, s.pc[i], s.count[i], s.consumed[i]);
            result_.violation += buf;
        }
        result_.violation += ")";
    }

    void check_invariants(const State& s) {
        if (s.bad != 0) fail(s, "a thief took a batch that is not its open reservation");
        int named = 0, named_by = -1;
        for (int i = 0; i < c_.thieves; ++i) {
            const int pending = s.count[i] - s.consumed[i];
            const bool waiting =
                s.pc[i] == t_spin || s.pc[i] == t_withdraw || s.pc[i] == t_wait || s.pc[i] == t_take;
            if (pending < 0 || pending > 1 || (pending == 1 && !waiting))
                fail(s, "an answer for a thief that is not waiting for one");
            if (s.batch[i] != 0) {  // written by the owner, not yet taken
                ++named;
                named_by = i;
            }
        }
        if (s.open == 0 ? named != 0 : (named != 1 || named_by != s.open - 1))
            fail(s, "an open reservation not named by exactly one untaken answer");
    }

    void check_terminal(const State& s) {
        for (int i = 0; i < c_.thieves; ++i)
            if (s.pc[i] != t_done) fail(s, "a thief waits forever for an answer");
        if (s.open != 0) fail(s, "a reservation is never taken (jobs lost)");
        int out = s.jobs + s.popped;
        for (int i = 0; i < c_.thieves; ++i) out += s.stolen[i] + s.taken[i];
        if (out != c_.jobs + s.pushed) fail(s, "jobs do not add up");
    }

    std::vector<State> successors(const State& s) const {
        std::vector<State> out;
        owner_steps(s, out);
        for (int i = 0; i < c_.thieves; ++i) thief_steps(s, i, out);
        return out;
    }

    void owner_steps(const State& s, std::vector<State>& out) const {
        State n = s;
        switch (s.opc) {
        case o_top:
            if (s.ops_left == 0) {
                n.opc = o_done;
                out.push_back(n);
                return;
            }
            {
                State stop = s;  // a long job, or slot 0 left: never answers again
                stop.opc = o_done;
                out.push_back(stop);
            }
            if (s.jobs > 0) {  // pop (the last-element race is the deque's business)
                n = s;
                --n.jobs;
                ++n.popped;
                --n.ops_left;
                n.opc = o_hint;
                out.push_back(n);
            }
            if (s.pushes_left > 0) {
                n = s;
                ++n.jobs;
                ++n.pushed;
                --n.pushes_left;
                --n.ops_left;
                n.opc = o_hint;
                out.push_back(n);
            }
            return;
        case o_hint:  // relaxed hint load, then the exchange (or its broken split)
            if (s.request == 0) {
                n.opc = o_top;
            } else if (c_.mutation == Mutation::owner_reads_then_clears) {
                n.from = s.request;
                n.opc = o_clear;
            } else {
                n.from = s.request;  // exchange(0)
                n.request = 0;
                n.opc = o_reserve;
            }
            out.push_back(n);
            return;
        case o_clear:
            n.request = 0;
            n.opc = o_reserve;
            out.push_back(n);
            return;
        case o_reserve: {
            const int t = s.from - 1;
            u8 k = 0;
            if (s.open == 0 && s.jobs >= 2) k = static_cast<u8>(std::min<int>(c_.cap, s.jobs / 2));
            n.batch[t] = k;
            if (k != 0) {
                n.jobs = static_cast<u8>(s.jobs - k);
                n.open = s.from;
                n.open_k = k;
            }
            n.opc = o_answer;
            out.push_back(n);
            return;
        }
        case o_answer:
            ++n.count[s.from - 1];
            n.from = 0;
            n.opc = o_top;
            out.push_back(n);
            return;
        default:
            return;
        }
    }

    void end_try(State& n, int i) const {
        --n.tries_left[i];
        n.pc[i] = t_top;
    }

    void thief_steps(const State& s, int i, std::vector<State>& out) const {
        State n = s;
        const u8 me = static_cast<u8>(i + 1);
        auto single_steal = [&](State& m) {
            if (m.jobs > 0) {
                --m.jobs;
                ++m.stolen[i];
            }
            end_try(m, i);
        };
        switch (s.pc[i]) {
        case t_top:
            n.pc[i] = s.tries_left[i] == 0 ? t_done : t_hint;
            out.push_back(n);
            return;
        case t_hint:
            if (s.request != 0) single_steal(n);
            else n.pc[i] = t_seen;
            out.push_back(n);
            return;
        case t_seen:
            n.seen[i] = s.count[i];
            n.pc[i] = t_post;
            out.push_back(n);
            return;
        case t_post:
            if (c_.mutation == Mutation::post_blind_store || s.request == 0) {
                n.request = me;
                n.pc[i] = t_spin;
            } else {
                single_steal(n);
            }
            out.push_back(n);
            return;
        case t_spin:
            n.pc[i] = s.count[i] != s.seen[i] ? t_take : t_withdraw;  // answered, or timed out
            out.push_back(n);
            return;
        case t_withdraw:
            if (c_.mutation == Mutation::withdraw_blind_store) {
                n.request = 0;
                single_steal(n);
            } else if (s.request == me) {
                n.request = 0;
                single_steal(n);
            } else if (c_.mutation == Mutation::leave_after_failed_withdraw) {
                single_steal(n);
            } else {
                n.pc[i] = t_wait;
            }
            out.push_back(n);
            return;
        case t_wait:
            if (s.count[i] == s.seen[i]) return;  // blocked until the answer arrives
            n.pc[i] = t_take;
            out.push_back(n);
            return;
        case t_take:
            n.consumed[i] = s.count[i];
            if (s.batch[i] != 0) {
                if (s.open != me || s.open_k != s.batch[i]) n.bad = 1;  // reported by the invariants
                n.open = 0;
                n.open_k = 0;
                n.taken[i] = static_cast<u8>(s.taken[i] + s.batch[i]);
                n.batch[i] = 0;
            }
            end_try(n, i);
            out.push_back(n);
            return;
        default:
            return;
        }
    }

    const ModelConfig c_;
    Result result_;
};

const char* name(Mutation m) {
    switch (m) {
    case Mutation::none: return "none";
    case Mutation::withdraw_blind_store: return "withdraw_blind_store";
    case Mutation::leave_after_failed_withdraw: return "leave_after_failed_withdraw";
    case Mutation::post_blind_store: return "post_blind_store";
    case Mutation::owner_reads_then_clears: return "owner_reads_then_clears";
    }
    return "?";
}

bool verbose() { return std::getenv("SETTEE_MODEL_VERBOSE") != nullptr; }

}  // namespace bhm
}  // namespace

TEST_CASE("batch hand-over model: no answer is lost, no thief waits forever, jobs add up", "[model]") {
    using namespace bhm;
    for (int thieves : {1, 2, 3}) {
        for (unsigned char cap : {1, 2}) {
            ModelConfig c;
            c.thieves = thieves;
            c.cap = cap;
            c.tries = thieves == 3 ? 1 : 2;
            const Result r = Explorer(c).run();
            INFO("thieves=" << thieves << " cap=" << int(cap) << " states=" << r.states);
            if (verbose()) std::printf("batch model: thieves=%d cap=%d states=%zu\n", thieves, cap, r.states);
            CHECK(r.violation.empty());
            if (!r.violation.empty()) WARN(r.violation);
            CHECK(r.states > 100u * static_cast<unsigned>(thieves));  // the search did branch
        }
    }
}

TEST_CASE("batch hand-over model: each broken variant is caught", "[model]") {
    using namespace bhm;
    for (Mutation m : {Mutation::withdraw_blind_store, Mutation::leave_after_failed_withdraw,
                       Mutation::post_blind_store, Mutation::owner_reads_then_clears}) {
        ModelConfig c;
        c.mutation = m;
        const Result r = Explorer(c).run();
        INFO("mutation " << name(m) << " states=" << r.states);
        if (verbose()) std::printf("batch model: %s -> %s\n", name(m), r.violation.c_str());
        CHECK_FALSE(r.violation.empty());
    }
}
