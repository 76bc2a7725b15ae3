// runtime/src/observability.cpp — Chrome Trace Event JSON and Graphviz DOT of a compiled graph.
//
// The trace is written from the per-task slots of the last traced run (TraceSlot: absolute
// steady-clock start and end, worker). Times are shifted so the first task starts at 0 and
// written in microseconds with nanosecond decimals, the unit of the "X" (complete) events.
// Tracks: tid = worker index; a thread outside the pool (the caller of run) gets the track after
// the last worker seen. Blocks of TaskContext::parallel_for are "X" events too, category
// "parallel_for", with the task and the block index in their args; so are the tasks of the
// sub-graphs a task ran (loop bodies, composites: TaskContext::run), under their own names and
// categories, with the task, the sub-graph's task and the run's index (the iteration) in args.
// category_times() sums the same events by category, leaving out every task or sub-graph task
// that has events of its own (it waited for them: its time is theirs), so no time counts twice.
#include <algorithm>
#include <cstdio>
#include <ostream>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "compiled_data.hpp"
#include "settee/runtime/compiled_graph.hpp"

namespace settee::runtime {

namespace {

void write_json_string(std::ostream& out, std::string_view s) {
    out << '"';
    for (const char ch : s) {
        const auto c = static_cast<unsigned char>(ch);
        switch (ch) {
            case '"': out << "\\\""; break;
            case '\\': out << "\\\\"; break;
            case '\n': out << "\\n"; break;
            case '\t': out << "\\t"; break;
            case '\r': out << "\\r"; break;
            default:
                if (c < 0x20) {
                    char buf[8];
                    std::snprintf(buf, sizeof buf, "\\u%04x", c);
                    out << buf;
                } else {
                    out << ch;
                }
        }
    }
    out << '"';
}

void write_dot_string(std::ostream& out, std::string_view s) {
    out << '"';
    for (const char ch : s) {
        if (ch == '"' || ch == '\\')
            out << '\\' << ch;
        else if (ch == '\n')
            out << "\\n";
        else
            out << ch;
    }
    out << '"';
}

void write_micros(std::ostream& out, std::int64_t ns) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%lld.%03lld", static_cast<long long>(ns / 1000), static_cast<long long>(ns % 1000));
    out << buf;
}

}  // namespace

namespace {

/// The trace of the last traced runs of `graphs` (runs one after another: each run's tasks
/// keep their absolute times, so the base is the earliest start over all of them and the runs
/// appear where they happened). A graph whose last run was not traced adds nothing.
void write_trace(std::ostream& out, std::span<const detail::CompiledData* const> graphs) {
    std::int64_t base = 0;
    int max_worker = -1;
    bool outside = false;
    bool first = true;
    const auto see = [&](const detail::TraceSlot& s) {
        if (first || s.start_ns < base) base = s.start_ns;
        first = false;
        max_worker = std::max(max_worker, s.worker);
        outside = outside || s.worker < 0;
    };
    const auto traced = [](const detail::CompiledData& d) { return d.trace_complete && d.trace.size() == d.size(); };
    std::string names;
    for (const detail::CompiledData* d : graphs) {
        names += (names.empty() ? "" : " + ") + d->name;
        if (!traced(*d)) continue;
        for (const detail::TraceSlot& s : d->trace)
            if (s.start_ns >= 0) see(s);
        for (const auto& e : d->block_trace) see(e.slot);
    }
    const int caller_tid = max_worker + 1;
    out << "{\"traceEvents\":[";
    out << "{\"name\":\"process_name\",\"ph\":\"M\",\"pid\":1,\"tid\":0,\"args\":{\"name\":";
    write_json_string(out, (graphs.size() > 1 ? "settee graphs " : "settee graph ") + names);
    out << "}}";
    for (int w = 0; w <= max_worker; ++w)
        out << ",{\"name\":\"thread_name\",\"ph\":\"M\",\"pid\":1,\"tid\":" << w << ",\"args\":{\"name\":\"worker " << w
            << "\"}}";
    if (outside)
        out << ",{\"name\":\"thread_name\",\"ph\":\"M\",\"pid\":1,\"tid\":" << caller_tid
            << ",\"args\":{\"name\":\"caller\"}}";
    for (const detail::CompiledData* dp : graphs) {
        const detail::CompiledData& d = *dp;
        if (!traced(d)) continue;
        // With several graphs, args name the graph too: task indices are per graph.
        const auto graph_arg = [&] {
            if (graphs.size() < 2) return;
            out << ",\"graph\":";
            write_json_string(out, d.name);
        };
        for (std::uint32_t t = 0; t < d.size(); ++t) {
            const detail::TraceSlot& s = d.trace[t];
            if (s.start_ns < 0) continue;
            const detail::NameRef r = d.tasks.name_refs[t];
            out << ",\n{\"name\":";
            write_json_string(out, std::string_view(d.tasks.names).substr(r.offset, r.length));
            out << ",\"cat\":";
            write_json_string(out, d.tasks.categories[d.tasks.category.empty() ? 0 : d.tasks.category[t]]);
            out << ",\"ph\":\"X\",\"ts\":";
            write_micros(out, s.start_ns - base);
            out << ",\"dur\":";
            write_micros(out, s.end_ns - s.start_ns);
            out << ",\"pid\":1,\"tid\":" << (s.worker < 0 ? caller_tid : s.worker) << ",\"args\":{\"task\":" << t;
            graph_arg();
            out << "}}";
        }
        for (const auto& e : d.block_trace) {
            out << ",\n{\"name\":";
            write_json_string(out, e.name);
            out << ",\"cat\":";
            write_json_string(out, e.category);
            out << ",\"ph\":\"X\",\"ts\":";
            write_micros(out, e.slot.start_ns - base);
            out << ",\"dur\":";
            write_micros(out, e.slot.end_ns - e.slot.start_ns);
            out << ",\"pid\":1,\"tid\":" << (e.slot.worker < 0 ? caller_tid : e.slot.worker) << ",\"args\":{\"task\":" << e.task;
            if (e.nested)
                out << ",\"sub_task\":" << e.block << ",\"run\":" << e.run;
            else
                out << ",\"block\":" << e.block << ",\"blocks\":" << e.blocks;
            graph_arg();
            out << "}}";
        }
    }
    out << "],\"displayTimeUnit\":\"ns\"}\n";
}

}  // namespace

