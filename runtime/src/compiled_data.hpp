// runtime/src/compiled_data.hpp — the internals of a CompiledGraph: flat arrays, the per-run
// state and the execution plans of the strategies.
//
// Layout. Structure lives in CSR arrays indexed by task (successors, predecessors, accesses),
// closures in the arena moved over from the Graph. A plan is what a strategy replays:
//
//   DagPlan   a DAG of nodes, each an embedded Job with its predecessor counter. Fine and
//             affinity use one node per task (identity plan); coarse uses one node per cluster,
//             with the cluster's tasks in topological order (members).
//   ListPlan  static partition: one task list per worker, one runner Job per list, and the
//             edges that cross lists.
//
// Plans are built at compile time (fine, except its fan slots) or on first use (the others,
// and the fan slots of fine and coarse: DagPlan::ensure_fans; prepare() builds them all) and
// then only reset in place, so a run after the first (or after prepare()) allocates nothing.
// See replay.cpp for the protocol that runs them.
#pragma once

#include <atomic>
#include <cstdint>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "exclusion_token.hpp"
#include "graph_data.hpp"
#include "settee/runtime/detail/binding.hpp"
#include "settee/runtime/compiled_graph.hpp"
#include "settee/scheduler/job.hpp"

namespace settee::scheduler {
class Executor;
class WaitCounter;
}  // namespace settee::scheduler

namespace settee::runtime::detail {

inline constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

struct CompiledData;
struct DagPlan;
struct ListPlan;

/// One task's record in a traced run. start_ns < 0: the task was skipped (cancelled run).
struct TraceSlot {
    std::int64_t start_ns = -1;
    std::int64_t end_ns = -1;
    std::int32_t worker = -1;
};

/// What the jobs of one run share. Lives in its CompiledData; reset at each run start.
struct RunState {
    CompiledData* graph = nullptr;
    scheduler::Executor* exec = nullptr;
    scheduler::WaitCounter* done = nullptr;
    unsigned workers = 1;  ///< exec->concurrency()
    Strategy strategy = Strategy::fine;
    bool trace = false;
    bool record_worker = false;
    bool affinity = false;
    RunParams params;
    /// The graph whose bindings TaskContext::data reads: this one, or for a sub-graph body run
    /// inside a task of a graph on the same buffer table, that graph's (the body has no way to
    /// be bound on its own once a loop owns it).
    CompiledData* bindings = nullptr;
    /// bindings' table as TaskContext::data reads it inline (set with `bindings`).
    BindingView view;
    /// A static run: ListPlan::nested_static of its plan (else null).
    const std::uint8_t* nested_static = nullptr;

    /// Completion units outstanding (sink nodes or task lists). Written by every finishing
    /// unit: on its own cache line.
    alignas(64) std::atomic<std::int64_t> units_left{0};
    /// Read by every task: on another line, written only when a task throws.
    alignas(64) std::atomic<bool> cancelled{false};
    std::atomic<bool> failed{false};
    std::exception_ptr error;

