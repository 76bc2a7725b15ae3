// Value parsing of fields (field.hpp): SOFA's text forms.
#include "settee/sim/core/field.hpp"

#include <charconv>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <system_error>

namespace settee::sim {

namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

[[noreturn]] void bad(std::string_view token, const char* what) {
    throw std::invalid_argument("'" + std::string(token) + "' is not " + what);
}

double to_double(std::string_view t) {
    double v = 0;
    const char* b = t.data();
    if (!t.empty() && t.front() == '+') ++b;  // from_chars rejects a leading '+'
    const auto [p, ec] = std::from_chars(b, t.data() + t.size(), v);
    if (t.empty() || ec != std::errc() || p != t.data() + t.size()) bad(t, "a number");
    if (!std::isfinite(v)) bad(t, "a finite number");
    return v;
}

long long to_integer(std::string_view t) {
    long long v = 0;
    const char* b = t.data();
    if (!t.empty() && t.front() == '+') ++b;
    const auto [p, ec] = std::from_chars(b, t.data() + t.size(), v);
    if (t.empty() || ec != std::errc() || p != t.data() + t.size()) bad(t, "an integer");
    return v;
}

std::string_view single(std::string_view text, const char* what) {
    const std::vector<std::string_view> t = split_tokens(text);
    if (t.size() != 1) throw std::invalid_argument("'" + std::string(text) + "' is not " + what);
    return t[0];
}

}  // namespace

std::vector<std::string_view> split_tokens(std::string_view text) {
    std::vector<std::string_view> out;
    std::size_t i = 0;
    while (i < text.size()) {
        while (i < text.size() && is_space(text[i])) ++i;
        std::size_t j = i;
        while (j < text.size() && !is_space(text[j])) ++j;
        if (j > i) out.push_back(text.substr(i, j - i));
        i = j;
    }
    return out;
}

void parse_value(std::string_view text, double& out) { out = to_double(single(text, "one number")); }

void parse_value(std::string_view text, int& out) {
    const long long v = to_integer(single(text, "one integer"));
    if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) bad(text, "an int");
    out = static_cast<int>(v);
}

void parse_value(std::string_view text, unsigned& out) {
    const long long v = to_integer(single(text, "one integer"));
    if (v < 0 || v > std::numeric_limits<unsigned>::max()) bad(text, "a non-negative integer");
    out = static_cast<unsigned>(v);
}

void parse_value(std::string_view text, bool& out) {
    const std::string_view t = single(text, "a boolean");
    if (t == "1" || t == "true" || t == "True" || t == "TRUE")
        out = true;
    else if (t == "0" || t == "false" || t == "False" || t == "FALSE")
        out = false;
    else
        bad(t, "a boolean (0, 1, true, false)");
}

void parse_value(std::string_view text, std::string& out) { out = std::string(text); }

void parse_value(std::string_view text, Eigen::Vector3d& out) {
    const std::vector<std::string_view> t = split_tokens(text);
    if (t.size() != 3) throw std::invalid_argument("'" + std::string(text) + "' is not 3 numbers");
    for (int k = 0; k < 3; ++k) out[k] = to_double(t[static_cast<std::size_t>(k)]);
}

void parse_value(std::string_view text, std::vector<double>& out) {
    out.clear();
    for (std::string_view t : split_tokens(text)) out.push_back(to_double(t));
}

void parse_value(std::string_view text, std::vector<unsigned>& out) {
    out.clear();
    for (std::string_view t : split_tokens(text)) {
        const long long v = to_integer(t);
        if (v < 0 || v > std::numeric_limits<unsigned>::max()) bad(t, "a non-negative integer");
        out.push_back(static_cast<unsigned>(v));
    }
}

void parse_value(std::string_view text, std::vector<Eigen::Vector3d>& out) {
    const std::vector<std::string_view> t = split_tokens(text);
    if (t.size() % 3 != 0)
        throw std::invalid_argument(std::to_string(t.size()) + " numbers are not a list of 3-vectors");
    out.clear();
    out.reserve(t.size() / 3);
    for (std::size_t i = 0; i < t.size(); i += 3) out.emplace_back(to_double(t[i]), to_double(t[i + 1]), to_double(t[i + 2]));
}

}  // namespace settee::sim
