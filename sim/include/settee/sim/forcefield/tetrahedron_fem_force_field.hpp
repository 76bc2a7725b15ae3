// settee/sim/forcefield/tetrahedron_fem_force_field.hpp — TetrahedronFEMForceField: linear
// tetrahedra (SOFA's `small`) and their corotational variants (`large`, `polar`).
//
// Per element e with nodes a b c d, rest positions p0 and positions p:
//
//   K_e = V B^T D B            V the rest volume, B the 6x12 strain-displacement matrix of the
//                              element's frame, D the isotropic material matrix (E, nu), strains
//                              in Voigt order xx yy zz xy yz zx with engineering shears
//   f_e = R^T K_e (q0 - R p)   R the element's rotation (world -> element frame), q0 = R0 p0
//                              the rest shape in its own frame (R0: the rotation at rest)
//
// The rotation follows SOFA's conventions exactly, since its trajectories are the reference:
//   small  R = I (q0 = p0, displacements taken relative to node a).
//   large  the frame of the first edge and face: rows x = (b - a)/|b - a|, z = x cross (c - a)
//          normalised, y = z cross x; positions relative to node a, and only the components a
//          frame of that shape can have (b on the x axis, c in the xy plane) enter the
//          displacement.
//   polar  R = the orthogonal factor of the polar decomposition of the matrix whose rows are
//          b - a, c - a, d - a (absolute positions, rotated).
// B is built from (6 V) times the gradients of the shape functions and D is divided by 36 V, as
// in SOFA. With `updateStiffnessMatrix` (polar only, as SOFA does a full update there) each addForce
// rebuilds B from the rotated deformed element, so both the force and the later addDForce use it.
//
// addDForce: df += k (-R^T K_e R) dx with R and B of the last addForce, SOFA's matrix-free
// product inside the conjugate gradient. That R and B per element (a Frame) are this object's
// state: a buffer written by addForce's tasks and read by addDForce's, declared to the step graph
// (StepBuilder::storage), so the order between them is the runtime's, not a hidden capture.
//
// Tasks: as the springs (spring_tasks.hpp), a scatter turned into a gather. Per block of
// elements, each element's four nodal forces into a scratch vector (and its Frame); per block of
// points, the gather of the incident element corners in increasing (element, corner) order, the
// order of the serial loop `for e: for corner: f[node] += F`. So every point receives the same
// additions in the same order for any block size, worker count and strategy: the bits are the
// serial loop's. One block of everything emits that serial loop as one task.
//
// Layout: what addDForce reads per element (R, B, the material terms, the nodes) is stored two
// elements side by side (Lanes), each value of element 2 p next to the same value of element
// 2 p + 1, and pair_dforce computes both at once. Each of its steps is element_dforce's step
// with the same operands in the same order (it spells out the order Eigen's 3x3 products use),
// so the bits are element_dforce's; the gain is that a compiler turns every step into one
// two-wide instruction (SSE2 is x86-64's baseline) instead of shuffling within one element.
// Element blocks start at even elements so that no two tasks write one pair. addDForce runs in
// every CG iteration and was about a third of Demos/chainAll.scn's step; the pair kernel takes
// it from about 33 to 15 ns per element on the development VM.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "settee/sim/core/field.hpp"
#include "settee/sim/core/types.hpp"
#include "settee/sim/mechanics/behavior.hpp"
#include "settee/sim/topology/topology.hpp"

namespace settee::sim {

class TetrahedronFEMForceField final : public ForceField {
public:
    enum class Method { small, large, polar };

    /// What one element keeps from init: its nodes, rest shape in its frame, material.
    struct Element {
        Tetrahedron nodes{};
        std::array<Vec3, 4> rest{};  ///< q0: the rest positions in the rest frame (R0 p0)
        double d0 = 0, d1 = 0, d2 = 0;  ///< D / (36 V): diagonal, off-diagonal normal, shear terms
    };
    /// What addForce leaves for addDForce, per element.
    struct Frame {
        Mat3 rotation = Mat3::Identity();  ///< R: world -> element frame
        std::array<Vec3, 4> grad{};        ///< the rows of B: (6 V) grad N_i in the element frame
    };

    TetrahedronFEMForceField();

