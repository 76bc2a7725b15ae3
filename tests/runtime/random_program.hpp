// tests/runtime/random_program.hpp — a seeded random program of tasks that mutate shared arrays
// in order-dependent ways, runnable serially (the reference) or as a compiled graph.
//
// State: three integer buffers U0..U2 and one floating-point buffer D, 64 elements each, plus
// one output slot per task. Operations (each a task with the matching annotations):
//   scale_add  U[r] = U[r] * 3 + k            read_write   (order of two of them matters)
//   copy       U_j[r'] = U_i[r] ^ k           read + write
//   checksum   out[t] = hash(U[r])            read         (sees exactly one version)
//   add_det    D[r] += c_t                    accumulate, deterministic (float: order matters)
//   add_relax  U[r] += k                      accumulate, relaxed (integer: order does not;
//                                             a lost update from concurrent runs shows)
//   fill       D[r] = c_t                     write
//   read_d     out[t] = bits of sum(D[r])     read
// The state after a run is compared bitwise with the serial run.
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include "settee/runtime/graph.hpp"

namespace settee::runtime::test {

struct ProgramState {
    static constexpr std::size_t kLen = 64;
    std::vector<std::uint64_t> u[3];
    std::vector<double> d;
    std::vector<std::uint64_t> out;

    explicit ProgramState(std::size_t tasks) {
        for (int b = 0; b < 3; ++b) {
            u[b].resize(kLen);
            for (std::size_t i = 0; i < kLen; ++i) u[b][i] = 1 + i * (b + 1);
        }
        d.assign(kLen, 0.5);
        out.assign(tasks, 0);
    }
    bool operator==(const ProgramState& o) const {
        for (int b = 0; b < 3; ++b)
            if (u[b] != o.u[b]) return false;
        return std::memcmp(d.data(), o.d.data(), d.size() * sizeof(double)) == 0 && out == o.out;
    }
};

struct Op {
    enum Kind : std::uint8_t { scale_add, copy, checksum, add_det, add_relax, fill, read_d } kind;
    std::uint8_t src = 0, dst = 0;
    std::uint64_t begin = 0, end = 0;      // src range
    std::uint64_t dbegin = 0;              // copy: dst range start (same length)
    std::uint64_t k = 0;
    double c = 0;
    std::uint64_t cluster = 0;
    double cost = 1;
};

inline void apply(const Op& op, ProgramState& s, std::size_t task) {
    switch (op.kind) {
        case Op::scale_add:
            for (std::uint64_t i = op.begin; i < op.end; ++i) s.u[op.src][i] = s.u[op.src][i] * 3 + op.k;
            break;
        case Op::copy:
            for (std::uint64_t i = op.begin; i < op.end; ++i) s.u[op.dst][op.dbegin + (i - op.begin)] = s.u[op.src][i] ^ op.k;
            break;
        case Op::checksum: {
            std::uint64_t h = 1469598103934665603ull;
            for (std::uint64_t i = op.begin; i < op.end; ++i) h = (h ^ s.u[op.src][i]) * 1099511628211ull;
            s.out[task] = h;
            break;
        }
        case Op::add_det:
            for (std::uint64_t i = op.begin; i < op.end; ++i) s.d[i] += op.c;
            break;
        case Op::add_relax:
            for (std::uint64_t i = op.begin; i < op.end; ++i) s.u[op.src][i] += op.k;
            break;
        case Op::fill:
            for (std::uint64_t i = op.begin; i < op.end; ++i) s.d[i] = op.c;
            break;
        case Op::read_d: {
            double sum = 0;
            for (std::uint64_t i = op.begin; i < op.end; ++i) sum += s.d[i];
            s.out[task] = std::bit_cast<std::uint64_t>(sum);
            break;
        }
    }
}

inline std::vector<Op> random_program(std::uint64_t seed, std::size_t tasks, bool relaxed = true) {
    std::mt19937_64 rng(seed);
    std::vector<Op> ops(tasks);
    const std::uint64_t len = ProgramState::kLen;
    std::uniform_int_distribution<int> kind(0, 6);
    for (Op& op : ops) {
        int k = kind(rng);
        if (!relaxed && k == Op::add_relax) k = Op::scale_add;
        op.kind = static_cast<Op::Kind>(k);
        op.src = static_cast<std::uint8_t>(rng() % 3);
        op.dst = static_cast<std::uint8_t>((op.src + 1 + rng() % 2) % 3);
        std::uint64_t a = rng() % len, b = rng() % len;
        if (a > b) std::swap(a, b);
        if (rng() % 4 == 0) {
            a = 0;
            b = len - 1;
        }
        op.begin = a;
        op.end = b + 1;
        op.dbegin = rng() % (len - (op.end - op.begin) + 1);
        op.k = rng() % 1000;
        // Magnitudes from 1e-8 to 1e8: a reordered float sum differs in the last bits.
        op.c = std::ldexp(static_cast<double>(rng() % 1000 + 1), static_cast<int>(rng() % 54) - 27);
        op.cluster = rng() % 5;
        op.cost = static_cast<double>(1 + rng() % 20);
    }
    return ops;
}

inline ProgramState run_serial(const std::vector<Op>& ops) {
    ProgramState s(ops.size());
    for (std::size_t t = 0; t < ops.size(); ++t) apply(ops[t], s, t);
    return s;
}

/// Emits the program into `g`, operating on `state`. `spin` adds busy work to some tasks so that
/// timing varies between tasks.
inline void emit_program(Graph& g, const std::vector<Op>& ops, ProgramState& state, bool clusters = true) {
    DataHandle u[3] = {g.buffer("U0", ProgramState::kLen), g.buffer("U1", ProgramState::kLen),
                       g.buffer("U2", ProgramState::kLen)};
    const DataHandle d = g.buffer("D", ProgramState::kLen);
    for (std::size_t t = 0; t < ops.size(); ++t) {
        const Op& op = ops[t];
        TaskBuilder tb = g.emit("op" + std::to_string(t), [&state, op, t] {
            apply(op, state, t);
            if (t % 7 == 0) {
                volatile std::uint64_t x = 0;
                for (int i = 0; i < 2000; ++i) x = x + i;
            }
        });
        const DataHandle r = u[op.src].sub(op.begin, op.end);
        switch (op.kind) {
            case Op::scale_add: tb.read_write(r); break;
            case Op::copy: tb.read(r).write(u[op.dst].sub(op.dbegin, op.dbegin + (op.end - op.begin))); break;
            case Op::checksum: tb.read(r); break;
            case Op::add_det: tb.accumulate(d.sub(op.begin, op.end)); break;
            case Op::add_relax: tb.accumulate(r, AccumulateOrder::relaxed); break;
            case Op::fill: tb.write(d.sub(op.begin, op.end)); break;
            case Op::read_d: tb.read(d.sub(op.begin, op.end)); break;
        }
        if (clusters && op.cluster != 0) tb.cluster(op.cluster);
        tb.cost(op.cost);
    }
}

}  // namespace settee::runtime::test
