// runtime/src/carry_over.cpp — what a recompile keeps from the graph it replaces
// (Graph::compile(CompiledGraph&& previous)).
//
// The problem. A simulation re-emits its whole step when its structure changes (a contact
// appears): most tasks are the same as before, but everything a CompiledGraph learnt about them
// (measured costs, the worker each last ran on, the static partition) is indexed by task id,
// and task ids are emission positions, which shift as soon as one task is added or removed
// before them. So tasks must be recognised by what they are, not by where they were emitted.
//
// Identity: name plus accesses. The name alone is ambiguous (the sixteen blocks of a force
// field share it); the accesses are what a task does: which data it touches and how, which is
// what its cost and its cache affinity depend on. Two tasks are the same when they have the
// same name and the same accesses in the same order: the same buffers, told apart by their
// names (buffer ids are declaration positions and shift like task ids), the same ranges, modes
// and accumulate orders. Explicit edges are not compared: they say where a task fits, not what
// it does, and nothing inherited depends on them (below). Several tasks can share one
// description (the blocks of one vector update on equally named buffers of different objects):
// the k-th such task of the new graph inherits from the k-th of the previous one, so a stream
// that only adds or removes tasks elsewhere matches every unchanged task to itself.
//
// A task that changed (renamed, or an access on another buffer, range, mode or order: a block
// that moved, an object that grew) is a new task: it keeps the estimate given at emit (or 1),
// has no last worker, and the next static plan places it like any task of a fresh compile.
// The previous task it replaces is simply not matched; what it learnt is dropped.
//
// What a matched task inherits:
//   - its cost, when that cost was learnt (CompiledGraph::set_cost, costs_from_trace, or
//     inherited in turn); an estimate given at emit is not carried, the new emit's stands;
//   - the worker of its last recorded run (ran_on: the affinity strategy's history);
//   - for every worker count the previous graph built a static partition for (or had inherited
//     lists for and not built yet), the list it was on (StaticPins). The next static plan for
//     that count keeps those tasks there and chooses only for the others (plans.cpp). This is
//     valid for any edges: a static plan is correct with any task-to-list map, because each
//     list runs in the order of one topological traversal and cross-list edges are counted.
// A later set_cost or costs_from_trace drops the pins with the plans: new costs ask for a new
// partition.
//
// Matching hashes each task's description (name, then per access the buffer name's hash, the
// range, mode and order) and confirms every hash hit by comparing the descriptions. Tasks with
// equal hashes are chained in emission order and consumed from the front; a 64-bit collision
// between two different descriptions can therefore cost an inheritance (the front of the chain
// is the other description: no match), never a wrong one. Cost: one pass over both graphs'
// names and accesses plus a hash table of the previous graph's tasks, paid only by a compile
// that is given a previous graph.
#include <cstdint>
#include <span>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "compiled_data.hpp"