    Field<double> young_modulus{*this, "youngModulus", 5000.0, "Young's modulus E"};
    Field<double> poisson_ratio{*this, "poissonRatio", 0.45, "Poisson's ratio nu, in [0, 0.5)"};
    Field<std::string> method{*this, "method", "large", "small, large (first edge and face) or polar"};
    Field<bool> update_stiffness_matrix{*this, "updateStiffnessMatrix", false,
                                        "rebuild B from the deformed element at each addForce (polar)"};
    Field<bool> compute_global_matrix{*this, "computeGlobalMatrix", false, "accepted; settee never assembles"};
    Field<std::vector<unsigned>> indices{*this, "indices", {}, "accepted for SOFA's scenes; unused there too"};

    void init(Scene& scene) override;
    void emit_add_force(StepBuilder& sb) override;
    void emit_add_dforce(StepBuilder& sb, int dx, int df, StepFactor k_factor) override;
    [[nodiscard]] bool acts_on(const BaseMechanicalState& s) const override { return &s == state_; }

    [[nodiscard]] Method resolved_method() const noexcept { return method_; }
    [[nodiscard]] std::span<const Element> elements() const noexcept { return elements_; }

    /// Builds one element from rest positions `p0` (nodes `t`) and its rest Frame.
    static Element make_element(const Tetrahedron& t, std::span<const Vec3> p0, double young, double poisson,
                                Method m, Frame& rest_frame);
    /// The four nodal forces of `e` at positions `x`; fills `frame` (R and, with `update` or
    /// for the first call, B). `frame` holds B from before when `update` is false.
    static void element_force(const Element& e, Method m, bool update, std::span<const Vec3> x, Frame& frame,
                              std::array<Vec3, 4>& out);
    /// The four nodal k (-R^T K R) dx of `e` with the Frame of its last addForce.
    static void element_dforce(const Element& e, const Frame& frame, std::span<const Vec3> dx, double k,
                               std::array<Vec3, 4>& out);

    /// Two elements side by side (see the top of the file): value v of element 2 p + l is
    /// v[..][l]. An odd count's last pair has a second lane of zeros on the first lane's nodes.
    struct Lanes {
        double rotation[9][2]{};  ///< R, column-major: R(r, c) is rotation[r + 3 c]
        double grad[12][2]{};     ///< grad[3 i + c]: component c of row i of B
        double d[3][2]{};         ///< the material terms d0 d1 d2
        std::uint32_t nodes[4][2]{};
    };
    /// element_dforce of the `count` (1 or 2) elements of `p`, bit for bit, into out[0..count).
    static void pair_dforce(const Lanes& p, const Vec3* dx, double k, std::array<Vec3, 4>* out, int count);

    /// Serial references (tests): f += forces at `x` (updates `frames`), df += k K dx.
    static void add_forces(std::span<const Element> es, Method m, bool update, std::span<const Vec3> x,
                           std::span<Frame> frames, std::span<Vec3> f);
    static void add_dforces(std::span<const Element> es, std::span<const Frame> frames, std::span<const Vec3> dx,
                            double k, std::span<Vec3> df);

private:
    /// A phase-1 block: its elements and the point span they read.
    struct ElementBlock {
        std::uint32_t begin, end, lo, hi;  ///< begin even: the block's pairs are begin / 2 ..
    };
    /// A gather block: points [p0, p1), reading the scratch of elements [lo, hi).
    struct GatherBlock {
        std::uint32_t p0, p1, lo, hi;
    };
    /// The element blocks for sb's block size, and the gather blocks beside them
    /// (gather_blocks_), computed once per block size (each emission of addForce and addDForce
    /// asks, and chainAll's step graph is emitted again on every contact change).
    [[nodiscard]] const std::vector<ElementBlock>& element_blocks(const StepBuilder& sb) const;
    [[nodiscard]] bool one_task(const StepBuilder& sb) const;
    void emit_gather(StepBuilder& sb, const std::string& name, const runtime::DataHandle& scratch,
                     const runtime::DataHandle& out) const;

    MechanicalObject<Vec3Types>* state_ = nullptr;
    Method method_ = Method::large;
    bool update_ = false;
    std::vector<Element> elements_;
    std::vector<Lanes> lanes_;  ///< the Frames and what else addDForce reads, by pairs
    std::vector<std::uint32_t> start_, entry_;  ///< per point: the corners 4 e + c touching it
    std::vector<std::array<Vec3, 4>> force_, dforce_;  ///< per element scratch (phase 1 -> 2)
    mutable std::vector<ElementBlock> element_blocks_;  ///< for block size blocks_for_
    mutable std::vector<GatherBlock> gather_blocks_;
    mutable std::size_t blocks_for_ = 0;  ///< 0: none computed (since init)
};

}  // namespace settee::sim
