// SOFA regression-format state files (state_file.hpp). zlib reads gzip and plain files alike
// (gzread passes uncompressed content through) and writes gzip when asked.
#include "settee/sim/io/state_file.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>

#include <zlib.h>

#include "settee/sim/io/scene_error.hpp"

namespace settee::sim::io {

namespace fs = std::filesystem;

namespace {

std::string_view trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
    return s;
}

/// Parses whitespace-separated doubles; false at the first token that is not one.
bool parse_numbers(std::string_view s, std::vector<double>& out, std::string& bad) {
    while (true) {
        while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
        if (s.empty()) return true;
        std::size_t n = s.find_first_of(" \t");
        const std::string_view tok = s.substr(0, n);
        double v = 0;
        const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
        if (ec != std::errc() || ptr != tok.data() + tok.size()) {
            // from_chars rejects "inf"/"nan" spellings some writers use; accept them explicitly.
            if (tok == "inf" || tok == "+inf") v = std::numeric_limits<double>::infinity();
            else if (tok == "-inf") v = -std::numeric_limits<double>::infinity();
            else if (tok == "nan" || tok == "-nan") v = std::numeric_limits<double>::quiet_NaN();
            else {
                bad = std::string(tok);
                return false;
            }
        }
        out.push_back(v);
        if (n == std::string_view::npos) return true;
        s.remove_prefix(n);
    }
}

const StateFrame* frame_at(const StateTrajectory& t, double time, std::size_t& hint) {
    const auto same = [time](double u) { return std::abs(u - time) <= 1e-9 * std::max(1.0, std::abs(time)); };
    for (std::size_t i = hint; i < t.frames.size(); ++i)
        if (same(t.frames[i].time)) return &t.frames[(hint = i)];
    for (std::size_t i = 0; i < hint && i < t.frames.size(); ++i)
        if (same(t.frames[i].time)) return &t.frames[(hint = i)];
    return nullptr;
}

}  // namespace

StateTrajectory read_state_file(const fs::path& file) {
    const std::string name = file.string();
    gzFile in = gzopen(name.c_str(), "rb");
    if (!in) throw SceneError({name, 0}, "", "cannot open state file");
    std::string text;
    char buf[1 << 16];
    int n = 0;
    while ((n = gzread(in, buf, sizeof buf)) > 0) text.append(buf, static_cast<std::size_t>(n));
    gzclose(in);
    if (n < 0) throw SceneError({name, 0}, "", "read error (corrupt gzip data?)");

    StateTrajectory out;
    int line_no = 0;
    const auto fail = [&](const std::string& message) { throw SceneError({name, line_no}, "", message); };
    std::string_view rest = text;
    while (!rest.empty()) {
        const std::size_t nl = rest.find('\n');
        const std::string_view l = trim(rest.substr(0, nl));
        rest.remove_prefix(nl == std::string_view::npos ? rest.size() : nl + 1);
        ++line_no;
        if (l.empty()) continue;
        std::string bad;
        if (l.starts_with("T=")) {
            std::vector<double> t;
            if (!parse_numbers(l.substr(2), t, bad) || t.size() != 1) fail("T= needs one number");
            out.frames.push_back(StateFrame{t[0], {}, {}});
        } else if (l.starts_with("X=") || l.starts_with("V=")) {
            const std::string key(l.substr(0, 2));
            if (out.frames.empty()) fail(key + " before the first T=");
            std::vector<double>& dst = l[0] == 'X' ? out.frames.back().x : out.frames.back().v;
            if (!dst.empty()) fail(key + " given twice in one block");
            if (!parse_numbers(l.substr(2), dst, bad)) fail("'" + bad + "' is not a number");
        } else {
            fail("expected T=, X= or V=, got '" + std::string(l.substr(0, 20)) + "'");
        }
    }
    return out;
}

// ---- writer ----------------------------------------------------------------------------------

