// settee/sim/io/state_file.hpp — mechanical states over time in SOFA's regression format, and
// SOFA's measure of how far two such trajectories are apart.
//
// One file per mechanical object, plain text or gzip, one block per stored time:
//
//   T= 0
//     X= x0 y0 z0 x1 y1 z1 ...
//     V= vx0 vy0 vz0 ...
//
// Vec3 states have 3 numbers per point in X and V; Rigid3 states 7 in X (position, quaternion
// x y z w) and 6 in V. Numbers are written with 6 significant digits, as SOFA writes them.
//
// SOFA's regression error between a reference and a result (`regression_error`): for each stored
// time of the reference, the mean absolute difference over the X scalars, divided by the number
// of points; summed over the times. A trajectory "follows" the reference at epsilon when that sum
// is at most epsilon.
//
//   io::StateTrajectory ref = io::read_state_file(".../TutorialBasicCube.scn.reference_0_Particles_mstate.txt.gz");
//   double err = io::regression_error(ref, ours, 3);
#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <span>
#include <vector>

namespace settee::sim::io {

/// One stored time of one mechanical object.
struct StateFrame {
    double time = 0;
    std::vector<double> x;  ///< positions, flattened
    std::vector<double> v;  ///< velocities, flattened (may be empty)
};

/// All stored times of one mechanical object, in file order.
struct StateTrajectory {
    std::vector<StateFrame> frames;
};

/// Reads a state file, gzip-compressed or not (decided by its content). Throws SceneError naming
/// the file and line for an unreadable file, a line that is neither `T=`, `X=` nor `V=`, a value
/// that is not a number, or X/V before the first T=.
[[nodiscard]] StateTrajectory read_state_file(const std::filesystem::path& file);

/// Writes states as they are produced, one block per write(); gzip when the file name ends in
/// ".gz". Each block is complete in the file when write() returns (flushed), so a run that stops
/// on an error loses nothing already written.
class StateWriter {
public:
    /// Creates (truncates) `file`. Throws std::runtime_error naming it when it cannot.
    explicit StateWriter(const std::filesystem::path& file);
    ~StateWriter();
    StateWriter(StateWriter&&) noexcept;
    StateWriter& operator=(StateWriter&&) noexcept;
    StateWriter(const StateWriter&) = delete;
    StateWriter& operator=(const StateWriter&) = delete;

    /// Appends one block: `T= time`, `X= ...`, and `V= ...` unless `v` is empty.
    void write(double time, std::span<const double> x, std::span<const double> v);

    [[nodiscard]] const std::filesystem::path& path() const noexcept;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// SOFA's regression error of `result` against `reference` (see the file comment), over the
/// reference's frames. A reference frame with no result frame at the same time (within 1e-9
/// relative, as times are written with 6 digits) or with a different number of X scalars makes
/// the error infinite. `values_per_point`: 3 for Vec3, 7 for Rigid3.
[[nodiscard]] double regression_error(const StateTrajectory& reference, const StateTrajectory& result,
                                      std::size_t values_per_point);

/// The largest absolute difference of any X scalar over the reference's frames (infinite as
/// above), a stricter companion of regression_error for tests.
[[nodiscard]] double max_position_difference(const StateTrajectory& reference, const StateTrajectory& result);

}  // namespace settee::sim::io
