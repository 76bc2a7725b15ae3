// runtime/src/graph.cpp — the builder, and compile(): inference, CSR, topological order,
// reduction, paths and the fine plan.
//
// Compile pipeline (all passes linear in tasks + annotations + edges, except the reduction,
// which looks through at most 64 predecessors per predecessor):
//   1. order the accesses by task (a stable sort, only if they were annotated out of order),
//      run DependencyInference over them -> inferred edges grouped by successor; the same pass
//      fills the compiled access table (the annotations are streamed through memory once).
//      Per-buffer access counts, kept while annotating, size the inference's lookup tables
//   2. counting sort of inferred + explicit edges by successor -> predecessor CSR; explicit
//      edges may repeat, so they are deduplicated with a stamp per predecessor
//   3. topological order: emission order when every edge points forward (inferred edges
//      always do), else Kahn; a leftover cycle is walked backwards and reported by name
//   4. one hop of transitive reduction (CompileOptions::reduce_edges)
//   5. successor CSR, levels and span, exclusion classes, the fine plan
// Cost: the passes are cheap; on the development VMs about half of a large build is the kernel
// faulting in fresh pages for the arrays, so the arrays are few and temporaries are reused.
#include "settee/runtime/graph.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

#include "compiled_data.hpp"
#include "dependency_inference.hpp"
#include "graph_data.hpp"
#include "settee/runtime/cycle_error.hpp"

