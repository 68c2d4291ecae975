#include "core/json.h"

#include <algorithm>
#include <cmath>

namespace lsf {

std::string json_excerpt(const nlohmann::json& v) {
    std::string s = v.dump();
    if (s.size() > 80) s = s.substr(0, 77) + "...";
    return s;
}

JsonObject::JsonObject(const nlohmann::json& j, std::string where, std::string_view what)
    : j_(&j), where_(std::move(where)) {
    if (!j.is_object()) fail(where_, "expected {}, got {}", what, json_excerpt(j));
}

std::string JsonObject::field(std::string_view key) const {
    return where_ + "." + std::string(key);
}

const nlohmann::json* JsonObject::get(std::string_view key) {
    if (std::find(known_.begin(), known_.end(), key) == known_.end()) known_.emplace_back(key);
    auto it = j_->find(key);
    return it == j_->end() ? nullptr : &*it;
}

void JsonObject::boolean(std::string_view key, bool& out) {
    if (const nlohmann::json* v = get(key)) {
        if (!v->is_boolean()) fail(field(key), "expected true or false, got {}", json_excerpt(*v));
        out = v->get<bool>();
    }
}

void JsonObject::number(std::string_view key, double& out) {
    if (const nlohmann::json* v = get(key)) {
        if (!v->is_number() || !std::isfinite(v->get<double>()))
            fail(field(key), "expected a finite number, got {}", json_excerpt(*v));
        out = v->get<double>();
    }
}

void JsonObject::number(std::string_view key, float& out) {
    if (!j_->contains(key)) {
        get(key);  // known, and the default stays
        return;
    }
    double d = 0.0;
    number(key, d);
    if (!std::isfinite(float(d)))
        fail(field(key), "expected a finite number, got {} (beyond float range)", d);
    out = float(d);
}

void JsonObject::string(std::string_view key, std::string& out) {
    if (const nlohmann::json* v = get(key)) {
        if (!v->is_string()) fail(field(key), "expected a string, got {}", json_excerpt(*v));
        out = v->get<std::string>();
    }
}

int64_t JsonObject::checked_integer(std::string_view key, const nlohmann::json& v, int64_t lo,
                                    int64_t hi) const {
    if (!v.is_number_integer()) fail(field(key), "expected an integer, got {}", json_excerpt(v));
    if (v.is_number_unsigned() && v.get<uint64_t>() > uint64_t(hi))
        fail(field(key), "expected an integer in [{}, {}], got {}", lo, hi, json_excerpt(v));
    const int64_t x = v.get<int64_t>();
    if (x < lo || x > hi)
        fail(field(key), "expected an integer in [{}, {}], got {}", lo, hi, json_excerpt(v));
    return x;
}

uint64_t JsonObject::checked_unsigned(std::string_view key, const nlohmann::json& v) const {
    if (!v.is_number_integer() || (!v.is_number_unsigned() && v.get<int64_t>() < 0))
        fail(field(key), "expected a non-negative integer, got {}", json_excerpt(v));
    return v.get<uint64_t>();
}

void JsonObject::fail_choice(std::string_view key, const nlohmann::json& v,
                             const std::vector<std::string_view>& names) const {
    std::string expected;
    for (size_t i = 0; i < names.size(); ++i)
        expected += fmt::format("{}\"{}\"",
                                i == 0                  ? ""
                                : i + 1 == names.size() ? " or "
                                                        : ", ",
                                names[i]);
    fail(field(key), "expected {}, got {}", expected, json_excerpt(v));
}

std::optional<JsonObject> JsonObject::object(std::string_view key, std::string_view what) {
    const nlohmann::json* v = get(key);
    if (!v) return std::nullopt;
    return JsonObject(*v, field(key), what);
}

void JsonObject::finish() const {
    for (const auto& [key, value] : j_->items()) {
        if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
        std::string expected;
        for (const std::string& s : known_) expected += (expected.empty() ? "" : ", ") + s;
        fail(field(key), "unknown field (expected one of: {})", expected);
    }
}

}  // namespace lsf
