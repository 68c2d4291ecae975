#include "model/model_config.h"

#include "core/error.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <functional>
#include <map>

namespace lsf {

const char* activation_name(Activation a) {
    switch (a) {
        case Activation::None: return "none";
        case Activation::ReLU: return "relu";
        case Activation::LeakyReLU: return "leaky_relu";
        case Activation::Softplus: return "softplus";
        case Activation::Sigmoid: return "sigmoid";
        case Activation::Tanh: return "tanh";
    }
    return "?";
}

Activation parse_activation(std::string_view name, const std::string& where) {
    for (Activation a : {Activation::None, Activation::ReLU, Activation::LeakyReLU,
                         Activation::Softplus, Activation::Sigmoid, Activation::Tanh})
        if (name == activation_name(a)) return a;
    fail(where,
         "unknown activation \"{}\" (expected none, relu, leaky_relu, softplus, sigmoid, "
         "tanh)",
         name);
}

std::string NetSpec::weight_name(int layer) const {
    return fmt::format("{}.{}.weight", name, layer);
}
std::string NetSpec::bias_name(int layer) const { return fmt::format("{}.{}.bias", name, layer); }

// ---------------------------------------------------------------------------------------------
// JSON

namespace {

using json = nlohmann::json;

// Reads the fields of one JSON object: each key must be handled, else "unknown field".
class ObjectReader {
public:
    ObjectReader(const json& j, std::string where) : j_(j), where_(std::move(where)) {
        if (!j.is_object()) fail(where_, "expected a JSON object, got {}", j.dump());
    }
    std::string field(const std::string& key) const { return where_ + "." + key; }
    const json* get(const std::string& key) {
        seen_.push_back(key);
        auto it = j_.find(key);
        return it == j_.end() ? nullptr : &*it;
    }
    void boolean(const std::string& key, bool& out) {
        if (const json* v = get(key)) {
            if (!v->is_boolean()) fail(field(key), "expected true or false, got {}", v->dump());
            out = v->get<bool>();
        }
    }
    void integer(const std::string& key, int& out, int lo, int hi) {
        if (const json* v = get(key)) {
            if (!v->is_number_integer() || v->get<int64_t>() < lo || v->get<int64_t>() > hi)
                fail(field(key), "expected an integer in [{}, {}], got {}", lo, hi, v->dump());
            out = v->get<int>();
        }
    }
    void number(const std::string& key, float& out) {
        if (const json* v = get(key)) {
            if (!v->is_number() || !std::isfinite(v->get<double>()))
                fail(field(key), "expected a finite number, got {}", v->dump());
            out = v->get<float>();
        }
    }
    void activation(const std::string& key, Activation& out) {
        if (const json* v = get(key)) {
            if (!v->is_string()) fail(field(key), "expected an activation name, got {}", v->dump());
            out = parse_activation(v->get<std::string>(), field(key));
        }
    }
    void finish() const {
        for (const auto& [key, value] : j_.items()) {
            bool known = false;
            for (const std::string& s : seen_) known = known || s == key;
            if (!known) {
                std::string expected;
                for (const std::string& s : seen_) expected += (expected.empty() ? "" : ", ") + s;
                fail(field(key), "unknown field (expected one of: {})", expected);
            }
        }
    }

private:
    const json& j_;
    std::string where_;
    std::vector<std::string> seen_;
};

json net_to_json(const NetConfig& n) {
    return {{"hidden", n.hidden},
            {"activation", activation_name(n.activation)},
            {"output_activation", activation_name(n.output_activation)}};
}

NetConfig net_from_json(const json& j, const std::string& where, NetConfig n,
                        int* code_width = nullptr) {
    ObjectReader r(j, where);
    if (const json* h = r.get("hidden")) {
        if (!h->is_array())
            fail(r.field("hidden"), "expected an array of widths, got {}", h->dump());
        n.hidden.clear();
        for (size_t i = 0; i < h->size(); ++i) {
            const json& w = (*h)[i];
            if (!w.is_number_integer() || w.get<int64_t>() < 1 || w.get<int64_t>() > 4096)
                fail(fmt::format("{}[{}]", r.field("hidden"), i),
                     "expected a width in [1, 4096], got {}", w.dump());
            n.hidden.push_back(w.get<int>());
        }
    }
    r.activation("activation", n.activation);
    r.activation("output_activation", n.output_activation);
    if (code_width) r.integer("code_width", *code_width, 1, 1024);
    r.finish();
    return n;
}

}  // namespace

json ModelConfig::to_json() const {
    json enc = net_to_json(encoder);
    enc["code_width"] = code_width;
    return {{"version", kVersion},
            {"seed", seed},
            {"features", features.to_json()},
            {"lighting", lighting.to_json()},
            {"skydome", skydome.to_json()},
            {"terms",
             {{"surface", terms.surface},
              {"subsurface", terms.subsurface},
              {"residual", terms.residual},
              {"field", terms.field},
              {"direct_code", terms.direct_code},
              {"learned_specular", terms.learned_specular},
              {"learned_scattering", terms.learned_scattering},
              {"roughness_correction", terms.roughness_correction},
              {"learned_gain", terms.learned_gain},
              {"signed_field", terms.signed_field},
              {"transfer_field", terms.transfer_field},
              {"transfer_residual", terms.transfer_residual},
              {"transmission", terms.transmission},
              {"diffusion", terms.diffusion},
              {"effective_albedo", terms.effective_albedo}}},
            {"encoder", enc},
            {"material", net_to_json(material)},
            {"field", net_to_json(field)},
            {"position_encoding",
             {{"frequencies", position_encoding.frequencies},
              {"include_input", position_encoding.include_input},
              {"material", position_encoding.material},
              {"field", position_encoding.field}}},
            {"shell", {{"samples", shell.samples}, {"depth_mm", shell.depth_mm}}},
            {"heads",
             {{"specular_max", heads.specular_max},
              {"roughness_log_range", heads.roughness_log_range},
              {"gain_log_range", heads.gain_log_range}}},
            {"diffusion",
             {{"width_scale", diffusion.width_scale}, {"albedo_width", diffusion.albedo_width}}}};
}

ModelConfig ModelConfig::from_json(const json& j, const std::string& where) {
    ModelConfig c;
    ObjectReader r(j, where);
    if (const json* v = r.get("version")) {
        if (!v->is_number_integer() || v->get<int64_t>() < 2 || v->get<int64_t>() > kVersion)
            fail(r.field("version"), "expected model config version 2 .. {}, got {}", kVersion,
                 v->dump());
        // Version 2 had no transfer field: its files mean the code field.
        if (v->get<int64_t>() < 3) c.terms.transfer_field = c.terms.transfer_residual = false;
        // Version 3 had no transmission term.
        if (v->get<int64_t>() < 4) c.terms.transmission = false;
        // Version 4 had no diffusion term.
        if (v->get<int64_t>() < 5) c.terms.diffusion = false;
        // Version 6 shaded the effective albedo (5 and 7 the map's).
        if (v->get<int64_t>() == 6) c.terms.effective_albedo = true;
        // Versions before 4 read their textures with one bilinear tap (a default: a file that
        // says otherwise in its features block keeps what it says).
        if (v->get<int64_t>() < 4) c.features.texture_filtering = false;
    }
    if (const json* v = r.get("seed")) {
        if (!v->is_number_unsigned() && !(v->is_number_integer() && v->get<int64_t>() >= 0))
            fail(r.field("seed"), "expected a non-negative integer, got {}", v->dump());
        c.seed = v->get<uint64_t>();
    }
    if (const json* v = r.get("features"))
        c.features = FeatureSettings::from_json(*v, r.field("features"), c.features);
    if (const json* v = r.get("lighting"))
        c.lighting = LightingSettings::from_json(*v, r.field("lighting"));
    if (const json* v = r.get("skydome")) {
        c.skydome = SkyDomeSettings::from_json(*v, r.field("skydome"));
    }
    if (const json* v = r.get("terms")) {
        ObjectReader t(*v, r.field("terms"));
        t.boolean("surface", c.terms.surface);
        t.boolean("subsurface", c.terms.subsurface);
        t.boolean("residual", c.terms.residual);
        t.boolean("field", c.terms.field);
        t.boolean("direct_code", c.terms.direct_code);
        t.boolean("learned_specular", c.terms.learned_specular);
        t.boolean("learned_scattering", c.terms.learned_scattering);
        t.boolean("roughness_correction", c.terms.roughness_correction);
        t.boolean("learned_gain", c.terms.learned_gain);
        t.boolean("signed_field", c.terms.signed_field);
        t.boolean("transfer_field", c.terms.transfer_field);
        t.boolean("transfer_residual", c.terms.transfer_residual);
        t.boolean("transmission", c.terms.transmission);
        t.boolean("diffusion", c.terms.diffusion);
        t.boolean("effective_albedo", c.terms.effective_albedo);
        t.finish();
    }
    if (const json* v = r.get("encoder"))
        c.encoder = net_from_json(*v, r.field("encoder"), c.encoder, &c.code_width);
    if (const json* v = r.get("material"))
        c.material = net_from_json(*v, r.field("material"), c.material);
    if (const json* v = r.get("field")) c.field = net_from_json(*v, r.field("field"), c.field);
    if (const json* v = r.get("position_encoding")) {
        ObjectReader p(*v, r.field("position_encoding"));
        p.integer("frequencies", c.position_encoding.frequencies, 0, 16);
        p.boolean("include_input", c.position_encoding.include_input);
        p.boolean("material", c.position_encoding.material);
        p.boolean("field", c.position_encoding.field);
        p.finish();
    }
    if (const json* v = r.get("shell")) {
        ObjectReader s(*v, r.field("shell"));
        s.integer("samples", c.shell.samples, 1, 64);
        s.number("depth_mm", c.shell.depth_mm);
        s.finish();
    }
    if (const json* v = r.get("heads")) {
        ObjectReader h(*v, r.field("heads"));
        h.number("specular_max", c.heads.specular_max);
        h.number("roughness_log_range", c.heads.roughness_log_range);
        h.number("gain_log_range", c.heads.gain_log_range);
        h.finish();
    }
    if (const json* v = r.get("diffusion")) {
        ObjectReader d(*v, r.field("diffusion"));
        d.number("width_scale", c.diffusion.width_scale);
        d.boolean("albedo_width", c.diffusion.albedo_width);
        d.finish();
    }
    r.finish();
    c.validate(where);
    return c;
}

void ModelConfig::validate(const std::string& where) const {
    features.validate(where + ":features");
    lighting.validate(where + ":lighting");
    skydome.validate(where + ":skydome");
    if (code_width < 1 || code_width > 1024)
        fail(where, "encoder.code_width is {}; expected 1 .. 1024", code_width);
    for (const auto* n : {&encoder, &material, &field})
        for (int w : n->hidden)
            if (w < 1 || w > 4096) fail(where, "a hidden width is {}; expected 1 .. 4096", w);
    if (position_encoding.frequencies < 0 || position_encoding.frequencies > 16)
        fail(where, "position_encoding.frequencies is {}; expected 0 .. 16",
             position_encoding.frequencies);
    if (shell.samples < 1 || shell.samples > 64)
        fail(where, "shell.samples is {}; expected 1 .. 64", shell.samples);
    if (!(shell.depth_mm > 0.0f) || !std::isfinite(shell.depth_mm))
        fail(where, "shell.depth_mm is {}; expected a positive depth", shell.depth_mm);
    if (!(heads.specular_max > 0.0f) || !std::isfinite(heads.specular_max))
        fail(where, "heads.specular_max is {}; expected > 0", heads.specular_max);
    if (!(heads.roughness_log_range >= 0.0f) || !std::isfinite(heads.roughness_log_range))
        fail(where, "heads.roughness_log_range is {}; expected >= 0", heads.roughness_log_range);
    if (!(heads.gain_log_range >= 0.0f) || !std::isfinite(heads.gain_log_range))
        fail(where, "heads.gain_log_range is {}; expected >= 0", heads.gain_log_range);
    if (!(diffusion.width_scale > 0.0f) || !(diffusion.width_scale <= 10.0f))
        fail(where, "diffusion.width_scale is {}; expected (0, 10]", diffusion.width_scale);
    if (!terms.surface && !terms.subsurface && !terms.residual && !terms.field)
        fail(where, "terms: every term of the shading equation is off; the image would be black");
}

int ModelConfig::material_input_width() const {
    return network_feature_width() + (position_encoding.material ? position_encoding.width() : 0);
}

ModelConfig::FieldColumns ModelConfig::field_columns() const {
    FieldColumns c;
    c.features = network_feature_width();
    c.encoding = position_encoding.field ? position_encoding.width() : 0;
    c.depth = shell.samples > 1 ? 1 : 0;
    c.codes = terms.transfer_field ? 0 : code_width + (terms.direct_code ? code_width : 0);
    return c;
}

int ModelConfig::field_outputs() const {
    return terms.transfer_field ? kFieldTransferCount : kFieldShCount;
}

std::vector<NetSpec> ModelConfig::networks() const {
    std::vector<NetSpec> out;
    auto add = [&](const char* name, const NetConfig& n, int in, int outw) {
        NetSpec s;
        s.name = name;
        s.widths.push_back(in);
        for (int w : n.hidden) s.widths.push_back(w);
        s.widths.push_back(outw);
        s.activation = n.activation;
        s.output_activation = n.output_activation;
        out.push_back(std::move(s));
    };
    if (has_encoder()) add("encoder", encoder, kTokenWidth, code_width);
    if (has_material()) add("material", material, material_input_width(), material_outputs());
    if (has_field()) add("field", field, field_input_width(), field_outputs());
    return out;
}

bool ModelConfig::operator==(const ModelConfig& o) const {
    return seed == o.seed && features == o.features && lighting == o.lighting &&
           skydome.to_json() == o.skydome.to_json() && terms == o.terms && encoder == o.encoder &&
           code_width == o.code_width && material == o.material && field == o.field &&
           position_encoding == o.position_encoding && shell == o.shell && heads == o.heads &&
           diffusion == o.diffusion;
}

}  // namespace lsf
