// bench/graph_omp.cpp — the OpenMP peer of `settee-bench graph`: every replay, one thread of a
// parallel region creates one task per graph task in a topological order, each with
// `depend(out: dep[t])` and `depend(in: dep[p])` for every predecessor p (an OpenMP 5.0 iterator
// over the task's predecessor list, so any in-degree is expressed exactly). The implicit barrier
// at the end of the region waits for all of them. OpenMP has no prebuilt graph: task creation and
// dependence resolution are part of every replay, so there is no build_ns_per_task.
#if defined(SETTEE_BENCH_HAS_OMP) && defined(SETTEE_BENCH_HAS_RUNTIME)

#include <memory>
#include <vector>

#include <omp.h>

#include "graph_workload.hpp"

namespace settee::bench::graph {

void add_omp(const RunSpec& spec, std::vector<Contender>& out) {
    const runtime::SyntheticGraph& g = spec.gc->graph;
    ContenderSpec cs;
    cs.runtime = "omp";
    cs.strategy = "task-depend";
    cs.threads = spec.threads;
    cs.checker = std::make_shared<Checker>(g, *spec.gc->work);
    cs.extra = Json{{"omp_impl", kOmpImpl}};
    // Dependence objects: only their addresses matter.
    const std::shared_ptr<char[]> dep_storage(new char[g.size()]);
    omp_set_dynamic(0);
    cs.replay = [&g, order = &spec.gc->order, body = cs.checker->body(), dep_storage,
                 threads = static_cast<int>(spec.threads)] {
        // Locals, not captures, in the OpenMP constructs' data-sharing clauses.
        const std::uint32_t* const pred_begin = g.pred_begin.data();
        const std::uint32_t* const preds = g.preds.data();
        char* const dep = dep_storage.get();
        (void)dep;  // used only in depend clauses, which g++ 12 does not count as a use
        const TaskBody run_task = body;
        const std::vector<std::uint32_t>& topo = *order;
        const int team = threads;
#pragma omp parallel num_threads(team)
#pragma omp single
        for (const std::uint32_t t : topo) {
            const std::uint32_t* const p = preds + pred_begin[t];
            const int np = static_cast<int>(pred_begin[t + 1] - pred_begin[t]);
#pragma omp task firstprivate(t) depend(iterator(k = 0 : np), in : dep[p[k]]) depend(out : dep[t])
            run_task(t);
        }
    };
    add_contender(spec, std::move(cs), out);
}

}  // namespace settee::bench::graph

#endif  // SETTEE_BENCH_HAS_OMP
