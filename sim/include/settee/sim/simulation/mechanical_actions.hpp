// settee/sim/simulation/mechanical_actions.hpp — the talk's mechanical actions over the subtree
// of a solver's node, as emitters: each visits the subtree top-down (depth first, a node's
// objects in element order before its children) and emits the tasks of the components it meets.
// Solvers compose them into a step (EulerExplicitSolver, EulerImplicitSolver).
#pragma once

#include <vector>

#include "settee/sim/mechanics/behavior.hpp"
#include "settee/sim/simulation/step_builder.hpp"

namespace settee::sim {

class Node;

/// Every object of type T in `node`'s subtree, in visiting order.
template <class T>
std::vector<T*> collect(Node& node);

/// Vec3 states of the subtree, mapped ones included.
std::vector<MechanicalObject<Vec3Types>*> vec3_states(Node& node);
/// Vec3 states of the subtree that no mapping outputs: the ones a solver integrates.
std::vector<MechanicalObject<Vec3Types>*> independent_vec3_states(Node& node);

/// v = 0 for derivative vector `id` of every state, mapped ones included (per block).
void emit_reset(StepBuilder& sb, Node& node, int id);
/// PropagatePositionAndVelocity: every mapping, top-down, sets its output's x and v.
void emit_propagate(StepBuilder& sb, Node& node);
/// Derivative vector `id` carried down: every mapping, top-down, out = J in.
void emit_propagate_deriv(StepBuilder& sb, Node& node, int id);
/// Derivative vector `id` carried up: every mapping, bottom-up, in += J^T out.
void emit_accumulate_up(StepBuilder& sb, Node& node, int id);
/// ComputeForce: every force field and mass of the subtree adds into f, then mapped states'
/// forces go up through their mappings.
void emit_compute_force(StepBuilder& sb, Node& node);
/// AccFromF: every mass turns f into vector `acc` (a mass on a mapped state is an error).
void emit_acc_from_f(StepBuilder& sb, Node& node, int force, int acc);
/// Projection of derivative vector `id` by every projective constraint.
void emit_project(StepBuilder& sb, Node& node, int id);
/// y += k x for two derivative vectors of every independent state, k = `factor` at the run's dt.
void emit_deriv_peq(StepBuilder& sb, Node& node, int y, int x, StepFactor factor);
/// x += k v (positions from a derivative vector) of every independent state.
void emit_coord_peq(StepBuilder& sb, Node& node, int x, int v, StepFactor factor);
/// The (state, block) pieces of the subtree's independent Vec3 states, in visiting order: what
/// dot products over all of them are split into.
struct StateBlock {
    MechanicalObject<Vec3Types>* state;
    std::uint64_t block, blocks;
};
std::vector<StateBlock> state_blocks(StepBuilder& sb, Node& node);

}  // namespace settee::sim
