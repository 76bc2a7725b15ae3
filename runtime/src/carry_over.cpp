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
//     that count keeps those tasks there and chooses only for the others, unless that loads a
//     list more than 10% beyond a fresh plan's heaviest (plans.cpp). This is
//     valid for any edges: a static plan is correct with any task-to-list map, because each
//     list runs in the order of one topological traversal and cross-list edges are counted.
// A later set_cost or costs_from_trace drops the pins with the plans: new costs ask for a new
// partition.
//
// Matching hashes each task's description (name, then per access the buffer name's hash, the
// range, mode and order) and confirms every hash hit by comparing the descriptions. Tasks with
// equal hashes are chained in emission order and consumed from the front; a 64-bit collision
// between two different descriptions can therefore cost an inheritance (the front of the chain
// is the other description: no match), never a wrong one.
//
// Cost, paid only by a compile given a previous graph: hashing the new graph (a name is hashed
// once for a run of equally named tasks; the hashes are kept, so the previous graph's come for
// free when it was itself compiled this way), one open-addressing table over the previous
// graph's hashes (three arrays, no per-entry allocation) and one comparison per hit. Re-emit
// and compile of 10^2-10^4-task streams of 9-task objects (2 accesses per task, 5-30 character
// names), best of 15, both in one run on a loaded 2-core machine: 1.3-1.55x the time of
// compile() alone, 30-60 ns per task more (a first version, with std::unordered_map and every
// hash computed afresh, was 2.5-3x).
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>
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

/// Eight bytes at a time: names are 10-60 characters, and this runs once per distinct name.
std::uint64_t hash_bytes(std::string_view s) noexcept {
    std::uint64_t h = s.size();
    std::size_t i = 0;
    for (; i + 8 <= s.size(); i += 8) {
        std::uint64_t w = 0;
        std::memcpy(&w, s.data() + i, 8);
        h = mix(h, w);
    }
    std::uint64_t w = 0;
    if (i < s.size()) std::memcpy(&w, s.data() + i, s.size() - i);
    return mix(h, w);
}

[[nodiscard]] std::span<const AccessRecord> accesses_of(const CompiledData& g, std::uint32_t t) noexcept {
    if (g.access_off.empty()) return {};
    return {g.accesses.data() + g.access_off[t], g.accesses.data() + g.access_off[t + 1]};
}

[[nodiscard]] std::string_view buffer_name(const CompiledData& g, const AccessRecord& a) noexcept {
    return g.table->buffers[a.handle.buffer().value].name;
}

/// The hash of every task's description.
std::vector<std::uint64_t> description_hashes(const CompiledData& d) {
    std::vector<std::uint64_t> buffer_hash;
    if (d.table != nullptr) {
        buffer_hash.reserve(d.table->buffers.size());
        for (const BufferInfo& b : d.table->buffers) buffer_hash.push_back(hash_bytes(b.name));
    }
    const std::uint32_t n = d.size();
    std::vector<std::uint64_t> out(n);
    std::uint64_t name_hash = 0;
    for (std::uint32_t t = 0; t < n; ++t) {
        // Consecutive equally named tasks share one name slice (task_table.hpp).
        const NameRef r = d.tasks.name_refs[t];
        if (t == 0 || r.offset != d.tasks.name_refs[t - 1].offset || r.length != d.tasks.name_refs[t - 1].length)
            name_hash = hash_bytes(d.tasks.name(t));
        std::uint64_t h = name_hash;
        for (const AccessRecord& a : accesses_of(d, t)) {
            const auto mode = static_cast<std::uint64_t>(a.access) << 8 | static_cast<std::uint64_t>(a.order);
            h = mix(h, buffer_hash[a.handle.buffer().value] + mode);
            h = mix(h, a.handle.begin() * 0x9e3779b97f4a7c15ull + a.handle.end());
        }
        out[t] = h;
    }
    return out;
}

/// The same name and the same accesses (buffers compared by name).
bool same_task(const CompiledData& a, std::uint32_t ta, const CompiledData& b, std::uint32_t tb) {
    if (a.tasks.name(ta) != b.tasks.name(tb)) return false;
    const std::span<const AccessRecord> x = accesses_of(a, ta), y = accesses_of(b, tb);
    if (x.size() != y.size()) return false;
    for (std::size_t k = 0; k < x.size(); ++k) {
        if (x[k].access != y[k].access || x[k].order != y[k].order || x[k].handle.begin() != y[k].handle.begin() ||
            x[k].handle.end() != y[k].handle.end() || buffer_name(a, x[k]) != buffer_name(b, y[k]))
            return false;
    }
    return true;
}

}  // namespace

void CompiledData::inherit_from(const CompiledData& previous) {
    const std::uint32_t n = size();
    const std::uint32_t m = previous.size();
    if (n == 0) return;
    description_hash = description_hashes(*this);  // kept: the previous graph of the next recompile
    if (m == 0) return;
    std::vector<std::uint64_t> computed;
    if (previous.description_hash.size() != m) computed = description_hashes(previous);
    const std::vector<std::uint64_t>& before = computed.empty() ? previous.description_hash : computed;

    // The previous tasks by hash, in an open-addressing table (linear probing, at most half
    // full): per slot the first task with that hash (`key`, kNone: empty) and the first not yet
    // matched (`cursor`); per task the next one with its hash, in emission order.
    std::size_t capacity = 2;
    while (capacity < 2 * static_cast<std::size_t>(m)) capacity <<= 1;
    const std::size_t mask = capacity - 1;
    std::vector<std::uint32_t> key(capacity, kNone), cursor(capacity, kNone), tail(capacity, kNone);
    std::vector<std::uint32_t> next(m, kNone);
    auto slot_of = [&](std::uint64_t h) {
        std::size_t s = static_cast<std::size_t>(h ^ h >> 32) & mask;
        while (key[s] != kNone && before[key[s]] != h) s = (s + 1) & mask;
        return s;
    };
    for (std::uint32_t t = 0; t < m; ++t) {
        const std::size_t s = slot_of(before[t]);
        if (key[s] == kNone) {
            key[s] = cursor[s] = t;
        } else {
            next[tail[s]] = t;
        }
        tail[s] = t;
    }
    std::vector<std::uint32_t> match(n, kNone);  // previous task of each task
    for (std::uint32_t t = 0; t < n; ++t) {
        const std::size_t s = slot_of(description_hash[t]);
        const std::uint32_t p = cursor[s];
        if (key[s] == kNone || p == kNone) continue;
        if (!same_task(*this, t, previous, p)) continue;  // a hash collision: no inheritance
        match[t] = p;
        cursor[s] = next[p];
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