namespace settee::runtime::detail {

namespace {

std::uint64_t mix(std::uint64_t h, std::uint64_t v) noexcept {
    // splitmix64 finaliser over h ^ v: every input bit reaches every output bit.
    std::uint64_t z = (h ^ v) + 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

std::uint64_t hash_bytes(std::string_view s) noexcept {
    std::uint64_t h = 1469598103934665603ull;  // FNV-1a
    for (const char ch : s) h = (h ^ static_cast<unsigned char>(ch)) * 1099511628211ull;
    return h;
}

/// A graph seen for matching: its buffer names' hashes and one hash per task.
struct Described {
    const CompiledData& g;
    std::vector<std::uint64_t> buffer_hash;
    std::vector<std::uint64_t> task_hash;

    explicit Described(const CompiledData& d) : g(d) {
        if (d.table != nullptr) {
            buffer_hash.reserve(d.table->buffers.size());
            for (const BufferInfo& b : d.table->buffers) buffer_hash.push_back(hash_bytes(b.name));
        }
        const std::uint32_t n = d.size();
        task_hash.resize(n);
        for (std::uint32_t t = 0; t < n; ++t) {
            std::uint64_t h = hash_bytes(d.tasks.name(t));
            for (const AccessRecord& a : accesses(t)) {
                h = mix(h, buffer_hash[a.handle.buffer().value]);
                h = mix(h, a.handle.begin());
                h = mix(h, a.handle.end());
                h = mix(h, static_cast<std::uint64_t>(a.access) << 8 | static_cast<std::uint64_t>(a.order));
            }
            task_hash[t] = h;
        }
    }

    [[nodiscard]] std::span<const AccessRecord> accesses(std::uint32_t t) const noexcept {
        if (g.access_off.empty()) return {};
        return {g.accesses.data() + g.access_off[t], g.accesses.data() + g.access_off[t + 1]};
    }
    [[nodiscard]] std::string_view buffer_name(const AccessRecord& a) const noexcept {
        return g.table->buffers[a.handle.buffer().value].name;
    }
};

/// The same name and the same accesses (buffers compared by name).
bool same_task(const Described& a, std::uint32_t ta, const Described& b, std::uint32_t tb) {
    if (a.g.tasks.name(ta) != b.g.tasks.name(tb)) return false;
    const std::span<const AccessRecord> x = a.accesses(ta), y = b.accesses(tb);
    if (x.size() != y.size()) return false;
    for (std::size_t k = 0; k < x.size(); ++k) {
        if (x[k].access != y[k].access || x[k].order != y[k].order || x[k].handle.begin() != y[k].handle.begin() ||
            x[k].handle.end() != y[k].handle.end() || a.buffer_name(x[k]) != b.buffer_name(y[k]))
            return false;
    }
    return true;
}

}  // namespace

void CompiledData::inherit_from(const CompiledData& previous) {
    const std::uint32_t n = size();
    const std::uint32_t m = previous.size();
    if (n == 0 || m == 0) return;
    const Described now(*this), before(previous);

    // Previous tasks by hash: the first not yet matched of each hash, and per task the next
    // with its hash in emission order.
    std::unordered_map<std::uint64_t, std::uint32_t> head;
    head.reserve(m);
    std::vector<std::uint32_t> next(m, kNone);
    {
        std::unordered_map<std::uint64_t, std::uint32_t> tail;
        tail.reserve(m);
        for (std::uint32_t t = 0; t < m; ++t) {
            auto [it, fresh] = tail.try_emplace(before.task_hash[t], t);
            if (fresh) {
                head.emplace(before.task_hash[t], t);
            } else {
                next[it->second] = t;
                it->second = t;
            }
        }
    }
    std::vector<std::uint32_t> match(n, kNone);  // previous task of each task
    for (std::uint32_t t = 0; t < n; ++t) {
        const auto it = head.find(now.task_hash[t]);
        if (it == head.end() || it->second == kNone) continue;
        const std::uint32_t p = it->second;
        if (!same_task(now, t, before, p)) continue;  // a hash collision: no inheritance
        match[t] = p;
        it->second = next[p];
    }

    if (!previous.cost_learnt.empty()) {
        for (std::uint32_t t = 0; t < n; ++t)
            if (match[t] != kNone && previous.cost_learnt[match[t]] != 0) learn_cost(t, previous.cost[match[t]]);
    }
    if (!previous.ran_on.empty()) {
        ran_on.assign(n, -1);
        for (std::uint32_t t = 0; t < n; ++t)
            if (match[t] != kNone) ran_on[t] = previous.ran_on[match[t]];
    }
    // Worker lists: of the plans the previous graph built, then of those it inherited but never
    // built (a graph recompiled several times between static runs keeps them).
    auto inherit_lists = [&](unsigned workers, const std::vector<std::uint32_t>& owner) {
        for (const StaticPins& s : static_pins)
            if (s.workers == workers) return;
        StaticPins s;
        s.workers = workers;
        s.owner.assign(n, kNone);
        bool any = false;
        for (std::uint32_t t = 0; t < n; ++t)
            if (match[t] != kNone && owner[match[t]] != kNone) {
                s.owner[t] = owner[match[t]];
                any = true;
            }
        if (any) static_pins.push_back(std::move(s));
    };
    for (const auto& sp : previous.statics) inherit_lists(sp->workers, sp->owner);
    for (const StaticPins& s : previous.static_pins) inherit_lists(s.workers, s.owner);
}

}  // namespace settee::runtime::detail
