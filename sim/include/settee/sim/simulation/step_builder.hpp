// settee/sim/simulation/step_builder.hpp — what components emit a simulation step into: the
// runtime graph, one typed buffer per state vector, the block split, the step's parameters.
//
// Components never run anything. A force field asked to add its forces emits tasks that say
// what they read and write, in terms of the state vectors' handles:
//
//   const DataHandle x = sb.coord(state, vec::position), f = sb.deriv(state, vec::force);
//   for (std::uint64_t b = 0; b < sb.blocks(n); ++b)
//       sb.graph().emit("plane.addForce", [=](runtime::TaskContext& ctx) {
//           auto xs = ctx.data<const Vec3>(x.block(b, nb)); ...
//       }).read(x.block(b, nb)).accumulate(f.block(b, nb));
//
// Storage is bound after compile (bind()): the vectors are members of their MechanicalObject,
// and a state whose vectors move (a topology change) is rebound, not re-emitted. The time step
// and gravity reach tasks as the run's parameters (StepParams), so changing dt needs neither.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "settee/runtime/compiled_graph.hpp"
#include "settee/runtime/graph.hpp"
#include "settee/sim/core/types.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"

namespace settee::sim {

/// The parameters of one step, read by tasks as ctx.params<const StepParams>().
struct StepParams {
    double dt = 0.01;
    Vec3 gravity{0, -9.81, 0};
};

/// Emission context of one step graph. Single-threaded, as the graph it fills.
class StepBuilder {
public:
    /// `block_size`: elements per block of a per-element task (a state of n points gets
    /// ceil(n / block_size) blocks).
    explicit StepBuilder(runtime::Graph& graph, std::size_t block_size = 256)
        : graph_(&graph), block_size_(block_size), entries_(std::make_shared<Entries>()) {}

    [[nodiscard]] runtime::Graph& graph() noexcept { return *graph_; }

    /// The same builder emitting into `sub`, a sub-graph of this builder's graph
    /// (Graph::subgraph): vectors keep their handles, bindings stay with the root's list.
    [[nodiscard]] StepBuilder on(runtime::Graph& sub) const {
        StepBuilder b = *this;
        b.graph_ = &sub;
        return b;
    }

    /// The same builder for the explicit evaluation of interaction force fields at a node
    /// without a solver (SOFA's AnimateVisitor does the same): the force vector a force field
    /// names, deriv(state, vec::force), is the state's vec::interaction_force instead, zeroed at
    /// its first use in the step. Each solver then adds it into its states' forces
    /// (emit_compute_force), so these forces enter every solve as explicit forces.
    [[nodiscard]] StepBuilder explicit_interactions() const {
        StepBuilder b = *this;
        b.force_target_ = vec::interaction_force;
        return b;
    }

    /// The handle of derivative vector `id` of `state` if something of this step declared it.
    template <class DataTypes>
    [[nodiscard]] std::optional<runtime::DataHandle> find_deriv(const MechanicalObject<DataTypes>& state, int id) const {
        if (const Entry* e = entries_->find(&state, 1, id)) return e->handle;
        return std::nullopt;
    }

    /// A typed buffer over `storage` owned by a component (a solver's scalars, a force field's
    /// scratch), bound with the state vectors; declared on first use, so every call on the same
    /// storage within one step graph returns the same handle (`name` is the first call's).
    template <class T>
    runtime::DataHandle storage(const std::string& name, std::vector<T>& storage) {
        if (const Entry* e = entries_->find(&storage, 2, 0)) return e->handle;
        const runtime::DataHandle h = graph_->buffer<T>(name, storage.size());
        entries_->add({&storage, 2, 0, h, [v = &storage](runtime::CompiledGraph& c, const runtime::DataHandle& handle) {
                           c.bind(handle, *v);
                       }});
        return h;
    }

    /// The handle of coordinate vector `id` of `state` (a typed buffer declared on first use).
    template <class DataTypes>
    runtime::DataHandle coord(MechanicalObject<DataTypes>& state, int id) {
        return vector(&state, 0, id, [&state, id] { return &state.coord(id); },
                      [&state, id] { return qualified(state) + (id == vec::position ? ".x" : ".x0"); });
    }
    /// The handle of derivative vector `id` of `state`.
    /// (vec::force names vec::interaction_force in an explicit_interactions() builder.)
    template <class DataTypes>
    runtime::DataHandle deriv(MechanicalObject<DataTypes>& state, int id) {
        if (id == vec::force) id = force_target_;
        const bool fresh = id == vec::interaction_force && !find_deriv(state, id);
        const runtime::DataHandle h =
            vector(&state, 1, id, [&state, id] { return &state.deriv(id); },
                   [&state, id] { return qualified(state) + "." + MechanicalObject<DataTypes>::deriv_name(id); });
        if (fresh) emit_zero<typename DataTypes::Deriv>(h, qualified(state) + ".reset.fi");
        return h;
    }

