// runtime/src/strategy.cpp — names of strategies and access kinds.
#include <stdexcept>
#include <string>

#include "settee/runtime/data_handle.hpp"
#include "settee/runtime/strategy.hpp"

namespace settee::runtime {

const char* to_string(Strategy strategy) noexcept {
    switch (strategy) {
        case Strategy::fine: return "fine";
        case Strategy::coarse: return "coarse";
        case Strategy::static_partition: return "static";
        case Strategy::affinity: return "affinity";
    }
    return "?";
}

Strategy parse_strategy(std::string_view name) {
    if (name == "fine") return Strategy::fine;
    if (name == "coarse") return Strategy::coarse;
    if (name == "static" || name == "static_partition" || name == "static-partition") return Strategy::static_partition;
    if (name == "affinity") return Strategy::affinity;
    throw std::invalid_argument("unknown graph strategy '" + std::string(name) +
                                "' (expected one of: fine, coarse, static, affinity)");
}

const char* to_string(Access access) noexcept {
    switch (access) {
        case Access::read: return "read";
        case Access::write: return "write";
        case Access::read_write: return "read_write";
        case Access::accumulate: return "accumulate";
    }
    return "?";
}

}  // namespace settee::runtime
