// settee/sim/mechanics/behavior.hpp — the roles components play in a step, as interfaces the
// mechanical actions call: force fields and masses add forces, masses turn forces into
// accelerations, projective constraints filter vectors, ODE solvers emit a whole solve.
//
// Each call emits tasks into the StepBuilder (step_builder.hpp); nothing runs during emission.
#pragma once

#include "settee/sim/core/object.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/simulation/step_builder.hpp"

namespace settee::sim {

class Node;
struct SolveScope;

/// A coefficient that depends on the step's h = dt: c0 + c1 h + c2 h^2 (implicit solvers scale
/// stiffness and mass terms by such factors; the run's dt is only known when tasks run).
struct StepFactor {
    double c0 = 0, c1 = 0, c2 = 0;
    [[nodiscard]] double at(double h) const noexcept { return c0 + (c1 + c2 * h) * h; }
};

/// Adds forces into the force vector of its state(s): f += f(x, v).
class ForceField : public Object {
public:
    /// Emits the tasks of addForce: read x and v, accumulate into f (vec::force).
    virtual void emit_add_force(StepBuilder& sb) = 0;
    /// Emits addDForce: df += k K dx with K = df/dx at the current positions and k =
    /// `k_factor` at the run's dt (derivative vectors `dx`, `df`). The default adds nothing
    /// (a force that does not depend on positions).
    virtual void emit_add_dforce(StepBuilder& sb, int dx, int df, StepFactor k_factor);
    /// Whether this force field may add into a vector of `s` (a CG product skips the mapped
    /// states nothing acts on: mechanical_actions.hpp, ProductScope). The default, true for
    /// every state, is always correct; a force field that knows its states says so.
    [[nodiscard]] virtual bool acts_on(const BaseMechanicalState& s) const;
};

/// A mass: its addForce adds gravity (f += m g, as SOFA's masses do); acc_from_f computes
/// a = M^-1 f; add_mdx is df += m M dx.
class Mass : public ForceField {
public:
    /// Emits a(vector `acc`) = M^-1 f(vector `force`) for its state.
    virtual void emit_acc_from_f(StepBuilder& sb, int force, int acc) = 0;
    /// Emits df += m M dx, m = `m_factor` at the run's dt.
    virtual void emit_add_mdx(StepBuilder& sb, int dx, int df, StepFactor m_factor) = 0;
    /// The state this mass weighs.
    [[nodiscard]] virtual const BaseMechanicalState& mass_state() const = 0;
    [[nodiscard]] bool acts_on(const BaseMechanicalState& s) const override { return &s == &mass_state(); }
};

/// Filters a derivative vector of its state (a fixed point's acceleration, velocity and dx are
/// zero).
class ProjectiveConstraint : public Object {
public:
    /// Emits the projection of derivative vector `id`.
    virtual void emit_project(StepBuilder& sb, int id) = 0;
    /// Whether this constraint may write a vector of `s` (as ForceField::acts_on; true by default).
    [[nodiscard]] virtual bool acts_on(const BaseMechanicalState& s) const;
};

/// Integrates the states of its node's subtree (or of an integration group) over one step.
class OdeSolver : public Object {
public:
    /// Emits one step of `scope`: the solver's node, or an integration group it leads.
    virtual void emit_solve(StepBuilder& sb, const SolveScope& scope) = 0;
};

/// Links a state (input) to another (output) whose positions follow it: x_out = J(x_in), and
/// carries derivatives down (v, dx: out = J in) and forces up (in += J^T out). The output is a
/// "mapped" state: solvers integrate only the states that no mapping outputs.
class Mapping : public Object {
public:
    [[nodiscard]] int init_priority() const noexcept override { return -1; }
    [[nodiscard]] virtual BaseMechanicalState& input() const = 0;
    [[nodiscard]] virtual BaseMechanicalState& output() const = 0;
    /// Emits x_out = J(x_in) and v_out = J v_in.
    virtual void emit_apply(StepBuilder& sb) = 0;
    /// Emits out.deriv(id) = J in.deriv(id).
    virtual void emit_apply_j(StepBuilder& sb, int id) = 0;
    /// Emits in.deriv(id) += J^T out.deriv(id).
    virtual void emit_apply_jt(StepBuilder& sb, int id) = 0;
};

/// The Vec3 state of `o`'s node: throws o's SceneError when there is none.
MechanicalObject<Vec3Types>& vec3_state_of(const Object& o);
/// The Rigid3 state of `o`'s node: throws o's SceneError when there is none.
MechanicalObject<Rigid3Types>& rigid3_state_of(const Object& o);

}  // namespace settee::sim
