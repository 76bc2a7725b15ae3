// scheduler/src/topology.cpp — hwloc-backed Topology, with a plain fallback.
#include "topology.hpp"

#include <algorithm>
#include <thread>

#if defined(SETTEE_HAVE_HWLOC)
#include <hwloc.h>
#endif

namespace settee::scheduler::detail {

#if defined(SETTEE_HAVE_HWLOC)

struct Topology::Impl {
    hwloc_topology_t topo = nullptr;
    std::vector<hwloc_obj_t> cores;
    ~Impl() {
        if (topo != nullptr) hwloc_topology_destroy(topo);
    }
};

Topology::Topology() : impl_(std::make_unique<Impl>()) {
    if (hwloc_topology_init(&impl_->topo) != 0) {
        impl_->topo = nullptr;
    } else if (hwloc_topology_load(impl_->topo) != 0) {
        hwloc_topology_destroy(impl_->topo);
        impl_->topo = nullptr;
    }
    if (impl_->topo != nullptr) {
        const int n = hwloc_get_nbobjs_by_type(impl_->topo, HWLOC_OBJ_CORE);
        for (int i = 0; i < n; ++i)
            impl_->cores.push_back(hwloc_get_obj_by_type(impl_->topo, HWLOC_OBJ_CORE, static_cast<unsigned>(i)));
    }
    cores_ = impl_->cores.empty() ? std::max(1u, std::thread::hardware_concurrency())
                                  : static_cast<unsigned>(impl_->cores.size());
}

Topology::~Topology() = default;

bool Topology::pin_current_thread(unsigned worker) const noexcept {
    if (impl_->cores.empty()) return false;
    hwloc_obj_t core = impl_->cores[worker % impl_->cores.size()];
    return hwloc_set_cpubind(impl_->topo, core->cpuset, HWLOC_CPUBIND_THREAD) == 0;
}

Topology::VictimOrder Topology::victim_order(unsigned workers) const {
    VictimOrder v;
    v.order.resize(workers);
    v.group.resize(workers);
    // Depth of the deepest common ancestor: larger = closer.
    auto closeness = [&](unsigned a, unsigned b) -> int {
        if (impl_->cores.empty()) return 0;
        hwloc_obj_t ca = impl_->cores[a % impl_->cores.size()];
        hwloc_obj_t cb = impl_->cores[b % impl_->cores.size()];
        return hwloc_get_common_ancestor_obj(impl_->topo, ca, cb)->depth;
    };
    for (unsigned w = 0; w < workers; ++w) {
        std::vector<unsigned>& o = v.order[w];
        for (unsigned u = 0; u < workers; ++u)
            if (u != w) o.push_back(u);
        std::stable_sort(o.begin(), o.end(),
                         [&](unsigned a, unsigned b) { return closeness(w, a) > closeness(w, b); });
        unsigned g = 0;
        for (std::size_t k = 0; k < o.size(); ++k) {
            if (k > 0 && closeness(w, o[k]) != closeness(w, o[k - 1])) ++g;
            v.group[w].push_back(g);
        }
    }
    return v;
}

std::string Topology::describe() const {
    if (impl_->topo == nullptr) return "hwloc: failed to load, " + std::to_string(cores_) + " cores assumed";
    auto count = [&](hwloc_obj_type_t t) { return hwloc_get_nbobjs_by_type(impl_->topo, t); };
    return "hwloc: " + std::to_string(cores_) + " cores, " + std::to_string(count(HWLOC_OBJ_L2CACHE)) +
           " L2, " + std::to_string(count(HWLOC_OBJ_L3CACHE)) + " L3, " +
           std::to_string(count(HWLOC_OBJ_NUMANODE)) + " NUMA nodes";
}

#else  // no hwloc

struct Topology::Impl {};

Topology::Topology() : impl_(std::make_unique<Impl>()) {
    cores_ = std::max(1u, std::thread::hardware_concurrency());
}
Topology::~Topology() = default;

bool Topology::pin_current_thread(unsigned) const noexcept { return false; }

Topology::VictimOrder Topology::victim_order(unsigned workers) const {
    VictimOrder v;
    v.order.resize(workers);
    v.group.resize(workers);
    for (unsigned w = 0; w < workers; ++w)
        for (unsigned u = 0; u < workers; ++u)
            if (u != w) {
                v.order[w].push_back(u);
                v.group[w].push_back(0);
            }
    return v;
}

std::string Topology::describe() const {
    return "no hwloc: " + std::to_string(cores_) + " hardware threads, no pinning";
}

#endif

}  // namespace settee::scheduler::detail
