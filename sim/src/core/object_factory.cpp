// The component registry (object_factory.hpp).
#include "settee/sim/core/object_factory.hpp"

#include <algorithm>
#include <cctype>

namespace settee::sim {

namespace {

/// Case-insensitive edit distance, for "did you mean" suggestions.
std::size_t distance(std::string_view a, std::string_view b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diag = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            const std::size_t up = row[j];
            const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                              std::tolower(static_cast<unsigned char>(b[j - 1]));
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (same ? 0 : 1)});
            diag = up;
        }
    }
    return row[b.size()];
}

}  // namespace

void ObjectFactory::add(std::string class_name, Creator creator) { creators_[std::move(class_name)] = std::move(creator); }

void ObjectFactory::alias(std::string old_name, std::string class_name) { aliases_[std::move(old_name)] = std::move(class_name); }

void ObjectFactory::ignore(std::string class_name, std::string reason) { ignored_[std::move(class_name)] = std::move(reason); }

std::string ObjectFactory::canonical(std::string_view name) const {
    if (creators_.count(name) || ignored_.count(name)) return std::string(name);
    if (const auto it = aliases_.find(name); it != aliases_.end() && creators_.count(it->second)) return it->second;
    return {};
}

bool ObjectFactory::is_ignored(std::string_view name) const { return ignored_.count(name) != 0; }

std::unique_ptr<Object> ObjectFactory::create(const CreationContext& c) const {
    const std::string cls = canonical(c.element.tag);
    const auto it = creators_.find(cls);
    if (it == creators_.end()) {
        std::string message = "unknown component '" + c.element.tag + "'";
        std::vector<std::pair<std::size_t, std::string>> near;
        for (const std::string& n : class_names())
            if (const std::size_t d = distance(n, c.element.tag); d <= std::max<std::size_t>(2, n.size() / 4))
                near.emplace_back(d, n);
        std::sort(near.begin(), near.end());
        if (!near.empty()) {
            message += "; did you mean";
            for (std::size_t i = 0; i < near.size() && i < 3; ++i) message += (i ? ", '" : " '") + near[i].second + "'";
            message += "?";
        }
        throw c.element.error(message);
    }
    std::unique_ptr<Object> o = it->second(c);
    if (!o)
        throw c.element.error(c.template_name.empty()
                                  ? "the template of the mechanical state in this node is not supported by " + cls
                                  : "template '" + std::string(c.template_name) + "' is not supported by " + cls);
    return o;
}

std::vector<std::string> ObjectFactory::class_names() const {
    std::vector<std::string> out;
    for (const auto& [n, _] : creators_) out.push_back(n);
    for (const auto& [n, _] : aliases_) out.push_back(n);
    for (const auto& [n, _] : ignored_) out.push_back(n);
    std::sort(out.begin(), out.end());
    return out;
}

}  // namespace settee::sim
