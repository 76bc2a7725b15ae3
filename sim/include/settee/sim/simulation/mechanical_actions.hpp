// settee/sim/simulation/mechanical_actions.hpp — the talk's mechanical actions over the subtree
// of a solver's node, as emitters: each visits the subtree top-down (depth first, a node's
// objects in element order before its children) and emits the tasks of the components it meets.
// Solvers compose them into a step (EulerExplicitSolver, EulerImplicitSolver).
//
// A solve's scope (SolveScope) is usually one solver's node; for an integration group (objects
// in contact, merged under one implicit solver for a step: simulation.hpp) it is several
// subtrees visited one after the other, plus the interaction force fields that join them (those
// live at a node without a solver, outside every subtree). An action over a scope visits its
// subtrees in order, then those force fields: collect<ForceField> meets them last.
//
// Vector operations run on states of both templates (Vec3d points, Rigid3d frames): a rigid
// state's derivatives are added and scaled as 6-vectors, and its coordinates move by the
// rigid rule of types.hpp (x += h v).
#pragma once

#include <memory>
#include <utility>
#include <variant>
#include <vector>

#include "settee/sim/mechanics/behavior.hpp"
#include "settee/sim/simulation/step_builder.hpp"

namespace settee::sim {

class Node;

/// What one solve integrates: the subtrees of `roots`, in order, and `interactions`, force
/// fields outside them that act on their states. A node converts to the scope of its subtree.
struct SolveScope {
    SolveScope(Node& node) : roots{&node} {}  // NOLINT(google-explicit-constructor): a node is a scope
    SolveScope(std::vector<Node*> nodes, std::vector<ForceField*> joining)
        : roots(std::move(nodes)), interactions(std::move(joining)) {}

    std::vector<Node*> roots;
    std::vector<ForceField*> interactions;

    /// collect<T>(scope)'s results, filled on first use and shared by copies: one solve's
    /// emission visits its scope dozens of times (every action, every CG product), and each
    /// visit walked the subtrees with a dynamic_cast per object (a fifth of emitting chainAll's
    /// solves). The scene does not change while a solve is emitted; a scope is made for that.
    struct Collected;
    mutable std::shared_ptr<Collected> collected;
};

/// Every object of type T in `node`'s subtree, in visiting order.
template <class T>
std::vector<T*> collect(Node& node);
/// Every object of type T in the scope: its subtrees in order, then its interaction force
/// fields that are T.
template <class T>
std::vector<T*> collect(const SolveScope& scope);

/// A mechanical state of either template.
using StateRef = std::variant<MechanicalObject<Vec3Types>*, MechanicalObject<Rigid3Types>*>;
/// `s` as a StateRef; throws std::invalid_argument for a state of another template.
StateRef state_ref(BaseMechanicalState& s);

/// The states of the scope, mapped ones included, in visiting order.
std::vector<StateRef> states(const SolveScope& scope);
/// The states of the scope that no mapping outputs: the ones a solver integrates.
std::vector<StateRef> independent_states(const SolveScope& scope);

/// v = 0 for derivative vector `id` of every state, mapped ones included (per block).
void emit_reset(StepBuilder& sb, const SolveScope& scope, int id);
/// PropagatePositionAndVelocity: every mapping, top-down, sets its output's x and v (but those
/// the step propagates once at its start: StepBuilder::propagate_at_step_start).
void emit_propagate(StepBuilder& sb, const SolveScope& scope);
/// Derivative vector `id` carried down: every mapping, top-down, out = J in.
void emit_propagate_deriv(StepBuilder& sb, const SolveScope& scope, int id);
/// Derivative vector `id` carried up: every mapping, bottom-up, in += J^T out.
void emit_accumulate_up(StepBuilder& sb, const SolveScope& scope, int id);
/// ComputeForce: every force field and mass of the subtree adds into f, then mapped states'
/// forces go up through their mappings.
void emit_compute_force(StepBuilder& sb, const SolveScope& scope);
/// AccFromF: every mass turns f into vector `acc` (a mass on a mapped state is an error).
void emit_acc_from_f(StepBuilder& sb, const SolveScope& scope, int force, int acc);
/// Projection of derivative vector `id` by every projective constraint.
void emit_project(StepBuilder& sb, const SolveScope& scope, int id);
/// y += k x for two derivative vectors of every independent state, k = `factor` at the run's dt.
void emit_deriv_peq(StepBuilder& sb, const SolveScope& scope, int y, int x, StepFactor factor);
/// x += k v (positions from a derivative vector) of every independent state.
void emit_coord_peq(StepBuilder& sb, const SolveScope& scope, int x, int v, StepFactor factor);
/// The (state, block) pieces of the subtree's independent states, in visiting order: what
/// dot products over all of them are split into.
struct StateBlock {
    StateRef state;
    std::uint64_t block, blocks;
};
std::vector<StateBlock> state_blocks(StepBuilder& sb, const SolveScope& scope);

/// What a CG product q = A p visits (the mappings and states of emit_reset, emit_propagate_deriv
/// and emit_accumulate_up below): every state and mapping of the scope except the mapped states
/// nothing of the scope acts on (no force field, mass or projective constraint, per acts_on) and
/// the mappings into them, unless such a state feeds a mapping that is kept. In chainAll most
/// collision surfaces have no contact in a given step, and their mapping's J p and J^T q were
/// about 5% of the step (100 CG iterations per step).
///
/// Skipping them keeps the bits. A skipped mapping would add J^T q_out with q_out reset to +0
/// and nothing added: each parent component gets a sum of products with +0, a signed zero, and
/// x + (+-0) is x for every x but -0. A product's q never holds -0: it starts at +0 (the reset)
/// and only receives additions, and a sum starting at +0 is -0 only if every addend is -0.
struct ProductScope {
    std::vector<Mapping*> mappings;  ///< in visiting order
    std::vector<StateRef> states;    ///< in visiting order
};
ProductScope product_scope(const SolveScope& scope);
/// emit_reset, emit_propagate_deriv and emit_accumulate_up on a ProductScope.
void emit_reset(StepBuilder& sb, const ProductScope& scope, int id);
void emit_propagate_deriv(StepBuilder& sb, const ProductScope& scope, int id);
void emit_accumulate_up(StepBuilder& sb, const ProductScope& scope, int id);

}  // namespace settee::sim
