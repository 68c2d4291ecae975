// The one JSON reader of every config and file header (model config, features, lighting,
// SkyDome, training config, ...). A JsonObject reads the fields of one object: each key must
// be read by the caller or finish() fails with "unknown field (expected one of: ...)"; a value
// of the wrong type fails naming the field and what was expected. Missing keys keep the
// caller's value (the defaults).
//
// Paths: a field is "<where>.<key>", an array element "<where>.<key>[i]", so an error reads
// "face.lsfw:model.field.hidden[1]: expected a width in [1, 4096], got 0". The caller's
// `where` starts with the source (a file, or the API's name) and a ':' before the path inside;
// a file's top-level object is "<file>:" (its fields "<file>:key").
//
// Ranges: the config's validate() checks each value's range, once, after reading; the reader
// checks only what the JSON type can say (a boolean, an integer, a finite number, a string, one
// of a set of names), so a range is never checked twice.
#pragma once

#include "core/error.h"
#include "core/limits.h"
#include "core/math.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace lsf {

// Pass as `required` to a typed reader: an absent key is "<field>: missing (required field)".
inline constexpr bool kRequired = true;

class JsonObject {
public:
    // Throws lsf::Error(where, "expected <what>, got ...") unless j is an object.
    JsonObject(const nlohmann::json& j, std::string where, std::string_view what = "a JSON object");

    const std::string& where() const { return where_; }
    std::string field(std::string_view key) const;  // "<where>.<key>" ("<file>:<key>" at the top)
    // The value of `key` or null when absent; either way the key is known.
    const nlohmann::json* get(std::string_view key);
    // The value of a required key; throws "<field>: missing (required field)" when absent.
    const nlohmann::json& require(std::string_view key);

    // Typed readers: an absent key keeps `out` (the default) unless `required`.
    void boolean(std::string_view key, bool& out, bool required = false);
    void number(std::string_view key, double& out, bool required = false);  // finite
    void number(std::string_view key, float& out, bool required = false);   // finite as a float
    void string(std::string_view key, std::string& out, bool required = false);
    void vec3(std::string_view key, Vec3f& out, bool required = false);  // [x, y, z], finite
    // An integer of out's type (a JSON integer that fits it; 3.0 is not an integer).
    template <typename Int>
    void integer(std::string_view key, Int& out, bool required = false) {
        const nlohmann::json* v = find(key, required);
        if (!v) return;
        if constexpr (std::is_same_v<Int, uint64_t>) {
            out = checked_unsigned(key, *v);
        } else {
            static_assert(std::is_signed_v<Int> && sizeof(Int) <= sizeof(int64_t));
            out = Int(checked_integer(key, *v, std::numeric_limits<Int>::lowest(),
                                      std::numeric_limits<Int>::max()));
        }
    }
    // One of `names` (their spelling is the JSON's): "expected \"a\" or \"b\", got ...".
    template <typename E>
    void choice(std::string_view key, E& out,
                std::initializer_list<std::pair<std::string_view, E>> names) {
        const nlohmann::json* v = get(key);
        if (!v) return;
        if (v->is_string())
            for (const auto& [name, value] : names)
                if (v->get<std::string>() == name) {
                    out = value;
                    return;
                }
        std::vector<std::string_view> spelled;
        for (const auto& n : names) spelled.push_back(n.first);
        fail_choice(key, *v, spelled);
    }
    // The elements of the array at `key`, each an object read by its own reader with the path
    // "<field>[i]" (finish() each); empty when absent unless required.
    std::vector<JsonObject> objects(std::string_view key, bool required = false,
                                    std::string_view what = "a JSON object");
    // The sub-object at `key` (its own reader: finish() it), or nothing when absent.
    std::optional<JsonObject> object(std::string_view key, std::string_view what = "a JSON object");
    // Every key of the object must have been read (get or a typed reader).
    void finish() const;
    // Fails now on a key outside `keys`, before a required key is found missing (so a misspelt
    // required key reads as "unknown field", not as "missing"). Reads nothing: finish() still
    // wants each key read.
    void known_keys(std::initializer_list<std::string_view> keys) const;
    // The keys not read so far (for objects that warn instead, such as glTF extras).
    std::vector<std::string> unread() const;

private:
    const nlohmann::json* find(std::string_view key, bool required) {
        return required ? &require(key) : get(key);
    }
    int64_t checked_integer(std::string_view key, const nlohmann::json& v, int64_t lo,
                            int64_t hi) const;
    uint64_t checked_unsigned(std::string_view key, const nlohmann::json& v) const;
    [[noreturn]] void fail_unknown(const std::string& key,
                                   const std::vector<std::string>& expected) const;
    [[noreturn]] void fail_choice(std::string_view key, const nlohmann::json& v,
                                  const std::vector<std::string_view>& names) const;
    const nlohmann::json* j_ = nullptr;
    std::string where_;
    std::vector<std::string> known_;
};

// "<where>.<path>", or "<file>:<path>" when `where` is a file's top level ("<file>:").
inline std::string json_join(const std::string& where, std::string_view path) {
    return where + (where.ends_with(':') ? "" : ".") + std::string(path);
}

// A range check's one message: throws lsf::Error(json_join(where, path), "expected <expected>,
// got <value>") unless ok. The validate() functions of the configs use it.
template <typename V>
void require_field(bool ok, const std::string& where, std::string_view path,
                   std::string_view expected, const V& value) {
    if (!ok) fail(json_join(where, path), "expected {}, got {}", expected, value);
}

// The path of an object's own errors: `where` without a top-level ':'.
inline std::string json_object_path(const std::string& where) {
    return where.ends_with(':') ? where.substr(0, where.size() - 1) : where;
}

// A value's dump shortened for a message.
std::string json_excerpt(const nlohmann::json& v);

// Throws lsf::Error(where, ...) unless `text` is at most kMaxJsonBytes long and its arrays and
// objects nest at most kMaxJsonDepth deep (core/limits.h), counted outside strings, without
// parsing. Walks over a parsed tree (dump, tinygltf's conversion of extras) recurse once per
// level, so deeper nesting from a file would overflow the stack; checked before JSON reaches a
// parser, lsf's or a third party's (glTF).
void check_json_text(std::string_view text, const std::string& where);

// The one JSON parse of a file or a header: check_json_text, then nlohmann::json; a syntax
// error is lsf::Error(where, "invalid JSON: ...").
nlohmann::json parse_json(std::string_view text, const std::string& where);
// parse_json of a whole file (core/fs.h read_file_text), its path as `where`.
nlohmann::json read_json_file(const std::filesystem::path& path);

}  // namespace lsf
