// settee/sim/io/scene_error.hpp — where in which file something went wrong, and the error a scene
// reader throws for it.
//
// Every message a reader produces names the file, the line and the element, as a compiler does:
//
//   scenes/cube.scn:12: <UniformMass name="mass">: attribute 'totalMass': "abc" is not a number
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace settee::sim::io {

/// A place in a scene or mesh file. `line` counts from 1; 0 when unknown.
struct SourceLocation {
    std::string file;
    int line = 0;

    /// "file:line" (or just "file" when the line is unknown).
    [[nodiscard]] std::string to_string() const;
};

/// A warning a reader reports and goes on (SOFA's "unused attribute"): where, which element, what.
struct Diagnostic {
    SourceLocation where;
    std::string element;  ///< e.g. `<CGLinearSolver name="solver">`; empty for a whole file
    std::string message;

    /// The same one-line form as SceneError::what().
    [[nodiscard]] std::string to_string() const;
};

/// Malformed input: bad XML, an unknown component, a value that does not parse, a missing file,
/// a broken link. what() is the full one-line message; the parts are kept for tools and tests.
class SceneError : public std::runtime_error {
public:
    SceneError(SourceLocation where, std::string element, const std::string& message);

    [[nodiscard]] const SourceLocation& where() const noexcept { return where_; }
    [[nodiscard]] const std::string& element() const noexcept { return element_; }
    /// The message without the location prefix.
    [[nodiscard]] const std::string& message() const noexcept { return message_; }

private:
    SourceLocation where_;
    std::string element_;
    std::string message_;
};

}  // namespace settee::sim::io
