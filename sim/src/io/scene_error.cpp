// Formatting of source locations and scene diagnostics (scene_error.hpp).
#include "settee/sim/io/scene_error.hpp"

#include <utility>

namespace settee::sim::io {

namespace {

std::string format(const SourceLocation& where, const std::string& element, const std::string& message) {
    std::string out = where.to_string();
    out += ": ";
    if (!element.empty()) {
        out += element;
        out += ": ";
    }
    out += message;
    return out;
}

}  // namespace

std::string SourceLocation::to_string() const {
    std::string out = file.empty() ? std::string("<input>") : file;
    if (line > 0) out += ":" + std::to_string(line);
    return out;
}

std::string Diagnostic::to_string() const { return format(where, element, message); }

SceneError::SceneError(SourceLocation where, std::string element, const std::string& message)
    : std::runtime_error(format(where, element, message)),
      where_(std::move(where)),
      element_(std::move(element)),
      message_(message) {}

}  // namespace settee::sim::io
