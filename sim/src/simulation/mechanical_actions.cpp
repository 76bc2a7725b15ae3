// Mechanical actions (mechanical_actions.hpp).
#include "settee/sim/simulation/mechanical_actions.hpp"

#include <algorithm>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "settee/sim/core/node.hpp"

namespace settee::sim {

template <class T>
std::vector<T*> collect(Node& node) {
    std::vector<T*> out;
    std::vector<Node*> stack{&node};
    while (!stack.empty()) {
        Node* n = stack.back();
        stack.pop_back();
        for (Object* o : n->objects())
            if (auto* t = dynamic_cast<T*>(o)) out.push_back(t);
        const auto kids = n->children();
        for (auto it = kids.rbegin(); it != kids.rend(); ++it) stack.push_back(*it);
    }
    return out;
}

namespace {

template <class T>
std::vector<T*> collect_uncached(const SolveScope& scope) {
    std::vector<T*> out;
    for (Node* root : scope.roots) {
        std::vector<T*> part = collect<T>(*root);
        out.insert(out.end(), part.begin(), part.end());
    }
    for (ForceField* f : scope.interactions)
        if (auto* t = dynamic_cast<T*>(f)) out.push_back(t);
    return out;
}

template <class T>
std::optional<std::vector<T*>>& slot(SolveScope::Collected& c);

}  // namespace

struct SolveScope::Collected {
    std::optional<std::vector<ForceField*>> force_fields;
    std::optional<std::vector<Mass*>> masses;
    std::optional<std::vector<ProjectiveConstraint*>> constraints;
    std::optional<std::vector<BaseMechanicalState*>> states;
    std::optional<std::vector<Mapping*>> mappings;
    std::optional<std::vector<StateRef>> independent;  ///< independent_states(): a dozen uses per solve
};

namespace {

template <>
std::optional<std::vector<ForceField*>>& slot<ForceField>(SolveScope::Collected& c) { return c.force_fields; }
template <>
std::optional<std::vector<Mass*>>& slot<Mass>(SolveScope::Collected& c) { return c.masses; }
template <>
std::optional<std::vector<ProjectiveConstraint*>>& slot<ProjectiveConstraint>(SolveScope::Collected& c) {
    return c.constraints;
}
template <>
std::optional<std::vector<BaseMechanicalState*>>& slot<BaseMechanicalState>(SolveScope::Collected& c) {
    return c.states;
}
template <>
std::optional<std::vector<Mapping*>>& slot<Mapping>(SolveScope::Collected& c) { return c.mappings; }

}  // namespace

template <class T>
std::vector<T*> collect(const SolveScope& scope) {
    if (!scope.collected) scope.collected = std::make_shared<SolveScope::Collected>();
    std::optional<std::vector<T*>>& cached = slot<T>(*scope.collected);
    if (!cached) cached = collect_uncached<T>(scope);
    return *cached;
}

template std::vector<ForceField*> collect<ForceField>(Node&);
template std::vector<Mass*> collect<Mass>(Node&);
template std::vector<ProjectiveConstraint*> collect<ProjectiveConstraint>(Node&);
template std::vector<OdeSolver*> collect<OdeSolver>(Node&);
template std::vector<BaseMechanicalState*> collect<BaseMechanicalState>(Node&);
template std::vector<MechanicalObject<Vec3Types>*> collect<MechanicalObject<Vec3Types>>(Node&);
template std::vector<MechanicalObject<Rigid3Types>*> collect<MechanicalObject<Rigid3Types>>(Node&);
template std::vector<Mapping*> collect<Mapping>(Node&);
template std::vector<ForceField*> collect<ForceField>(const SolveScope&);
template std::vector<Mass*> collect<Mass>(const SolveScope&);
template std::vector<ProjectiveConstraint*> collect<ProjectiveConstraint>(const SolveScope&);
template std::vector<BaseMechanicalState*> collect<BaseMechanicalState>(const SolveScope&);
template std::vector<Mapping*> collect<Mapping>(const SolveScope&);

StateRef state_ref(BaseMechanicalState& s) {
    if (auto* v = dynamic_cast<MechanicalObject<Vec3Types>*>(&s)) return v;
    if (auto* r = dynamic_cast<MechanicalObject<Rigid3Types>*>(&s)) return r;
    throw std::invalid_argument(s.label() + ": a state of template " + std::string(s.template_name()) +
                                " is not supported by the mechanical actions");
}

std::vector<StateRef> states(const SolveScope& scope) {
    std::vector<StateRef> out;
    for (BaseMechanicalState* s : collect<BaseMechanicalState>(scope)) out.push_back(state_ref(*s));
    return out;
}

namespace {

template <class Y, class X>
void emit_peq_blocks(StepBuilder& sb, const BaseMechanicalState& s, const runtime::DataHandle& yh,
                     const runtime::DataHandle& xh, const std::string& name, StepFactor factor);

bool is_mapped(const BaseMechanicalState& s, const std::vector<Mapping*>& mappings) {
    for (const Mapping* m : mappings)
        if (&m->output() == &s) return true;
    return false;
}

}  // namespace

std::vector<StateRef> independent_states(const SolveScope& scope) {
    if (!scope.collected) scope.collected = std::make_shared<SolveScope::Collected>();
    std::optional<std::vector<StateRef>>& cached = scope.collected->independent;
    if (!cached) {
        const std::vector<Mapping*> maps = collect<Mapping>(scope);
        std::vector<StateRef> out;
        for (BaseMechanicalState* s : collect<BaseMechanicalState>(scope))
            if (!is_mapped(*s, maps)) out.push_back(state_ref(*s));
        cached = std::move(out);
    }
    return *cached;
}

void emit_propagate(StepBuilder& sb, const SolveScope& scope) {
    for (Mapping* m : collect<Mapping>(scope))
        if (!sb.propagated_at_step_start(m)) m->emit_apply(sb);
}

void emit_propagate_deriv(StepBuilder& sb, const SolveScope& scope, int id) {
    for (Mapping* m : collect<Mapping>(scope)) m->emit_apply_j(sb, id);
}

void emit_accumulate_up(StepBuilder& sb, const SolveScope& scope, int id) {
    const std::vector<Mapping*> maps = collect<Mapping>(scope);
    for (auto it = maps.rbegin(); it != maps.rend(); ++it) (*it)->emit_apply_jt(sb, id);
}

namespace {

void emit_reset_states(StepBuilder& sb, const std::vector<StateRef>& rs, int id);

}  // namespace

ProductScope product_scope(const SolveScope& scope) {
    const std::vector<Mapping*> maps = collect<Mapping>(scope);
    const std::vector<ForceField*> ffs = collect<ForceField>(scope);
    const std::vector<ProjectiveConstraint*> pcs = collect<ProjectiveConstraint>(scope);
    const auto acted_on = [&](const BaseMechanicalState& s) {
        for (const ForceField* f : ffs)
            if (f->acts_on(s)) return true;
        for (const ProjectiveConstraint* c : pcs)
            if (c->acts_on(s)) return true;
        return false;
    };
    std::vector<bool> keep(maps.size());
    for (std::size_t i = 0; i < maps.size(); ++i) keep[i] = acted_on(maps[i]->output());
    // A kept mapping needs its input's vectors: keep what maps into it (chains), to a fixpoint.
    for (bool changed = true; changed;) {
        changed = false;
        for (std::size_t i = 0; i < maps.size(); ++i)
            if (keep[i])
                for (std::size_t j = 0; j < maps.size(); ++j)
                    if (!keep[j] && &maps[j]->output() == &maps[i]->input()) keep[j] = changed = true;
    }
    ProductScope out;
    std::vector<const BaseMechanicalState*> skipped;
    for (std::size_t i = 0; i < maps.size(); ++i) {
        if (keep[i])
            out.mappings.push_back(maps[i]);
        else
            skipped.push_back(&maps[i]->output());
    }
    for (BaseMechanicalState* s : collect<BaseMechanicalState>(scope))
        if (std::find(skipped.begin(), skipped.end(), s) == skipped.end()) out.states.push_back(state_ref(*s));
    return out;
}

void emit_reset(StepBuilder& sb, const ProductScope& scope, int id) { emit_reset_states(sb, scope.states, id); }

void emit_propagate_deriv(StepBuilder& sb, const ProductScope& scope, int id) {
    for (Mapping* m : scope.mappings) m->emit_apply_j(sb, id);
}

void emit_accumulate_up(StepBuilder& sb, const ProductScope& scope, int id) {
    for (auto it = scope.mappings.rbegin(); it != scope.mappings.rend(); ++it) (*it)->emit_apply_jt(sb, id);
}

void emit_reset(StepBuilder& sb, const SolveScope& scope, int id) { emit_reset_states(sb, states(scope), id); }

namespace {

void emit_reset_states(StepBuilder& sb, const std::vector<StateRef>& rs, int id) {
    for (const StateRef& r : rs)
        std::visit(
            [&](auto* s) {
                using Deriv = typename std::remove_pointer_t<decltype(s)>::Deriv;
                const runtime::DataHandle v = sb.deriv(*s, id);
                const std::uint64_t nb = sb.blocks(s->size());
                const std::string name = StepBuilder::qualified(*s) + ".reset." + s->deriv_name(id);
                for (std::uint64_t b = 0; b < nb; ++b) {
                    const runtime::DataHandle vb = v.block(b, nb);
                    sb.graph()
                        .emit(name, [vb](runtime::TaskContext& ctx) {
                            for (Deriv& x : ctx.data<Deriv>(vb)) x = zero_value<Deriv>();
                        })
                        .write(vb)
                        .category("vector");
                }
            },
            r);
}

}  // namespace

void emit_compute_force(StepBuilder& sb, const SolveScope& scope) {
    for (ForceField* f : collect<ForceField>(scope)) f->emit_add_force(sb);
    // Forces of interaction force fields evaluated at solver-less nodes (explicit_interactions),
    // on mapped states too: they go up with the rest.
    for (const StateRef& r : states(scope))
        std::visit(
            [&](auto* s) {
                using Deriv = typename std::remove_pointer_t<decltype(s)>::Deriv;
                if (const std::optional<runtime::DataHandle> fi = sb.find_deriv(*s, vec::interaction_force))
                    emit_peq_blocks<Deriv, Deriv>(sb, *s, sb.deriv(*s, vec::force), *fi,
                                                  StepBuilder::qualified(*s) + ".addInteractionForce", StepFactor{1, 0, 0});
            },
            r);
    emit_accumulate_up(sb, scope, vec::force);
}

void emit_acc_from_f(StepBuilder& sb, const SolveScope& scope, int force, int acc) {
    const std::vector<Mapping*> maps = collect<Mapping>(scope);
    for (Mass* m : collect<Mass>(scope)) {
        if (is_mapped(m->mass_state(), maps)) throw m->error("a mass on a mapped state is not supported yet");
        m->emit_acc_from_f(sb, force, acc);
    }
}

void emit_project(StepBuilder& sb, const SolveScope& scope, int id) {
    for (ProjectiveConstraint* c : collect<ProjectiveConstraint>(scope)) c->emit_project(sb, id);
}

namespace {

/// y += k x per block of one state, k = `factor` at the run's dt: Y is the state's Deriv (a
/// derivative vector) or its Coord (positions moved by a velocity), X its Deriv.
template <class Y, class X>
void emit_peq_blocks(StepBuilder& sb, const BaseMechanicalState& s, const runtime::DataHandle& yh,
                     const runtime::DataHandle& xh, const std::string& name, StepFactor factor) {
    const std::uint64_t nb = sb.blocks(s.size());
    for (std::uint64_t b = 0; b < nb; ++b) {
        const runtime::DataHandle yb = yh.block(b, nb), xb = xh.block(b, nb);
        sb.graph()
            .emit(name, [yb, xb, factor](runtime::TaskContext& ctx) {
                const double h = factor.at(ctx.params<const StepParams>().dt);
                const auto ys = ctx.data<Y>(yb);
                const auto xs = ctx.data<const X>(xb);
                for (std::size_t i = 0; i < ys.size(); ++i) ys[i] += h * xs[i];
            })
            .read(xb)
            .read_write(yb)
            .category("vector");
    }
}

}  // namespace

void emit_deriv_peq(StepBuilder& sb, const SolveScope& scope, int y, int x, StepFactor factor) {
    for (const StateRef& r : independent_states(scope))
        std::visit(
            [&](auto* s) {
                using Deriv = typename std::remove_pointer_t<decltype(s)>::Deriv;
                const runtime::DataHandle yh = sb.deriv(*s, y), xh = sb.deriv(*s, x);  // declared in this order
                emit_peq_blocks<Deriv, Deriv>(sb, *s, yh, xh, StepBuilder::qualified(*s) + ".peq", factor);
            },
            r);
}

void emit_coord_peq(StepBuilder& sb, const SolveScope& scope, int x, int v, StepFactor factor) {
    for (const StateRef& r : independent_states(scope))
        std::visit(
            [&](auto* s) {
                using State = std::remove_pointer_t<decltype(s)>;
                const runtime::DataHandle xh = sb.coord(*s, x), vh = sb.deriv(*s, v);
                emit_peq_blocks<typename State::Coord, typename State::Deriv>(
                    sb, *s, xh, vh, StepBuilder::qualified(*s) + ".integrate", factor);
            },
            r);
}

std::vector<StateBlock> state_blocks(StepBuilder& sb, const SolveScope& scope) {
    std::vector<StateBlock> out;
    for (const StateRef& r : independent_states(scope)) {
        const std::uint64_t nb = std::visit([&](auto* s) { return sb.blocks(s->size()); }, r);
        for (std::uint64_t b = 0; b < nb; ++b) out.push_back({r, b, nb});
    }
    return out;
}

}  // namespace settee::sim