void CompiledGraph::write_chrome_trace(std::ostream& out) const {
    const detail::CompiledData* const one = d_.get();
    write_trace(out, std::span<const detail::CompiledData* const>(&one, 1));
}

void CompiledGraph::write_chrome_trace(std::ostream& out, std::span<const CompiledGraph* const> graphs) {
    std::vector<const detail::CompiledData*> data;
    data.reserve(graphs.size());
    for (const CompiledGraph* g : graphs) {
        if (g == nullptr || !g->d_) throw std::invalid_argument("CompiledGraph::write_chrome_trace: a null or moved-from graph");
        data.push_back(g->d_.get());
    }
    write_trace(out, data);
}

std::vector<CategoryTime> CompiledGraph::category_times() const {
    const detail::CompiledData& d = *d_;
    std::vector<CategoryTime> out;
    if (!d.trace_complete || d.trace.size() != d.size()) return out;
    auto add = [&out](std::string_view category, const detail::TraceSlot& s) {
        auto it = std::find_if(out.begin(), out.end(), [&](const CategoryTime& c) { return c.category == category; });
        if (it == out.end()) it = out.insert(out.end(), CategoryTime{std::string(category), 0, 0});
        ++it->tasks;
        it->busy_ns += static_cast<std::uint64_t>(std::max<std::int64_t>(0, s.end_ns - s.start_ns));
    };
    // A task with events of its own (sub-graph tasks, blocks) is a container: what it ran is
    // counted instead of it. Sub-graph tasks that were containers in turn are marked as such.
    std::vector<bool> container(d.size(), false);
    for (const auto& e : d.block_trace) container[e.task] = true;
    for (std::uint32_t t = 0; t < d.size(); ++t) {
        const detail::TraceSlot& s = d.trace[t];
        if (s.start_ns < 0 || container[t]) continue;
        add(d.tasks.categories[d.tasks.category.empty() ? 0 : d.tasks.category[t]], s);
    }
    for (const auto& e : d.block_trace)
        if (!e.container && e.slot.start_ns >= 0) add(e.category, e.slot);
    return out;
}

std::string CompiledGraph::chrome_trace() const {
    std::ostringstream s;
    write_chrome_trace(s);
    return s.str();
}

std::string CompiledGraph::chrome_trace(std::span<const CompiledGraph* const> graphs) {
    std::ostringstream s;
    write_chrome_trace(s, graphs);
    return s.str();
}

void CompiledGraph::write_dot(std::ostream& out) const {
    const detail::CompiledData& d = *d_;
    out << "digraph ";
    write_dot_string(out, d.name);
    out << " {\n  node [shape=box, fontname=\"monospace\"];\n";
    for (std::uint32_t t = 0; t < d.size(); ++t) {
        const detail::NameRef r = d.tasks.name_refs[t];
        std::string label(std::string_view(d.tasks.names).substr(r.offset, r.length));
        const std::uint32_t first = d.access_off.empty() ? 0 : d.access_off[t];
        const std::uint32_t last = d.access_off.empty() ? 0 : d.access_off[t + 1];
        for (std::uint32_t k = first; k < last; ++k) {
            const AccessRecord& a = d.accesses[k];
            const detail::BufferInfo& b = d.table->buffers[a.handle.buffer().value];
            label += '\n';
            label += to_string(a.access);
            if (a.access == Access::accumulate && a.order == AccumulateOrder::relaxed) label += " (relaxed)";
            label += ' ';
            label += b.name;
            if (a.handle.begin() != 0 || a.handle.end() != b.size)
                label += '[' + std::to_string(a.handle.begin()) + ',' + std::to_string(a.handle.end()) + ')';
        }
        out << "  t" << t << " [label=";
        write_dot_string(out, label);
        out << "];\n";
    }
    for (std::uint32_t t = 0; t < d.size(); ++t)
        for (std::uint32_t k = d.succ_off[t]; k < d.succ_off[t + 1]; ++k) out << "  t" << t << " -> t" << d.succ[k] << ";\n";
    out << "}\n";
}

std::string CompiledGraph::dot() const {
    std::ostringstream s;
    write_dot(s);
    return s.str();
}

}  // namespace settee::runtime
