// scheduler/src/topology.hpp — where workers run and whom they steal from first.
//
// Workers are laid onto cores in hwloc's logical order (worker w on core w mod cores). The
// distance between two workers is how far up the machine tree their common ancestor is: same
// core (oversubscribed), shared L2, shared L3, same NUMA node, same machine. Locality-aware
// stealing tries victims nearest first. Without hwloc (or when hwloc fails to load) every pair
// is equally far, pinning does nothing, and the core count is hardware_concurrency().
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace settee::scheduler::detail {

class Topology {
public:
    Topology();
    ~Topology();
    Topology(const Topology&) = delete;
    Topology& operator=(const Topology&) = delete;

    /// Physical cores (hwloc), else hardware_concurrency(); at least 1.
    [[nodiscard]] unsigned cores() const noexcept { return cores_; }

    /// Binds the calling thread to the core of `worker`. Returns false when it could not.
    bool pin_current_thread(unsigned worker) const noexcept;

    /// For each of `workers` workers, the other workers ordered nearest first. Workers at equal
    /// distance keep index order; the caller randomises the start within a distance class.
    /// groups[w][k] = index of the distance class of order[w][k] (0 = nearest).
    struct VictimOrder {
        std::vector<std::vector<unsigned>> order;
        std::vector<std::vector<unsigned>> group;
    };
    [[nodiscard]] VictimOrder victim_order(unsigned workers) const;

    /// One line describing what was found ("hwloc: 2 cores, 1 L3, 1 NUMA" / "no hwloc").
    [[nodiscard]] std::string describe() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    unsigned cores_ = 1;
};

}  // namespace settee::scheduler::detail