struct StateWriter::Impl {
    fs::path path;
    bool gzip = false;
    std::FILE* plain = nullptr;
    gzFile packed = nullptr;
    std::string line;

    void put(const std::string& s) {
        if (gzip) {
            if (gzwrite(packed, s.data(), static_cast<unsigned>(s.size())) != static_cast<int>(s.size()))
                throw std::runtime_error("cannot write state file '" + path.string() + "'");
        } else if (std::fwrite(s.data(), 1, s.size(), plain) != s.size()) {
            throw std::runtime_error("cannot write state file '" + path.string() + "'");
        }
    }
    void flush() {
        if (gzip ? gzflush(packed, Z_SYNC_FLUSH) != Z_OK : std::fflush(plain) != 0)
            throw std::runtime_error("cannot write state file '" + path.string() + "'");
    }
    ~Impl() {
        if (packed) gzclose(packed);
        if (plain) std::fclose(plain);
    }
};

StateWriter::StateWriter(const fs::path& file) : impl_(std::make_unique<Impl>()) {
    impl_->path = file;
    impl_->gzip = file.extension() == ".gz";
    const std::string name = file.string();
    if (impl_->gzip)
        impl_->packed = gzopen(name.c_str(), "wb");
    else
        impl_->plain = std::fopen(name.c_str(), "wb");
    if (!impl_->packed && !impl_->plain) throw std::runtime_error("cannot create state file '" + name + "'");
}

StateWriter::~StateWriter() = default;
StateWriter::StateWriter(StateWriter&&) noexcept = default;
StateWriter& StateWriter::operator=(StateWriter&&) noexcept = default;

const fs::path& StateWriter::path() const noexcept { return impl_->path; }

void StateWriter::write(double time, std::span<const double> x, std::span<const double> v) {
    std::string& s = impl_->line;
    char num[32];
    const auto append = [&](double d) {
        std::snprintf(num, sizeof num, "%.6g", d);
        s += num;
    };
    s = "T= ";
    append(time);
    s += "\n  X=";
    for (double d : x) {
        s += ' ';
        append(d);
    }
    s += '\n';
    if (!v.empty()) {
        s += "  V=";
        for (double d : v) {
            s += ' ';
            append(d);
        }
        s += '\n';
    }
    impl_->put(s);
    impl_->flush();
}

// ---- comparison --------------------------------------------------------------------------------

double regression_error(const StateTrajectory& reference, const StateTrajectory& result, std::size_t values_per_point) {
    if (values_per_point == 0) throw std::invalid_argument("regression_error: values_per_point must be positive");
    double total = 0;
    std::size_t hint = 0;
    for (const StateFrame& ref : reference.frames) {
        const StateFrame* got = frame_at(result, ref.time, hint);
        if (!got || got->x.size() != ref.x.size()) return std::numeric_limits<double>::infinity();
        if (ref.x.empty()) continue;
        double sum = 0;
        for (std::size_t i = 0; i < ref.x.size(); ++i) sum += std::abs(ref.x[i] - got->x[i]);
        const double points = static_cast<double>(ref.x.size() / values_per_point);
        total += sum / static_cast<double>(ref.x.size()) / std::max(1.0, points);
    }
    return total;
}

double max_position_difference(const StateTrajectory& reference, const StateTrajectory& result) {
    double worst = 0;
    std::size_t hint = 0;
    for (const StateFrame& ref : reference.frames) {
        const StateFrame* got = frame_at(result, ref.time, hint);
        if (!got || got->x.size() != ref.x.size()) return std::numeric_limits<double>::infinity();
        for (std::size_t i = 0; i < ref.x.size(); ++i) {
            const double d = std::abs(ref.x[i] - got->x[i]);
            if (!(d <= worst)) worst = std::isnan(d) ? std::numeric_limits<double>::infinity() : d;
        }
    }
    return worst;
}

}  // namespace settee::sim::io