    /// Marks `mapping` (any object: the builder does not look into it) as propagated once, at
    /// the start of the step, for the whole step: emit_propagate of the solves then leaves it
    /// out (mechanical_actions.hpp). For the contact points of a force field evaluated before
    /// the solves (simulation.cpp): nothing after that force field reads them, so a solve's
    /// propagations of them were two tasks of work nobody used.
    void propagate_at_step_start(const void* mapping) { entries_->at_start.insert(mapping); }
    [[nodiscard]] bool propagated_at_step_start(const void* mapping) const {
        return entries_->at_start.contains(mapping);
    }

    /// Elements per block of a per-element task.
    [[nodiscard]] std::size_t block_size() const noexcept { return block_size_; }

    /// Blocks of a per-element task over `n` elements (at least 1).
    [[nodiscard]] std::uint64_t blocks(std::size_t n) const noexcept {
        return n == 0 ? 1 : (n + block_size_ - 1) / block_size_;
    }

    /// Binds every vector handed out to its storage in `compiled`.
    void bind(runtime::CompiledGraph& compiled) const;

    /// "/node/path/name" of an object: unique in a scene, used for buffer and task names.
    [[nodiscard]] static const std::string& qualified(const Object& o);

private:
    struct Entry {
        const void* state;
        int kind;
        int id;
        runtime::DataHandle handle;
        std::function<void(runtime::CompiledGraph&, const runtime::DataHandle&)> bind;
    };
    /// The buffers handed out, in declaration order (bind() binds them in it), and an index by
    /// (storage, kind, id): a step graph of chainAll declares thousands, and a linear search
    /// per declaration made emission quadratic.
    struct Entries {
        struct Key {
            const void* state;
            int kind, id;
            bool operator==(const Key&) const = default;
        };
        struct Hash {
            std::size_t operator()(const Key& k) const noexcept {
                return std::hash<const void*>{}(k.state) ^ (static_cast<std::size_t>(k.kind) << 1) ^
                       (static_cast<std::size_t>(k.id) * 0x9e3779b97f4a7c15ull);
            }
        };
        std::vector<Entry> list;
        std::unordered_map<Key, std::size_t, Hash> index;
        std::unordered_set<const void*> at_start;  // propagate_at_step_start's mappings

        [[nodiscard]] const Entry* find(const void* state, int kind, int id) const {
            const auto it = index.find(Key{state, kind, id});
            return it == index.end() ? nullptr : &list[it->second];
        }
        void add(Entry e) {
            index.emplace(Key{e.state, e.kind, e.id}, list.size());
            list.push_back(std::move(e));
        }
    };

    /// One task zeroing the whole buffer `h` (before the tasks that accumulate into it).
    template <class T>
    void emit_zero(const runtime::DataHandle& h, const std::string& name) {
        graph_->emit(name, [h](runtime::TaskContext& ctx) {
                  for (T& x : ctx.data<T>(h)) {
                      if constexpr (std::is_same_v<T, Vec3>) x.setZero();
                      else x = T{};  // RigidDeriv's members start at zero
                  }
              })
            .write(h)
            .category("vector");
    }

    /// The handle of a state's vector, declared on first use. `name` makes the buffer's name,
    /// called only then: most calls find the vector (a pair of collision models asks for both
    /// states' positions), and a qualified name walks the node path and allocates.
    template <class Get, class Name>
    runtime::DataHandle vector(const void* state, int kind, int id, Get get, Name name) {
        if (const Entry* e = entries_->find(state, kind, id)) return e->handle;
        auto* v = get();
        using Element = typename std::remove_reference_t<decltype(*v)>::value_type;
        const runtime::DataHandle h = graph_->buffer<Element>(name(), std::max<std::size_t>(v->size(), 1));
        entries_->add({state, kind, id, h, [v](runtime::CompiledGraph& c, const runtime::DataHandle& handle) {
                           c.bind(handle, *v);
                       }});
        return h;
    }

    runtime::Graph* graph_;
    std::size_t block_size_;
    int force_target_ = vec::force;  // what deriv(state, vec::force) names (explicit_interactions)
    std::shared_ptr<Entries> entries_;  // shared by the builders of one step graph
};

}  // namespace settee::sim
