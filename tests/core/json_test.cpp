// The one JSON reader (core/json.h): every type error and unknown field names its path, in one
// style ("<where>.<key>[i]"); ranges are left to the configs' validate().
#include "core/json.h"

#include "test_util.h"

#include <gtest/gtest.h>

namespace lsf {
namespace {

using json = nlohmann::json;

using test::error_of;

enum class Mode { A, B };

TEST(JsonObject, ReadsEachTypeAndKeepsDefaultsForMissingKeys) {
    const json j = {{"b", true},      {"i", -3},     {"u", 18446744073709551615ull},
                    {"f", 0.5},       {"s", "text"}, {"m", "b"},
                    {"o", {{"x", 2}}}};
    JsonObject r(j, "cfg.json:root");
    bool b = false;
    int i = 0, missing = 7;
    uint64_t u = 0;
    float f = 0;
    std::string s;
    Mode m = Mode::A;
    r.boolean("b", b);
    r.integer("i", i);
    r.integer("u", u);
    r.number("f", f);
    r.string("s", s);
    r.choice("m", m, {{"a", Mode::A}, {"b", Mode::B}});
    r.integer("absent", missing);
    auto o = r.object("o");
    ASSERT_TRUE(o.has_value());
    int x = 0;
    o->integer("x", x);
    o->finish();
    r.finish();
    EXPECT_TRUE(b);
    EXPECT_EQ(i, -3);
    EXPECT_EQ(u, 18446744073709551615ull);
    EXPECT_EQ(f, 0.5f);
    EXPECT_EQ(s, "text");
    EXPECT_EQ(m, Mode::B);
    EXPECT_EQ(missing, 7);
    EXPECT_EQ(x, 2);
    EXPECT_FALSE(r.object("absent_object").has_value());
}

TEST(ParseJson, SizeNestingAndSyntaxErrorsAreLsfErrors) {
    EXPECT_EQ(parse_json(R"({"a": [[1]], "s": "[[[[\"]]"})", "x.json")["a"][0][0], 1);
    const std::string deep =
        std::string(kMaxJsonDepth + 1, '[') + std::string(kMaxJsonDepth + 1, ']');
    EXPECT_NE(error_of([&] { parse_json(deep, "x.json"); }).find("x.json: JSON nested deeper"),
              std::string::npos);
    // Brackets inside strings do not count.
    EXPECT_NO_THROW(parse_json("[\"" + deep + "\"]", "x.json"));
    EXPECT_NE(error_of([&] { parse_json("[1e999]", "x.json"); }).find("invalid JSON"),
              std::string::npos);
    EXPECT_NE(error_of([&] { parse_json("{", "x.json"); }).find("x.json: invalid JSON"),
              std::string::npos);
}

TEST(JsonObject, ErrorsNameThePathAndWhatWasExpected) {
    const json j = {{"n", "1"}, {"i", 2.5}, {"big", 1e300}, {"m", "c"}, {"o", {{"typo", 1}}}};
    auto read = [&](auto fn) {
        return error_of([&] {
            JsonObject r(j, "w.lsfw:model");
            fn(r);
        });
    };
    EXPECT_NE(read([](JsonObject& r) {
                  double d;
                  r.number("n", d);
              }).find("w.lsfw:model.n: expected a finite number, got \"1\""),
              std::string::npos);
    EXPECT_NE(read([](JsonObject& r) {
                  int k;
                  r.integer("i", k);
              }).find("w.lsfw:model.i: expected an integer"),
              std::string::npos);
    EXPECT_NE(read([](JsonObject& r) {
                  float v;
                  r.number("big", v);
              }).find("beyond float range"),
              std::string::npos);
    EXPECT_NE(read([](JsonObject& r) {
                  Mode m;
                  r.choice("m", m, {{"a", Mode::A}, {"b", Mode::B}});
              }).find("w.lsfw:model.m: expected \"a\" or \"b\", got \"c\""),
              std::string::npos);
    const std::string unknown = read([](JsonObject& r) {
        auto o = r.object("o");
        int x = 0;
        o->integer("x", x);
        o->finish();
    });
    EXPECT_NE(unknown.find("w.lsfw:model.o.typo: unknown field (expected one of: x)"),
              std::string::npos)
        << unknown;
    EXPECT_NE(error_of([] {
                  JsonObject r(json::array(), "f.json:camera", "a camera object");
              }).find("f.json:camera: expected a camera object"),
              std::string::npos);
    const json narrow = {{"k", int64_t(1) << 40}};
    EXPECT_NE(error_of([&] {
                  JsonObject r(narrow, "x");
                  int k;
                  r.integer("k", k);
              }).find("x.k: expected an integer in [-2147483648, 2147483647]"),
              std::string::npos);
    EXPECT_NE(error_of([] {
                  require_field(false, "x.json:model", "shell.samples", "1 .. 64", 0);
              }).find("x.json:model.shell.samples: expected 1 .. 64, got 0"),
              std::string::npos);
}

}  // namespace
}  // namespace lsf