    /// Records the exception of a throwing task and cancels the rest of the run.
    void fail(std::exception_ptr e) noexcept;
};

/// A node of a DagPlan: the job the executor queues. Its counters live in the plan's dense
/// arrays, so releasing a successor touches 8 bytes, not a node's cache line.
struct DagNode : scheduler::Job {
    DagPlan* plan = nullptr;
    /// Released siblings this node's job hands on before it runs the node: the nodes in
    /// DagPlan::fan slots [fan_lo, fan_hi) (empty: none). Written by the job that released the
    /// node (or split it off), before the submit that publishes the node; cleared by the job
    /// that runs a non-empty range (an empty one, fan_lo == fan_hi != 0, is left as it is and
    /// means none too; replay.cpp, "Fan-outs").
    std::uint32_t fan_lo = 0;
    std::uint32_t fan_hi = 0;
};

/// A job over the roots root_seq[begin, end) that, when it starts, also spawns the chunks
/// (this one, split_end) by halving.
struct RootChunk : scheduler::Job {
    DagPlan* plan = nullptr;
    std::uint32_t begin = 0;
    std::uint32_t end = 0;
    std::uint32_t split_end = 0;
};

struct DagPlan {
    RunState* run = nullptr;
    CompiledData* graph = nullptr;
    bool identity = true;  ///< node i is task i
    std::uint32_t size = 0;
    std::unique_ptr<DagNode[]> nodes;
    /// Predecessors still unfinished this run, per node (accessed with atomic_ref), and their
    /// initial values.
    std::unique_ptr<std::int32_t[]> pending;
    std::unique_ptr<std::int32_t[]> init;
    /// Successors in CSR; for the identity plan these point at the graph's arrays.
    std::vector<std::uint32_t> own_succ_off, own_succ;
    const std::uint32_t* succ_off = nullptr;
    const std::uint32_t* succ = nullptr;
    /// Coarse: the tasks of node c are members[member_off[c] .. member_off[c + 1]).
    std::vector<std::uint32_t> member_off, members;
    std::vector<std::uint32_t> roots;       ///< nodes without predecessors
    std::vector<std::uint32_t> root_seq;    ///< roots in submission order (affinity: by worker)
    std::vector<std::uint32_t> bucket;      ///< affinity: per-worker counts (concurrency + 1)
    std::vector<RootChunk> chunks;          ///< capacity: one per root
    /// Fan-outs: node i with at least kFanMin successors writes the successors it releases and
    /// does not keep (all of them, under affinity, when none ran on this worker last) into
    /// fan[fan_base[i] ...], one slot per successor (kNone: a smaller node). Built on the first
    /// run or prepare() (ensure_fans), so a compile that never runs pays nothing.
    std::vector<std::uint32_t> fan_base;
    std::unique_ptr<std::uint32_t[]> fan;
    bool fans_built = false;
    static constexpr std::uint32_t kFanMin = 3;
    /// Builds fan_base and fan once; single-threaded (before a run's first submit).
    void ensure_fans();
    std::uint32_t sinks = 0;
    /// Fine/affinity with relaxed accumulates: exclusion class per task (kNone: none).
    const std::uint32_t* exclusion = nullptr;
    std::unique_ptr<ExclusionToken[]> tokens;
};

/// A runner of one static-partition task list.
struct ListRunner : scheduler::Job {
    ListPlan* plan = nullptr;
    std::uint32_t list = 0;
    std::uint32_t cursor = 0;  ///< position (index into the plan's position arrays)
    bool arrived = false;      ///< the runner took its arrival token of position cursor and parked
};

/// A counted cross-list edge, by position: the consumer at position `pos` runs on list `list`.
struct CrossEdge {
    std::uint32_t pos = 0;
    std::uint32_t list = 0;
};

/// Static partition. Everything a runner touches per task is indexed by position (list w holds
/// positions list_off[w] .. list_off[w + 1], in its execution order), so a runner streams
/// through its arrays; only counted cross-list edges touch another list's memory.
struct ListPlan {
    RunState* run = nullptr;
    CompiledData* graph = nullptr;
    unsigned workers = 0;
    std::vector<std::uint32_t> list_off;  ///< per list, its first position
    std::vector<std::uint32_t> tasks;     ///< task at each position
    std::vector<TaskFn> fns;              ///< closure of the task at each position
    std::vector<std::uint32_t> owner;     ///< list of each task (by task id: static_mapping())
    /// Per position: counted cross-list predecessors + 1 (the runner's arrival) for positions
    /// that have any, else 0.
    std::vector<std::int32_t> init;
    std::unique_ptr<std::int32_t[]> pending;  ///< per position, accessed with atomic_ref
    /// Per position, its counted cross-list successors. Edges implied by an earlier counted edge
    /// (same producer list, no earlier producer position, earlier consumer position) are left
    /// out: see plans.cpp.
    std::vector<std::uint32_t> cross_off;
    std::vector<CrossEdge> cross;
    std::size_t raw_cross_edges = 0;  ///< cross-list edges before leaving the implied ones out
    std::vector<ListRunner> runners;
    std::uint32_t nonempty = 0;
    /// By task: 1 when the sub-graphs the task runs (a loop body, a composite part) run with
    /// their own static plans, over every worker; 0 when they run as under fine (on the task's
    /// worker, its tasks kept where they last ran), because another loop or composite of this
    /// graph, on another list, can run beside it (plans.cpp, "Nested runs").
    std::vector<std::uint8_t> nested_static;
    std::size_t containers = 0, split_containers = 0;  ///< for StaticPartitionStats
};

/// The worker list of each task in a static partition for `workers` workers of the graph a
/// recompile replaced (carry_over.cpp); kNone: placed afresh by the next static plan.
struct StaticPins {
    unsigned workers = 0;
    std::vector<std::uint32_t> owner;
};

struct CompiledData {
    std::string name;
    CallableArena arena;
    TaskTable tasks;
    std::vector<double> cost;  ///< per task; empty: every cost is 1
    /// Per task, 1 when its cost was learnt (set or measured on this graph, or inherited such):
    /// the costs a recompile carries over (carry_over.cpp); empty: none was.
    std::vector<std::uint8_t> cost_learnt;
    /// The buffer table the graph was built against (shared with its root and sub-graphs);
    /// null for a default-constructed graph.
    std::shared_ptr<const BufferTable> table;
    /// Per buffer when some buffer is typed (else empty), and the typed ones, checked at run
    /// start (CompiledGraph::bind).
    std::vector<Binding> bindings;
    std::vector<std::uint32_t> typed_buffers;
    std::vector<std::uint32_t> access_off;
    std::vector<AccessRecord> accesses;

