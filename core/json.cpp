#include "core/json.h"

#include "core/fs.h"

#include <algorithm>
#include <cmath>

namespace lsf {

void check_json_text(std::string_view text, const std::string& where) {
    if (text.size() > kMaxJsonBytes)
        fail(where, "{} bytes of JSON exceed the limit of {} bytes", text.size(), kMaxJsonBytes);
    int depth = 0;
    bool in_string = false;
    for (size_t i = 0; i < text.size(); ++i) {
        const char c = text[i];
        if (in_string) {
            if (c == '\\')
                ++i;
            else if (c == '"')
                in_string = false;
        } else if (c == '"') {
            in_string = true;
        } else if (c == '[' || c == '{') {
            if (++depth > kMaxJsonDepth)
                fail(where, "JSON nested deeper than {} levels (at byte {})", kMaxJsonDepth, i);
        } else if (c == ']' || c == '}') {
            --depth;
        }
    }
}

nlohmann::json parse_json(std::string_view text, const std::string& where) {
    check_json_text(text, where);
    try {
        return nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
        // parse_error, and out_of_range for a number beyond double ("1e999").
        fail(where, "invalid JSON: {}", e.what());
    }
}

nlohmann::json read_json_file(const std::filesystem::path& path) {
    return parse_json(read_file_text(path), path.string());
}

std::string json_excerpt(const nlohmann::json& v) {
    std::string s = v.dump();
    if (s.size() > 80) s = s.substr(0, 77) + "...";
    return s;
}

JsonObject::JsonObject(const nlohmann::json& j, std::string where, std::string_view what)
    : j_(&j), where_(std::move(where)) {
    if (!j.is_object())
        fail(json_object_path(where_), "expected {}, got {}", what, json_excerpt(j));
}

std::string JsonObject::field(std::string_view key) const { return json_join(where_, key); }

const nlohmann::json* JsonObject::get(std::string_view key) {
    if (std::find(known_.begin(), known_.end(), key) == known_.end()) known_.emplace_back(key);
    auto it = j_->find(key);
    return it == j_->end() ? nullptr : &*it;
}

const nlohmann::json& JsonObject::require(std::string_view key) {
    const nlohmann::json* v = get(key);
    if (!v) fail(field(key), "missing (required field)");
    return *v;
}

void JsonObject::boolean(std::string_view key, bool& out, bool required) {
    if (const nlohmann::json* v = find(key, required)) {
        if (!v->is_boolean()) fail(field(key), "expected true or false, got {}", json_excerpt(*v));
        out = v->get<bool>();
    }
}

void JsonObject::number(std::string_view key, double& out, bool required) {
    if (const nlohmann::json* v = find(key, required)) {
        if (!v->is_number() || !std::isfinite(v->get<double>()))
            fail(field(key), "expected a finite number, got {}", json_excerpt(*v));
        out = v->get<double>();
    }
}

void JsonObject::number(std::string_view key, float& out, bool required) {
    if (!find(key, required)) return;  // the default stays
    double d = 0.0;
    number(key, d);
    if (!std::isfinite(float(d)))
        fail(field(key), "expected a finite number, got {} (beyond float range)", d);
    out = float(d);
}

void JsonObject::string(std::string_view key, std::string& out, bool required) {
    if (const nlohmann::json* v = find(key, required)) {
        if (!v->is_string()) fail(field(key), "expected a string, got {}", json_excerpt(*v));
        out = v->get<std::string>();
    }
}

void JsonObject::vec3(std::string_view key, Vec3f& out, bool required) {
    const nlohmann::json* v = find(key, required);
    if (!v) return;
    bool ok = v->is_array() && v->size() == 3;
    for (size_t k = 0; ok && k < 3; ++k)
        ok = (*v)[k].is_number() && std::isfinite((*v)[k].get<double>()) &&
             std::isfinite((*v)[k].get<float>());
    if (!ok) fail(field(key), "expected an array of 3 finite numbers, got {}", json_excerpt(*v));
    out = Vec3f((*v)[0].get<float>(), (*v)[1].get<float>(), (*v)[2].get<float>());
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

std::vector<JsonObject> JsonObject::objects(std::string_view key, bool required,
                                            std::string_view what) {
    const nlohmann::json* v = find(key, required);
    std::vector<JsonObject> out;
    if (!v) return out;
    if (!v->is_array()) fail(field(key), "expected an array, got {}", json_excerpt(*v));
    for (size_t i = 0; i < v->size(); ++i)
        out.emplace_back((*v)[i], fmt::format("{}[{}]", field(key), i), what);
    return out;
}

std::optional<JsonObject> JsonObject::object(std::string_view key, std::string_view what) {
    const nlohmann::json* v = get(key);
    if (!v) return std::nullopt;
    return JsonObject(*v, field(key), what);
}

void JsonObject::fail_unknown(const std::string& key,
                              const std::vector<std::string>& expected) const {
    std::string list;
    for (const std::string& s : expected) list += (list.empty() ? "" : ", ") + s;
    fail(field(key), "unknown field (expected one of: {})", list);
}

void JsonObject::known_keys(std::initializer_list<std::string_view> keys) const {
    for (const auto& [key, value] : j_->items())
        if (std::find(keys.begin(), keys.end(), key) == keys.end())
            fail_unknown(key, std::vector<std::string>(keys.begin(), keys.end()));
}

std::vector<std::string> JsonObject::unread() const {
    std::vector<std::string> out;
    for (const auto& [key, value] : j_->items())
        if (std::find(known_.begin(), known_.end(), key) == known_.end()) out.push_back(key);
    return out;
}

void JsonObject::finish() const {
    const std::vector<std::string> left = unread();
    if (!left.empty()) fail_unknown(left.front(), known_);
}

}  // namespace lsf
