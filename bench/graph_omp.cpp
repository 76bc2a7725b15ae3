// bench/graph_omp.cpp — the OpenMP peer of `settee-bench graph`: every replay, one thread of a
// parallel region creates one task per graph task in a topological order, each with
// `depend(out: dep[t])` and `depend(in: dep[p])` for every predecessor p (an OpenMP 5.0 iterator
// over the task's predecessor list, so any in-degree is expressed exactly). The implicit barrier
// at the end of the region waits for all of them. OpenMP has no prebuilt graph: task creation and
// dependence resolution are part of every replay, so there is no build_ns_per_task.
#if defined(SETTEE_BENCH_HAS_OMP) && defined(SETTEE_BENCH_HAS_RUNTIME)

#include <memory>

#include <omp.h>

#include "graph_workload.hpp"

namespace settee::bench::graph {

void run_omp(const RunSpec& spec) {
    const runtime::SyntheticGraph& g = spec.gc->graph;
    const TaskBody body = spec.checker->body();
    const std::uint32_t* const pred_begin = g.pred_begin.data();
    const std::uint32_t* const preds = g.preds.data();
    const std::vector<std::uint32_t>& order = spec.gc->order;
    const int threads = static_cast<int>(spec.threads);
    // Dependence objects: only their addresses matter.
    const std::unique_ptr<char[]> dep_storage(new char[g.size()]);
    char* const dep = dep_storage.get();

    omp_set_dynamic(0);
    ReplayTiming timing = time_replays(spec, "omp depend", [&] {
#pragma omp parallel num_threads(threads)
#pragma omp single
        for (const std::uint32_t t : order) {
            const std::uint32_t* const p = preds + pred_begin[t];
            const int np = static_cast<int>(pred_begin[t + 1] - pred_begin[t]);
#pragma omp task firstprivate(t) depend(iterator(k = 0 : np), in : dep[p[k]]) depend(out : dep[t])
            body(t);
        }
    });
    report(spec, "omp", "task-depend", std::move(timing), {}, Json{{"omp_impl", kOmpImpl}});
}

}  // namespace settee::bench::graph

#endif  // SETTEE_BENCH_HAS_OMP
