// The conjugate gradient emitter (conjugate_gradient.hpp).
#include "solver/conjugate_gradient.hpp"

#include <cmath>
#include <type_traits>
#include <variant>

#include "settee/sim/core/node.hpp"
#include "settee/sim/simulation/mechanical_actions.hpp"

namespace settee::sim::detail {

runtime::ScalarReduction<double> emit_dot(StepBuilder& sb, const SolveScope& scope, const std::string& name, int a, int b) {
    const std::vector<StateBlock> pieces = state_blocks(sb, scope);
    runtime::ScalarReduction<double> red(sb.graph(), name, static_cast<std::uint32_t>(pieces.size()));
    for (std::uint32_t k = 0; k < pieces.size(); ++k) {
        const StateBlock& pc = pieces[k];
        std::visit(
            [&](auto* s) {
                using Deriv = typename std::remove_pointer_t<decltype(s)>::Deriv;
                const runtime::DataHandle ah = sb.deriv(*s, a).block(pc.block, pc.blocks);
                const runtime::DataHandle bh = sb.deriv(*s, b).block(pc.block, pc.blocks);
                runtime::TaskBuilder t = red.partial(name, k, [ah, bh](runtime::TaskContext& ctx) {
                    const auto as = ctx.data<const Deriv>(ah);
                    const auto bs = ctx.data<const Deriv>(bh);
                    double sum = 0;
                    for (std::size_t i = 0; i < as.size(); ++i) sum += dot(as[i], bs[i]);
                    return sum;
                });
                t.read(ah).category("vector");
                if (a != b) t.read(bh);
            },
            pc.state);
    }
    red.finish();
    return red;
}

std::size_t emit_cg(StepBuilder& sb, const SolveScope& scope, const CGLinearSolver& params, const std::string& base,
                    std::vector<CgState>& storage, const CgProduct& product) {
    const unsigned max_iterations = *params.iterations;
    const double tolerance = *params.tolerance, threshold = *params.threshold;
    const runtime::DataHandle cg = sb.storage(base + ".cg", storage);
    CgState* state = storage.data();

    // x = 0, p = 0; the scalars from |b|^2. Only on the states a product visits: a mapped state
    // nothing acts on (ProductScope: a contact state of an explicit contact force field, a
    // surface without contacts) has its x and p read by no task, so zeroing them was work only.
    const ProductScope visited = product_scope(scope);
    emit_reset(sb, visited, vec::dx);
    emit_reset(sb, visited, kCgP);
    const runtime::ScalarReduction<double> bb = emit_dot(sb, scope, base + ".b.b", kCgR, kCgR);
    sb.graph()
        .emit(base + ".cg.start", [bb, state] {
            *state = CgState{};
            state->rho = state->normb2 = bb.value();
        })
        .read(bb.result())
        .write(cg)
        .category("solver");

    // One iteration as a sub-graph on the caller's buffers.
    runtime::Graph body = sb.graph().subgraph(base + ".cg.iteration");
    StepBuilder bs = sb.on(body);
    for (const StateBlock& pc : state_blocks(bs, scope))
        std::visit(
            [&](auto* s) {
                using Deriv = typename std::remove_pointer_t<decltype(s)>::Deriv;
                const runtime::DataHandle rh = bs.deriv(*s, kCgR).block(pc.block, pc.blocks);
                const runtime::DataHandle ph = bs.deriv(*s, kCgP).block(pc.block, pc.blocks);
                body.emit(base + ".cg.p", [rh, ph, state](runtime::TaskContext& ctx) {
                        const double beta = state->beta;
                        const auto rs = ctx.data<const Deriv>(rh);
                        const auto ps = ctx.data<Deriv>(ph);
                        for (std::size_t i = 0; i < ps.size(); ++i) ps[i] = rs[i] + beta * ps[i];
                    })
                    .read(cg)
                    .read(rh)
                    .read_write(ph)
                    .category("vector");
            },
            pc.state);
    product(bs, kCgP, kCgQ);
    const runtime::ScalarReduction<double> pq = emit_dot(bs, scope, base + ".p.q", kCgP, kCgQ);
    body.emit(base + ".cg.alpha", [pq, state, threshold] {
            const double den = pq.value();
            if (std::abs(den) < threshold) {
                state->stop = true;
                state->alpha = 0;
            } else {
                state->alpha = state->rho / den;
            }
        })
        .read(pq.result())
        .read_write(cg)
        .category("solver");
    for (const StateBlock& pc : state_blocks(bs, scope))
        std::visit(
            [&](auto* s) {
                using Deriv = typename std::remove_pointer_t<decltype(s)>::Deriv;
                const runtime::DataHandle xh = bs.deriv(*s, vec::dx).block(pc.block, pc.blocks);
                const runtime::DataHandle rh = bs.deriv(*s, kCgR).block(pc.block, pc.blocks);
                const runtime::DataHandle ph = bs.deriv(*s, kCgP).block(pc.block, pc.blocks);
                const runtime::DataHandle qh = bs.deriv(*s, kCgQ).block(pc.block, pc.blocks);
                body.emit(base + ".cg.update", [xh, rh, ph, qh, state](runtime::TaskContext& ctx) {
                        if (state->stop) return;
                        const double a = state->alpha;
                        const auto xs = ctx.data<Deriv>(xh);
                        const auto rs = ctx.data<Deriv>(rh);
                        const auto ps = ctx.data<const Deriv>(ph);
                        const auto qs = ctx.data<const Deriv>(qh);
                        for (std::size_t i = 0; i < xs.size(); ++i) {
                            xs[i] += a * ps[i];
                            rs[i] -= a * qs[i];
                        }
                    })
                    .read(cg)
                    .read(ph)
                    .read(qh)
                    .read_write(xh)
                    .read_write(rh)
                    .category("vector");
            },
            pc.state);
    const runtime::ScalarReduction<double> rr = emit_dot(bs, scope, base + ".r.r", kCgR, kCgR);
    body.emit(base + ".cg.end", [rr, state] {
            ++state->iterations;
            if (state->stop) return;
            state->rho_old = state->rho;
            state->rho = rr.value();
            state->beta = state->rho_old != 0 ? state->rho / state->rho_old : 0;
        })
        .read(rr.result())
        .read_write(cg)
        .category("solver");
    const std::size_t body_tasks = body.task_count();
    sb.graph().emit_loop(base + ".cg", std::move(body), [state, max_iterations, tolerance] {
        const CgState& c = *state;
        if (c.stop) return false;            // p^T A p below the threshold
        if (c.iterations == 0) return true;  // SOFA checks the residual from the second iteration on
        if (c.iterations >= max_iterations) return false;
        return c.normb2 > 0 && std::sqrt(c.rho / c.normb2) > tolerance;
    });
    return body_tasks;
}

}  // namespace settee::sim::detail