namespace settee::runtime {

using detail::kNone;

// ---- TaskBuilder -----------------------------------------------------------------------------

namespace {

std::string buffer_label(const detail::BufferTable* table, std::uint32_t b) {
    if (table != nullptr && b < table->buffers.size()) return "'" + table->buffers[b].name + "'";
    return "#" + std::to_string(b);
}

/// Why `h` is not a handle of `g`'s current table (the caller checked that it is not).
[[noreturn]] void throw_bad_handle(const detail::GraphData& g, const DataHandle& h, const char* where) {
    const detail::BufferTable& table = *g.table;
    const std::string in = "graph '" + g.name + "'";
    const std::uint32_t b = h.buffer().value;
    std::string msg = std::string(where) + ": ";
    if (!h.valid()) {
        msg += "invalid (default-constructed) handle in " + in;
    } else if (h.table_tag() == table.tag()) {
        msg += "handle of no buffer of " + in + " (buffer #" + std::to_string(b) + ")";
    } else if (h.table_tag() == 0) {
        msg += "handle of no graph (buffer #" + std::to_string(b) + ", made by the DataHandle constructor) used in " + in;
    } else {
        // Distance from the seed: the generation that made the handle, if it came from this root.
        const std::uint32_t gen = h.table_tag() - table.seed;
        if (gen >= 1 && gen < table.generation) {
            const detail::BufferTable* prev = table.previous.get();
            msg += "handle of buffer " + buffer_label(prev != nullptr && prev->generation == gen ? prev : nullptr, b) +
                   " kept across compile() of " + in + " (it is from compile " + std::to_string(gen) +
                   ", the graph is at " + std::to_string(table.generation) +
                   "); compile() hands the buffers over, declare them again";
        } else if (gen > table.generation && gen - table.generation < (1u << 16)) {
            msg += "handle of buffer #" + std::to_string(b) + " from a later compile of the root of " + in +
                   ", a sub-graph made before that compile";
        } else {
            msg += "handle of buffer #" + std::to_string(b) + " of another graph used in " + in;
            if (b < table.buffers.size()) msg += " (whose buffer #" + std::to_string(b) + " is " + buffer_label(&table, b) + ")";
        }
    }
    throw std::invalid_argument(msg);
}

}  // namespace

TaskBuilder& TaskBuilder::access(const DataHandle& h, Access a, AccumulateOrder order) {
    detail::GraphData& g = *graph_->d_;
    detail::BufferUse* use;
    if (g.owns_table) [[likely]] {
        // One compare for the tag (graph and generation), one for the id (an invalid handle's
        // is out of range); the table is looked at only for a buffer this graph has not used yet.
        if (h.table_tag() != g.tag || h.buffer().value >= g.uses.size()) [[unlikely]] {
            const detail::BufferTable& table = *g.table;
            if (h.table_tag() != g.tag || h.buffer().value >= table.buffers.size())
                throw_bad_handle(g, h, "TaskBuilder::access");
            // A buffer declared by a sub-graph of the table.
            for (std::size_t b = g.uses.size(); b < table.buffers.size(); ++b) g.uses.push_back({table.buffers[b].size});
        }
        use = &g.uses[h.buffer().value];
    } else {
        const detail::BufferTable& table = *g.table;
        if (h.table_tag() != g.tag || h.buffer().value >= table.buffers.size()) [[unlikely]]
            throw_bad_handle(g, h, "TaskBuilder::access");
        use = &g.sparse_use(h.buffer().value, table.buffers[h.buffer().value].size);
    }
    detail::BufferUse& u = *use;
    if (h.end() > u.size) [[unlikely]]
        throw std::out_of_range("TaskBuilder::access: range beyond the end of buffer '" +
                                g.table->buffers[h.buffer().value].name + "' of graph '" + g.name + "'");
    ++u.accesses;
    u.elements_only &= h.end() - h.begin() == 1;
    if (!g.accesses.empty() && g.accesses.back().task > id_.value) g.accesses_sorted = false;
    g.accesses.push_back({id_.value, h.buffer().value, h.begin(), h.end(), a, order});
    return *this;
}

TaskBuilder& TaskBuilder::precede(TaskId later) {
    graph_->precede(id_, later);
    return *this;
}

TaskBuilder& TaskBuilder::succeed(TaskId earlier) {
    graph_->precede(earlier, id_);
    return *this;
}

TaskBuilder& TaskBuilder::cluster(std::uint64_t key) {
    detail::TaskTable& t = graph_->tasks_;
    if (t.cluster.empty()) {
        t.cluster.assign(t.size(), 0);
        t.has_cluster.assign(t.size(), 0);
    }
    t.cluster[id_.value] = key;
    t.has_cluster[id_.value] = 1;
    return *this;
}

TaskBuilder& TaskBuilder::category(std::string_view category) {
    detail::TaskTable& t = graph_->tasks_;
    std::size_t index = 0;
    while (index < t.categories.size() && t.categories[index] != category) ++index;
    if (index == t.categories.size()) {
        if (index > std::numeric_limits<std::uint16_t>::max())
            throw std::length_error("TaskBuilder::category: too many distinct categories");
        t.categories.emplace_back(category);
    }
    if (t.category.empty()) {
        if (index == 0) return *this;
        t.category.assign(t.size(), 0);
    }
    t.category[id_.value] = static_cast<std::uint16_t>(index);
    return *this;
}

TaskBuilder& TaskBuilder::cost(double estimate) {
    if (!(estimate >= 0)) throw std::invalid_argument("TaskBuilder::cost: negative or NaN cost");
    detail::TaskTable& t = graph_->tasks_;
    if (t.cost.empty()) t.cost.assign(t.size(), 1.0);
    t.cost[id_.value] = estimate;
    return *this;
}

// ---- Graph -----------------------------------------------------------------------------------

std::uint32_t detail::make_table_seed(const void* address) noexcept {
    // splitmix64 of the address and the clock: see graph_data.hpp for what this buys.
    std::uint64_t z = reinterpret_cast<std::uintptr_t>(address) ^
                      static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
    z += 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    auto seed = static_cast<std::uint32_t>(z ^ (z >> 32));
    if (seed + 1 == 0) seed = 1;  // generation 1 never has tag 0, the tag of no graph
    return seed;
}

Graph::Graph(std::string_view name) : d_(std::make_unique<detail::GraphData>()) {
    d_->name = name;
    d_->table = std::make_shared<detail::BufferTable>();
    d_->table->seed = detail::make_table_seed(d_.get());
    d_->tag = d_->table->tag();
}
Graph::~Graph() = default;
Graph::Graph(Graph&&) noexcept = default;
Graph& Graph::operator=(Graph&&) noexcept = default;

DataHandle Graph::buffer(std::string_view name, std::uint64_t size) {
    if (size == 0) throw std::invalid_argument("Graph::buffer: empty buffer '" + std::string(name) + "'");
    detail::BufferTable& table = *d_->table;
    if (table.buffers.size() >= std::numeric_limits<std::uint32_t>::max() - 1)
        throw std::length_error("Graph::buffer: too many buffers");
    const BufferId id{static_cast<std::uint32_t>(table.buffers.size())};
    table.buffers.push_back({std::string(name), size});
    if (!d_->owns_table)
        d_->sparse_use(id.value, size);
    else if (d_->uses.size() == id.value)
        d_->uses.push_back({size});
    return DataHandle(id, table.tag(), 0, size);
}

Graph Graph::subgraph(std::string_view name) const {
    Graph sub(name);
    sub.d_->table = d_->table;
    sub.d_->tag = d_->tag;
    sub.d_->owns_table = false;
    return sub;
}

DataHandle Graph::typed_buffer(std::string_view name, std::uint64_t size, const std::type_info& type) {
    if (size == DataHandle::kUnbounded)
        throw std::invalid_argument("Graph::buffer<T>: typed buffer '" + std::string(name) + "' needs a size");
    const DataHandle h = buffer(name, size);
    d_->table->buffers.back().type = &type;
    return h;
}

TaskBuilder Graph::task(TaskId id) {
    if (id.value >= tasks_.size()) throw std::out_of_range("Graph::task: no such task");
    return TaskBuilder(*this, id);
}

void Graph::precede(TaskId before, TaskId after) {
    const std::size_t n = tasks_.size();
    if (before.value >= n || after.value >= n) throw std::out_of_range("Graph::precede: no such task");
    d_->explicit_edges.emplace_back(before.value, after.value);
}

std::size_t Graph::task_count() const noexcept { return tasks_.size(); }
std::string_view Graph::name() const noexcept { return d_->name; }

void Graph::reserve(std::size_t tasks, std::size_t accesses, std::size_t edges) {
    detail::TaskTable& t = tasks_;
    t.fns.reserve(tasks);
    t.name_refs.reserve(tasks);
    t.names.reserve(tasks * 8);
    d_->accesses.reserve(accesses);
    d_->explicit_edges.reserve(edges);
}

namespace {

using EdgeList = std::vector<std::pair<std::uint32_t, std::uint32_t>>;

/// Turns counts in off[k + 1] into CSR starts (off[k] = first slot of k).
void prefix_sum(std::vector<std::uint32_t>& off) {
    for (std::size_t i = 1; i < off.size(); ++i) off[i] += off[i - 1];
}

/// After a scatter that advanced off[k] to the end of k, shifts the starts back into place.
void unshift(std::vector<std::uint32_t>& off) {
    for (std::size_t i = off.size() - 1; i > 0; --i) off[i] = off[i - 1];
    off[0] = 0;
}

/// Sorts one short list in place (insertion sort; lists are a few entries long).
void sort_small(std::uint32_t* b, std::uint32_t* e) {
    if (e - b > 32) {
        std::sort(b, e);
        return;
    }
    for (std::uint32_t* i = b + 1; i < e; ++i) {
        const std::uint32_t v = *i;
        std::uint32_t* j = i;
        for (; j > b && *(j - 1) > v; --j) *j = *(j - 1);
        *j = v;
    }
}

/// Finds a cycle among the tasks Kahn's algorithm could not order and throws CycleError.
[[noreturn]] void throw_cycle(const detail::GraphData& g, const detail::TaskTable& tasks,
                              const std::vector<std::uint32_t>& pred_off,
                              const std::vector<std::uint32_t>& pred, const std::vector<std::uint32_t>& indeg) {
    const auto n = static_cast<std::uint32_t>(tasks.size());
    std::uint32_t v = 0;
    while (indeg[v] == 0) ++v;  // some task is left: it has an unordered predecessor
    // Walk to an unordered predecessor until a task repeats: the walk then went round a cycle.
    std::vector<std::uint32_t> seen_at(n, kNone);
    std::vector<std::uint32_t> walk;
    while (seen_at[v] == kNone) {
        seen_at[v] = static_cast<std::uint32_t>(walk.size());
        walk.push_back(v);
        std::uint32_t next = kNone;
        for (std::uint32_t k = pred_off[v]; k < pred_off[v + 1]; ++k)
            if (indeg[pred[k]] != 0) {
                next = pred[k];
                break;
            }
        v = next;
    }
    std::vector<std::uint32_t> cycle(walk.begin() + seen_at[v], walk.end());
    std::reverse(cycle.begin(), cycle.end());  // predecessor walk -> edge order
    std::vector<TaskId> ids;
    std::vector<std::string> names;
    std::string msg = "task graph '" + g.name + "' has a cycle: ";
    for (const std::uint32_t t : cycle) {
        ids.push_back(TaskId{t});
        names.emplace_back(tasks.name(t));
        msg += names.back() + " -> ";
    }
    msg += names.front();
    throw CycleError(msg, std::move(ids), std::move(names));
}

// ---- sub-graph summaries ------------------------------------------------------------------

/// What an access does to a range, as separate effects: a summary covers an access when it
/// has every effect of it. read_write = read + write.
enum Effect : std::uint8_t { kRead = 1, kWrite = 2, kAccumulate = 4 };

std::uint8_t effects_of(Access a) noexcept {
    switch (a) {
        case Access::read: return kRead;
        case Access::write: return kWrite;
        case Access::read_write: return kRead | kWrite;
        case Access::accumulate: return kAccumulate;
    }
    return 0;
}

/// Effects a summary access covers: read_write also covers an accumulate (it orders against
/// everything an accumulate orders against, and more).
std::uint8_t covers_of(Access a) noexcept { return a == Access::read_write ? kRead | kWrite | kAccumulate : effects_of(a); }

struct SummaryPiece {
    std::uint32_t buffer;
    std::uint64_t begin, end;
    Access access;
    AccumulateOrder order;
};

/// The union of `body`'s accesses: per buffer, the elementary ranges between access bounds,
/// each with the access its effects add up to, adjacent equal ones merged.
std::vector<SummaryPiece> union_of(const std::vector<AccessRecord>& body) {
    struct Event {
        std::uint32_t buffer;
        std::uint64_t pos;
        std::int32_t delta;
        std::uint8_t kind;  ///< 0 read, 1 write, 2 deterministic accumulate, 3 relaxed accumulate
    };
    std::vector<Event> events;
    events.reserve(body.size() * 4);
    for (const AccessRecord& a : body) {
        const std::uint32_t b = a.handle.buffer().value;
        auto add = [&](std::uint8_t kind) {
            events.push_back({b, a.handle.begin(), +1, kind});
            events.push_back({b, a.handle.end(), -1, kind});
        };
        const std::uint8_t e = effects_of(a.access);
        if (e & kRead) add(0);
        if (e & kWrite) add(1);
        if (e & kAccumulate) add(a.order == AccumulateOrder::deterministic ? 2 : 3);
    }
    std::sort(events.begin(), events.end(),
              [](const Event& x, const Event& y) { return x.buffer != y.buffer ? x.buffer < y.buffer : x.pos < y.pos; });
    std::vector<SummaryPiece> out;
    std::int32_t count[4] = {0, 0, 0, 0};
    for (std::size_t i = 0; i < events.size();) {
        const std::uint32_t b = events[i].buffer;
        const std::uint64_t pos = events[i].pos;
        for (; i < events.size() && events[i].buffer == b && events[i].pos == pos; ++i)
            count[events[i].kind] += events[i].delta;
        if (i == events.size() || events[i].buffer != b) continue;  // past the buffer's last range
        const bool r = count[0] > 0, w = count[1] > 0, ad = count[2] > 0, ar = count[3] > 0;
        if (!r && !w && !ad && !ar) continue;  // a gap
        SummaryPiece p{b, pos, events[i].pos, Access::read, AccumulateOrder::deterministic};
        if ((ad || ar) && !r && !w) {
            p.access = Access::accumulate;
            p.order = ad ? AccumulateOrder::deterministic : AccumulateOrder::relaxed;
        } else if ((r && w) || ad || ar) {
            p.access = Access::read_write;
        } else {
            p.access = r ? Access::read : Access::write;
        }
        if (!out.empty() && out.back().buffer == p.buffer && out.back().end == p.begin &&
            out.back().access == p.access && out.back().order == p.order)
            out.back().end = p.end;
        else
            out.push_back(p);
    }
    return out;
}

/// Throws unless every access of each checked body is covered by its task's accesses.
void check_summaries(const detail::GraphData& g, const detail::TaskTable& tasks) {
    for (const detail::CheckedBody& cb : g.checked_bodies) {
        const auto& body = *static_cast<const detail::CompiledData*>(cb.body);
        auto [first, last] = std::equal_range(
            g.accesses.begin(), g.accesses.end(), detail::BuildAccess{cb.task},
            [](const detail::BuildAccess& x, const detail::BuildAccess& y) { return x.task < y.task; });
        std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges;
        for (std::uint32_t bt = 0; bt < body.size(); ++bt) {
            for (std::uint32_t k = body.access_off.empty() ? 0 : body.access_off[bt];
                 !body.access_off.empty() && k < body.access_off[bt + 1]; ++k) {
                const AccessRecord& a = body.accesses[k];
                const std::uint32_t b = a.handle.buffer().value;
                for (const std::uint8_t effect : {kRead, kWrite, kAccumulate}) {
                    if ((effects_of(a.access) & effect) == 0) continue;
                    ranges.clear();
                    for (auto it = first; it != last; ++it)
                        if (it->buffer == b && (covers_of(it->access) & effect) != 0) ranges.emplace_back(it->begin, it->end);
                    std::sort(ranges.begin(), ranges.end());
                    std::uint64_t covered = a.handle.begin();
                    for (const auto& r : ranges) {
                        if (r.first > covered) break;
                        covered = std::max(covered, r.second);
                        if (covered >= a.handle.end()) break;
                    }
                    if (covered >= a.handle.end()) continue;
                    const detail::BufferInfo& info = g.table->buffers[b];
                    const char* what = effect == kRead ? "reads" : effect == kWrite ? "writes" : "accumulates into";
                    const char* need = effect == kRead ? "read or read_write" : effect == kWrite ? "write or read_write"
                                                                                            : "accumulate or read_write";
                    std::string range;
                    if (a.handle.begin() != 0 || a.handle.end() != info.size)
                        range = " [" + std::to_string(a.handle.begin()) + ", " + std::to_string(a.handle.end()) + ")";
                    throw std::invalid_argument(
                        "Graph::compile: the accesses of task '" + std::string(tasks.name(cb.task)) + "' of graph '" +
                        g.name + "' do not cover its body '" + body.name + "': task '" +
                        std::string(body.tasks.name(bt)) + "' " + what + " buffer '" + info.name + "'" + range +
                        " (from element " + std::to_string(covered) + " on, no " + need + " of the task covers it)");
                }
            }
        }
    }
}

}  // namespace

TaskBuilder Graph::emit(std::string_view name, Graph&& sub) {
    CompiledGraph compiled = compile_body(name, std::move(sub));
    const detail::CompiledData* data = body_data(compiled);
    TaskBuilder t = emit(name, [g = std::move(compiled)](TaskContext& ctx) mutable { ctx.run(g); }).category("graph");
    mark_container(t);
    derive_accesses(t, data);
    return t;
}

void Graph::mark_container(TaskBuilder t) { d_->containers.push_back(t.id().value); }

CompiledGraph Graph::compile_body(std::string_view task, Graph&& body) {
    if (body.d_ == nullptr || body.d_->table != d_->table)
        throw std::invalid_argument("Graph: the body of task '" + std::string(task) + "' of graph '" + d_->name +
                                    "' does not share its buffers; make it with Graph::subgraph()");
    if (body.d_.get() == d_.get()) throw std::invalid_argument("Graph: task '" + std::string(task) + "' has its own graph as body");
    return body.compile();
}

void Graph::derive_accesses(TaskBuilder t, const detail::CompiledData* body) {
    const std::uint32_t tag = d_->tag;
    for (const SummaryPiece& p : union_of(body->accesses))
        t.access(DataHandle(BufferId{p.buffer}, tag, p.begin, p.end), p.access, p.order);
}

const detail::CompiledData* Graph::checked_body(const CompiledGraph& body, std::string_view task) const {
    const detail::CompiledData* data = body_data(body);
    if (data == nullptr) throw std::invalid_argument("Graph: the body of task '" + std::string(task) + "' is a moved-from graph");
    if (data->accesses.empty()) return nullptr;  // nothing the task's accesses must cover
    if (data->table.get() != d_->table.get())
        throw std::invalid_argument("Graph: the body '" + data->name + "' of task '" + std::string(task) + "' of graph '" +
                                    d_->name +
                                    "' annotates buffers of another graph (or of an earlier compile of this one), so "
                                    "its accesses cannot be checked; build it with Graph::subgraph()");
    return data;
}

void Graph::check_later(TaskBuilder t, const detail::CompiledData* body) {
    if (body != nullptr) d_->checked_bodies.push_back({t.id().value, body});
}

void Graph::note_reference(TaskBuilder t, const CompiledGraph& body) {
    d_->referenced_bodies.push_back({t.id().value, body_data(body)});
}

CompiledGraph Graph::compile(const CompileOptions& options) { return compile_impl(options, nullptr); }

CompiledGraph Graph::compile(CompiledGraph&& previous, const CompileOptions& options) {
    detail::CompiledData* const before = previous.d_.get();
    if (before != nullptr && before->running.load())
        throw std::logic_error("Graph::compile: the previous graph '" + before->name + "' of graph '" + d_->name +
                               "' is running");
    for (const detail::CheckedBody& r : d_->referenced_bodies)
        if (before != nullptr && r.body == before)
            throw std::invalid_argument("Graph::compile: the previous graph '" + before->name + "' of graph '" +
                                        d_->name + "' is run by reference by task '" +
                                        std::string(tasks_.name(r.task)) +
                                        "'; compiling would destroy it (pass another previous graph, or hand "
                                        "the body over with std::move)");
    CompiledGraph out = compile_impl(options, before);
    previous.d_.reset();  // only once the new graph exists: a throwing compile leaves it usable
    return out;
}

CompiledGraph Graph::compile_impl(const CompileOptions& options, const detail::CompiledData* previous) {
    detail::GraphData& g = *d_;
    const auto n = static_cast<std::uint32_t>(tasks_.size());
    auto out = std::make_unique<detail::CompiledData>();
    detail::CompiledData& c = *out;

    // 1. Accesses by task, then inference: edges grouped by successor, unique per successor.
    if (!g.accesses_sorted)
        std::stable_sort(g.accesses.begin(), g.accesses.end(),
                         [](const detail::BuildAccess& a, const detail::BuildAccess& b) { return a.task < b.task; });
    check_summaries(g, tasks_);
    const std::uint32_t tag = g.tag;
    EdgeList inferred;
    std::vector<std::uint32_t> exclusion_rep;
    if (!g.accesses.empty()) {
        const std::vector<detail::BufferInfo>& buffers = g.table->buffers;
        // The inference knows buffers by their index into g.uses: the buffer id in a root graph,
        // a dense index of the buffers it uses in a sub-graph.
        const auto use_count = static_cast<std::uint32_t>(g.uses.size());
        if (g.inference == nullptr)
            g.inference = std::make_unique<detail::DependencyInference>(n, use_count, g.accesses.size());
        else
            g.inference->reset(n, use_count, g.accesses.size());
        detail::DependencyInference& inference = *g.inference;
        std::size_t used = 0;
        for (std::uint32_t k = 0; k < use_count; ++k)
            if (g.uses[k].accesses != 0) {
                ++used;
                inference.plan_buffer(k, buffers[g.buffer_of_use(k)].size, g.uses[k].accesses, g.uses[k].elements_only);
            }
        inference.reserve_trees(used);
        // One pass over the accesses (tens of bytes each, so a pass is a stream through memory):
        // inference, and the compiled access table with its per-task offsets.
        c.access_off.assign(n + 1, 0);
        c.accesses.reserve(g.accesses.size());
        auto pass = [&](auto use_of) {
            std::uint32_t current = kNone;
            for (const detail::BuildAccess& a : g.accesses) {
                if (a.task != current) {
                    current = a.task;
                    inference.begin_task(current);
                }
                inference.access(use_of(a.buffer), a.begin, a.end, a.access, a.order);
                ++c.access_off[a.task + 1];
                c.accesses.push_back({DataHandle(BufferId{a.buffer}, tag, a.begin, a.end), a.access, a.order});
            }
        };
        if (g.owns_table)
            pass([](std::uint32_t b) { return b; });
        else
            pass([&g](std::uint32_t b) { return g.use_of(b); });
        prefix_sum(c.access_off);
        inferred = std::move(inference.edges());
        if (inference.has_exclusion()) {
            exclusion_rep.resize(n);
            for (std::uint32_t t = 0; t < n; ++t) exclusion_rep[t] = inference.find(t);
        }
    }
    const EdgeList& expl = g.explicit_edges;
    c.stats.inferred_edges = inferred.size();
    c.stats.explicit_edges = expl.size();

    // 2. Predecessor CSR. Inferred edges are already grouped by successor; explicit ones are
    // counting-sorted in, then duplicates dropped. Track whether every edge points forward in
    // emission order (then emission order is topological) and whether lists are sorted.
    std::vector<std::uint32_t> pred_off(n + 1, 0), pred(inferred.size() + expl.size());
    for (const auto& e : inferred) ++pred_off[e.second + 1];
    for (const auto& e : expl) ++pred_off[e.second + 1];
    prefix_sum(pred_off);
    for (const auto& e : inferred) pred[pred_off[e.second]++] = e.first;
    for (const auto& e : expl) pred[pred_off[e.second]++] = e.first;
    unshift(pred_off);
    if (g.inference != nullptr) {
        inferred.clear();
        g.inference->edges().swap(inferred);  // its memory, for the next compile
    } else {
        EdgeList().swap(inferred);
    }
    std::vector<std::uint32_t> mark;  // per-successor stamps, reused by the reduction
    bool forward = true;
    std::uint32_t max_indeg = 0;
    if (!expl.empty()) {
        mark.assign(n, kNone);
        std::uint32_t w = 0;
        for (std::uint32_t t = 0; t < n; ++t) {
            const std::uint32_t b = pred_off[t], e = pred_off[t + 1];
            pred_off[t] = w;
            bool sorted = true;
            for (std::uint32_t k = b; k < e; ++k) {
                const std::uint32_t p = pred[k];
                if (mark[p] == t) continue;
                mark[p] = t;
                forward = forward && p < t;
                sorted = sorted && (w == pred_off[t] || pred[w - 1] < p);
                pred[w++] = p;
            }
            if (!sorted) sort_small(pred.data() + pred_off[t], pred.data() + w);
            max_indeg = std::max(max_indeg, w - pred_off[t]);
        }
        pred_off[n] = w;
        pred.resize(w);
    } else {
        // Inferred edges only: unique per successor and pointing forward already.
        for (std::uint32_t t = 0; t < n; ++t) {
            std::uint32_t* const b = pred.data() + pred_off[t];
            std::uint32_t* const e = pred.data() + pred_off[t + 1];
            if (!std::is_sorted(b, e)) sort_small(b, e);
            max_indeg = std::max(max_indeg, static_cast<std::uint32_t>(e - b));
        }
    }

    // Successor CSR from the predecessor CSR (ascending: predecessors are visited by ascending
    // successor).
    auto build_successors = [&] {
        c.succ_off.assign(n + 1, 0);
        for (const std::uint32_t p : pred) ++c.succ_off[p + 1];
        prefix_sum(c.succ_off);
        c.succ.resize(pred.size());
        for (std::uint32_t t = 0; t < n; ++t)
            for (std::uint32_t k = pred_off[t]; k < pred_off[t + 1]; ++k) c.succ[c.succ_off[pred[k]]++] = t;
        unshift(c.succ_off);
    };
    bool have_successors = false;

    // 3. Topological order.
    c.topo.resize(n);
    if (forward) {
        std::iota(c.topo.begin(), c.topo.end(), 0u);
    } else {
        build_successors();
        have_successors = true;
        const std::vector<std::uint32_t>& succ_off = c.succ_off;
        const std::vector<std::uint32_t>& succ = c.succ;
        std::vector<std::uint32_t> indeg(n);
        for (std::uint32_t t = 0; t < n; ++t) indeg[t] = pred_off[t + 1] - pred_off[t];
        std::uint32_t head = 0, tail = 0;
        for (std::uint32_t t = 0; t < n; ++t)
            if (indeg[t] == 0) c.topo[tail++] = t;
        while (head < tail) {
            const std::uint32_t t = c.topo[head++];
            for (std::uint32_t k = succ_off[t]; k < succ_off[t + 1]; ++k)
                if (--indeg[succ[k]] == 0) c.topo[tail++] = succ[k];
        }
        if (tail != n) throw_cycle(g, tasks_, pred_off, pred, indeg);
    }

    // 4. One hop of transitive reduction: drop p -> t when p -> q -> t for another predecessor q.
    // mark[p] == t: p is a predecessor of t still kept; kDropped | t: dropped.
    std::size_t removed = 0;
    if (options.reduce_edges && max_indeg >= 2) {
        constexpr std::uint32_t kLookThrough = 64;
        constexpr std::uint32_t kDropped = 0x80000000u;
        if (mark.empty()) mark.assign(n, kNone);
        std::uint32_t w = 0;
        for (std::uint32_t t = 0; t < n; ++t) {
            const std::uint32_t b = pred_off[t], e = pred_off[t + 1];
            pred_off[t] = w;
            if (e - b >= 2) {
                for (std::uint32_t k = b; k < e; ++k) mark[pred[k]] = t;
                for (std::uint32_t k = b; k < e; ++k) {
                    const std::uint32_t q = pred[k];
                    // [pred_off[q], pred_off[q + 1]) is q's list: compacted if q < t (for
                    // q + 1 == t, pred_off[t] already holds the compacted end), untouched if
                    // q > t (compaction writes only below the current read position).
                    const std::uint32_t qb = pred_off[q], qe = pred_off[q + 1];
                    if (qe - qb > kLookThrough) continue;
                    for (std::uint32_t m = qb; m < qe; ++m)
                        if (mark[pred[m]] == t) mark[pred[m]] = kDropped | t;
                }
                for (std::uint32_t k = b; k < e; ++k) {
                    if (mark[pred[k]] != t) {
                        ++removed;
                        continue;
                    }
                    pred[w++] = pred[k];
                }
            } else {
                for (std::uint32_t k = b; k < e; ++k) pred[w++] = pred[k];
            }
        }
        pred_off[n] = w;
        pred.resize(w);
    }
    c.stats.removed_edges = removed;
    std::vector<std::uint32_t>().swap(mark);

    // 5. Successor CSR, unless the one built for Kahn is still exact.
    if (!have_successors || removed != 0) build_successors();
    c.pred_off = std::move(pred_off);
    c.pred = std::move(pred);

    // Exclusion classes: dense ids, and each class as a chain in topological order.
    if (!exclusion_rep.empty()) {
        std::vector<std::uint32_t> members_of(n, 0);
        for (std::uint32_t t = 0; t < n; ++t) ++members_of[exclusion_rep[t]];
        std::vector<std::uint32_t> class_id(n, kNone);
        c.exclusion.assign(n, kNone);
        std::vector<std::uint32_t> last(n, kNone);
        for (const std::uint32_t t : c.topo) {
            const std::uint32_t r = exclusion_rep[t];
            if (members_of[r] < 2) continue;
            if (class_id[r] == kNone) class_id[r] = c.exclusion_classes++;
            c.exclusion[t] = class_id[r];
            if (last[r] != kNone) c.exclusion_chain.emplace_back(last[r], t);
            last[r] = t;
        }
        if (c.exclusion_classes == 0) c.exclusion.clear();
    }

    // Move the tables over.
    c.name = g.name;
    c.table = g.table;
    // Typed buffers need a binding: a root's are every typed buffer of its table, a
    // sub-graph's those it uses (looking at the whole table per loop body was another n^2).
    const std::vector<detail::BufferInfo>& table_buffers = g.table->buffers;
    auto bind_slot = [&](std::uint32_t b) {
        if (table_buffers[b].type == nullptr) return;
        if (c.bindings.empty()) c.bindings.resize(table_buffers.size());
        c.bindings[b].type = table_buffers[b].type;
        c.typed_buffers.push_back(b);
    };
    if (g.owns_table) {
        for (std::uint32_t b = 0; b < table_buffers.size(); ++b) bind_slot(b);
    } else {
        const std::size_t first = c.typed_buffers.size();
        for (const std::uint32_t b : g.use_ids) bind_slot(b);
        std::sort(c.typed_buffers.begin() + static_cast<std::ptrdiff_t>(first), c.typed_buffers.end());
    }
    c.container_tasks = std::move(g.containers);  // emission order: ascending
    const bool had_costs = !tasks_.cost.empty();  // emitted ones (inherit_from may add a column)
    c.cost = std::move(tasks_.cost);  // empty: every cost is 1
    c.tasks = std::move(tasks_);
    c.arena = std::move(arena_);

    c.stats.tasks = n;
    c.stats.edges = c.succ.size();
    if (previous != nullptr) c.inherit_from(*previous);
    c.compute_paths();
    c.build_fine_plan();

    // What this stream needed, so that the next one (a re-emit of the same step, usually)
    // starts with room for it instead of growing every column from empty again.
    const std::size_t names_size = c.tasks.names.size();
    const bool had_clusters = !c.tasks.cluster.empty();
    const std::size_t access_count = g.accesses.size(), edge_count = g.explicit_edges.size();
    const std::size_t buffer_count = g.uses.size();

    // Leave the builder empty and reusable. A root starts a new buffer table (its handles are
    // stale from here on); a sub-graph keeps sharing its root's.
    std::shared_ptr<detail::BufferTable> table = std::move(g.table);
    std::unique_ptr<detail::DependencyInference> inference = std::move(g.inference);
    const bool owns_table = g.owns_table;
    std::string name = std::move(g.name);
    *d_ = detail::GraphData{};
    d_->name = std::move(name);
    d_->owns_table = owns_table;
    d_->inference = std::move(inference);
    if (owns_table) {
        auto fresh = std::make_shared<detail::BufferTable>();
        fresh->seed = table->seed;
        fresh->generation = table->generation + 1;
        table->previous.reset();  // keep one generation back, not a chain
        fresh->previous = std::move(table);
        d_->table = std::move(fresh);
    } else {
        d_->table = std::move(table);
    }
    d_->tag = d_->table->tag();
    tasks_ = detail::TaskTable{};
    arena_.clear();
    // Only a root: a sub-graph is usually a loop body or composite part, compiled once by
    // emit_loop/emit and then destroyed, so the room would be allocated and freed unused.
    if (owns_table) {
        reserve(n, access_count, edge_count);
        tasks_.names.reserve(names_size);
        if (had_clusters) {
            tasks_.cluster.reserve(n);
            tasks_.has_cluster.reserve(n);
        }
        if (had_costs) tasks_.cost.reserve(n);
        d_->uses.reserve(buffer_count);
        d_->table->buffers.reserve(buffer_count);
    }
    return CompiledGraph(std::move(out));
}

}  // namespace settee::runtime
