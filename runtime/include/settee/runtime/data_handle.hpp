// settee/runtime/data_handle.hpp — names for the data a task touches: a buffer, or a sub-range
// [begin, end) of one.
//
// The runtime never sees the data itself, only these names: two accesses conflict when they
// name overlapping ranges of the same buffer and at least one of them modifies it. Units are
// whatever the emitter chooses (elements, bytes, blocks), as long as every handle on one buffer
// uses the same ones.
#pragma once

#include <cstdint>
#include <limits>
#include <stdexcept>

namespace settee::runtime {

/// Dense index of a buffer declared with Graph::buffer(); only meaningful within that graph.
struct BufferId {
    std::uint32_t value = std::numeric_limits<std::uint32_t>::max();

    friend bool operator==(BufferId, BufferId) = default;
};

/// How a task uses a range.
enum class Access : std::uint8_t {
    read,        ///< reads only; concurrent readers never conflict
    write,       ///< overwrites; the old contents are not read
    read_write,  ///< reads then modifies
    accumulate,  ///< adds a contribution (+=): ordered against reads and writes, commutes with
                 ///< other accumulates of the same range (see AccumulateOrder)
};

/// How consecutive accumulates into one range are ordered.
enum class AccumulateOrder : std::uint8_t {
    /// In emission order, like read_write: bitwise identical results for every worker count and
    /// strategy. Costs: the accumulating tasks of one range run one after another.
    deterministic,
    /// In any order, but never two at once (a lock-free token per group, handed over without
    /// blocking a worker). Floating-point sums may differ in the last bits from run to run.
    /// Only the fine and affinity strategies use the freedom; coarse and static partition order
    /// relaxed accumulates in emission order.
    relaxed,
};

[[nodiscard]] const char* to_string(Access access) noexcept;

/// A range [begin, end) of one buffer. Cheap to copy (24 bytes); compare with overlaps().
///
///   DataHandle x = graph.buffer("x", 1000);
///   graph.emit("lo", f).write(x.sub(0, 500));
///   graph.emit("hi", g).write(x.sub(500, 1000));   // no edge: the ranges are disjoint
///
/// A handle also carries the tag of the buffer table that made it: the table of one Graph (and
/// of its sub-graphs, Graph::subgraph) between two compile() calls. Annotating with a handle of
/// another graph, or with one kept across compile() (which starts a new table), throws
/// std::invalid_argument. The tag is a per-graph seed plus the compile generation; see
/// runtime/src/graph_data.hpp for why that is unique enough without a global counter.
class DataHandle {
public:
    /// Largest extent of a buffer whose size is not given.
    static constexpr std::uint64_t kUnbounded = std::numeric_limits<std::uint64_t>::max();

    DataHandle() = default;
    /// A handle of no graph (tag 0): range arithmetic works, annotating with it throws. Graphs
    /// hand out their own handles with Graph::buffer().
    DataHandle(BufferId buffer, std::uint64_t begin, std::uint64_t end) : DataHandle(buffer, 0, begin, end) {}

    [[nodiscard]] BufferId buffer() const noexcept { return buffer_; }
    [[nodiscard]] std::uint64_t begin() const noexcept { return begin_; }
    [[nodiscard]] std::uint64_t end() const noexcept { return end_; }
    [[nodiscard]] std::uint64_t size() const noexcept { return end_ - begin_; }
    [[nodiscard]] bool valid() const noexcept { return buffer_.value != BufferId{}.value; }

    /// The sub-range [begin, end) of this handle, counted from this handle's begin. Throws
    /// std::out_of_range when it does not fit, std::invalid_argument when it is empty.
    [[nodiscard]] DataHandle sub(std::uint64_t begin, std::uint64_t end) const {
        if (end > size() || begin > end) throw std::out_of_range("DataHandle::sub: range outside the handle");
        return DataHandle(buffer_, tag_, begin_ + begin, begin_ + end);
    }

    /// Block `index` of `count` nearly equal blocks (the first size() % count are one longer).
    /// Throws std::out_of_range unless index < count <= size().
    [[nodiscard]] DataHandle block(std::uint64_t index, std::uint64_t count) const {
        if (count == 0 || index >= count || count > size())
            throw std::out_of_range("DataHandle::block: index or count out of range");
        const std::uint64_t q = size() / count, r = size() % count;
        const std::uint64_t b = index * q + (index < r ? index : r);
        return sub(b, b + q + (index < r ? 1 : 0));
    }

    /// True when both name the same buffer of the same table and their ranges intersect.
    [[nodiscard]] bool overlaps(const DataHandle& o) const noexcept {
        return buffer_ == o.buffer_ && tag_ == o.tag_ && begin_ < o.end_ && o.begin_ < end_;
    }

    /// The tag of the buffer table that made this handle (0: none).
    [[nodiscard]] std::uint32_t table_tag() const noexcept { return tag_; }

    friend bool operator==(const DataHandle&, const DataHandle&) = default;

private:
    friend class Graph;
    DataHandle(BufferId buffer, std::uint32_t tag, std::uint64_t begin, std::uint64_t end)
        : buffer_(buffer), tag_(tag), begin_(begin), end_(end) {
        if (begin >= end) throw std::invalid_argument("DataHandle: empty or reversed range");
    }

    BufferId buffer_{};
    std::uint32_t tag_ = 0;  ///< in the padding after buffer_: the handle stays 24 bytes
    std::uint64_t begin_ = 0;
    std::uint64_t end_ = 0;
};

static_assert(sizeof(DataHandle) == 24, "DataHandle is copied everywhere: keep it three words");

}  // namespace settee::runtime