    std::vector<std::uint32_t> succ_off, succ, pred_off, pred;
    std::vector<std::uint32_t> topo, level;
    std::vector<std::uint32_t> critical;  ///< computed on first query (critical_valid)
    std::uint32_t critical_end = kNone;   ///< last task of the critical path
    bool critical_valid = false;
    GraphStats stats;

    /// Tasks that run a sub-graph (loops and composites, marked at emit), ascending.
    std::vector<std::uint32_t> container_tasks;
    /// Relaxed accumulates: exclusion class per task (kNone: none), and the same classes as
    /// chains in topological order (edges for the plans that do not use tokens).
    std::vector<std::uint32_t> exclusion;
    std::uint32_t exclusion_classes = 0;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> exclusion_chain;

    std::unique_ptr<DagPlan> fine;
    std::unique_ptr<DagPlan> coarse;
    std::vector<std::unique_ptr<ListPlan>> statics;  ///< one per worker count used
    /// Lists inherited from the previous graph, per worker count; dropped with the plans when
    /// a cost changes.
    std::vector<StaticPins> static_pins;
    /// Per task, the hash of its name and accesses that a recompile matches tasks by
    /// (carry_over.cpp); filled by a compile given a previous graph, so that the next such
    /// compile need not hash this graph again; empty otherwise.
    std::vector<std::uint64_t> description_hash;

    RunState run;
    std::atomic<bool> running{false};
    /// Worker of each task's last recorded run (-1: unknown); allocated by the first run that
    /// records workers (affinity, trace, stats).
    std::vector<std::int16_t> ran_on;
    std::vector<TraceSlot> trace;
    /// Events inside tasks of the last traced run, appended under trace_mutex by the task that
    /// ran them (traced runs only; cleared at the start of a traced run): the blocks of
    /// TaskContext::parallel_for, and the tasks of sub-graphs run with TaskContext::run (a loop
    /// body once per iteration), flattened, so the root's trace shows what its loops ran.
    struct BlockEvent {
        TraceSlot slot;
        std::uint32_t task = 0;    ///< the task of this graph they ran inside
        std::uint32_t block = 0;   ///< the block, or the sub-graph's task
        std::uint32_t blocks = 0;  ///< the blocks, or the sub-graph's size
        std::string name;
        std::string category = "parallel_for";
        bool nested = false;    ///< a sub-graph's task (block: its task, blocks: the sub-graph's size)
        std::uint32_t run = 0;  ///< sub-graph events: which of the task's runs of it (0, 1, ...)
        bool container = false;  ///< a sub-graph's task that itself ran sub-graphs or blocks (listed too)
    };
    std::vector<BlockEvent> block_trace;
    std::mutex trace_mutex;
    bool trace_complete = false;       ///< the last traced run finished
    RunStats last_stats;

    [[nodiscard]] std::uint32_t size() const noexcept { return static_cast<std::uint32_t>(tasks.size()); }
    [[nodiscard]] double cost_of(std::uint32_t t) const noexcept { return cost.empty() ? 1.0 : cost[t]; }
    /// Sets one task's cost (materialising the cost column) and invalidates what depends on it.
    void set_cost(std::uint32_t t, double c);
    /// set_cost for a cost that was set or measured after compile: a recompile carries it.
    void learn_cost(std::uint32_t t, double c);

    /// Takes over, for every task with the same name and accesses as one of `previous`, its
    /// cost, its last worker and its static partition lists (carry_over.cpp). Call before
    /// compute_paths().
    void inherit_from(const CompiledData& previous);

    // Derived data (plans.cpp).
    void compute_paths();          ///< levels, span, work, the critical path's last task
    void compute_critical_path();  ///< fills `critical`
    void build_fine_plan();
    DagPlan& coarse_plan();
    ListPlan& static_plan(unsigned workers);
    /// Successor CSR of the graph plus the exclusion chains (the graph's own when no chains).
    void ordering_successors(std::vector<std::uint32_t>& off, std::vector<std::uint32_t>& out) const;
};

}  // namespace settee::runtime::detail
