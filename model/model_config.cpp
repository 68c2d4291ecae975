#include "model/model_config.h"

#include "core/json.h"

#include "core/error.h"
#include "core/limits.h"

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

json net_to_json(const NetConfig& n) {
    return {{"hidden", n.hidden},
            {"activation", activation_name(n.activation)},
            {"output_activation", activation_name(n.output_activation)}};
}

void activation(JsonObject& r, std::string_view key, Activation& out) {
    if (const json* v = r.get(key)) {
        if (!v->is_string())
            fail(r.field(key), "expected an activation name, got {}", json_excerpt(*v));
        out = parse_activation(v->get<std::string>(), r.field(key));
    }
}

NetConfig net_from_json(JsonObject r, NetConfig n, int* code_width = nullptr) {
    if (const json* h = r.get("hidden")) {
        if (!h->is_array())
            fail(r.field("hidden"), "expected an array of widths, got {}", json_excerpt(*h));
        n.hidden.clear();
        for (size_t i = 0; i < h->size(); ++i) {
            const json& w = (*h)[i];
            if (!w.is_number_integer() || w.get<int64_t>() < std::numeric_limits<int>::min() ||
                w.get<int64_t>() > std::numeric_limits<int>::max())
                fail(fmt::format("{}[{}]", r.field("hidden"), i), "expected a width, got {}",
                     json_excerpt(w));
            n.hidden.push_back(w.get<int>());  // its range: ModelConfig::validate
        }
    }
    activation(r, "activation", n.activation);
    activation(r, "output_activation", n.output_activation);
    if (code_width) r.integer("code_width", *code_width);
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
              {"residual_specular", terms.residual_specular},
              {"env_specular", terms.env_specular},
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
             {{"width_scale", diffusion.width_scale},
              {"max_width_mm", diffusion.max_width_mm},
              {"albedo_width", diffusion.albedo_width}}}};
}

ModelConfig ModelConfig::from_json(const json& j, const std::string& where) {
    ModelConfig c;
    JsonObject r(j, where, "a JSON object (the model config)");
    int version = kVersion;
    r.integer("version", version);
    if (version < 2 || version > kVersion)
        fail(r.field("version"), "expected model config version 2 .. {}, got {}", kVersion,
             version);
    // Version 2 had no transfer field: its files mean the code field.
    if (version < 3) c.terms.transfer_field = c.terms.transfer_residual = false;
    // Version 3 had no transmission term.
    if (version < 4) c.terms.transmission = false;
    // Version 4 had no diffusion term.
    if (version < 5) c.terms.diffusion = false;
    // Version 6 shaded the effective albedo (5 and 7 the map's).
    if (version == 6) c.terms.effective_albedo = true;
    // Version 7 and before reflected only the lights in the specular.
    if (version < 8) c.terms.residual_specular = false;
    // Version 8 and before reflected the lights and the residual on every surface.
    if (version < 9) c.terms.env_specular = false;
    // Versions before 4 read their textures with one bilinear tap (a default: a file that says
    // otherwise in its features block keeps what it says).
    if (version < 4) c.features.texture_filtering = false;
    r.integer("seed", c.seed);
    if (const json* v = r.get("features"))
        c.features = FeatureSettings::from_json(*v, r.field("features"), c.features);
    if (const json* v = r.get("lighting"))
        c.lighting = LightingSettings::from_json(*v, r.field("lighting"));
    if (const json* v = r.get("skydome"))
        c.skydome = SkyDomeSettings::from_json(*v, r.field("skydome"));
    if (auto t = r.object("terms")) {
        t->boolean("surface", c.terms.surface);
        t->boolean("residual_specular", c.terms.residual_specular);
        t->boolean("env_specular", c.terms.env_specular);
        t->boolean("subsurface", c.terms.subsurface);
        t->boolean("residual", c.terms.residual);
        t->boolean("field", c.terms.field);
        t->boolean("direct_code", c.terms.direct_code);
        t->boolean("learned_specular", c.terms.learned_specular);
        t->boolean("learned_scattering", c.terms.learned_scattering);
        t->boolean("roughness_correction", c.terms.roughness_correction);
        t->boolean("learned_gain", c.terms.learned_gain);
        t->boolean("signed_field", c.terms.signed_field);
        t->boolean("transfer_field", c.terms.transfer_field);
        t->boolean("transfer_residual", c.terms.transfer_residual);
        t->boolean("transmission", c.terms.transmission);
        t->boolean("diffusion", c.terms.diffusion);
        t->boolean("effective_albedo", c.terms.effective_albedo);
        t->finish();
    }
    if (auto e = r.object("encoder")) c.encoder = net_from_json(*e, c.encoder, &c.code_width);
    if (auto m = r.object("material")) c.material = net_from_json(*m, c.material);
    if (auto f = r.object("field")) c.field = net_from_json(*f, c.field);
    if (auto p = r.object("position_encoding")) {
        p->integer("frequencies", c.position_encoding.frequencies);
        p->boolean("include_input", c.position_encoding.include_input);
        p->boolean("material", c.position_encoding.material);
        p->boolean("field", c.position_encoding.field);
        p->finish();
    }
    if (auto sh = r.object("shell")) {
        sh->integer("samples", c.shell.samples);
        sh->number("depth_mm", c.shell.depth_mm);
        sh->finish();
    }
    if (auto h = r.object("heads")) {
        h->number("specular_max", c.heads.specular_max);
        h->number("roughness_log_range", c.heads.roughness_log_range);
        h->number("gain_log_range", c.heads.gain_log_range);
        h->finish();
    }
    if (auto d = r.object("diffusion")) {
        d->number("width_scale", c.diffusion.width_scale);
        d->number("max_width_mm", c.diffusion.max_width_mm);
        d->boolean("albedo_width", c.diffusion.albedo_width);
        d->finish();
    }
    r.finish();
    c.validate(where);
    return c;
}

void ModelConfig::validate(const std::string& where) const {
    features.validate(json_join(where, "features"));
    lighting.validate(json_join(where, "lighting"));
    skydome.validate(json_join(where, "skydome"));
    auto check = [&](bool ok, std::string_view path, std::string_view expected, auto value) {
        require_field(ok, where, path, expected, value);
    };
    check(code_width >= 1 && code_width <= 1024, "encoder.code_width", "1 .. 1024", code_width);
    for (const auto& [name, n] : {std::pair<const char*, const NetConfig*>{"encoder", &encoder},
                                  {"material", &material},
                                  {"field", &field}})
        for (size_t i = 0; i < n->hidden.size(); ++i)
            check(n->hidden[i] >= 1 && n->hidden[i] <= 4096, fmt::format("{}.hidden[{}]", name, i),
                  "a width in [1, 4096]", n->hidden[i]);
    check(position_encoding.frequencies >= 0 && position_encoding.frequencies <= 16,
          "position_encoding.frequencies", "0 .. 16", position_encoding.frequencies);
    check(shell.samples >= 1 && shell.samples <= 64, "shell.samples", "1 .. 64", shell.samples);
    check(shell.depth_mm > 0.0f && std::isfinite(shell.depth_mm), "shell.depth_mm",
          "a positive depth", shell.depth_mm);
    check(heads.specular_max > 0.0f && std::isfinite(heads.specular_max), "heads.specular_max",
          "> 0", heads.specular_max);
    check(heads.roughness_log_range >= 0.0f && std::isfinite(heads.roughness_log_range),
          "heads.roughness_log_range", ">= 0", heads.roughness_log_range);
    check(heads.gain_log_range >= 0.0f && std::isfinite(heads.gain_log_range),
          "heads.gain_log_range", ">= 0", heads.gain_log_range);
    check(diffusion.width_scale > 0.0f && diffusion.width_scale <= 10.0f, "diffusion.width_scale",
          "(0, 10]", diffusion.width_scale);
    check(diffusion.max_width_mm > 0.0f && diffusion.max_width_mm <= 50.0f,
          "diffusion.max_width_mm", "(0, 50]", diffusion.max_width_mm);
    if (!terms.surface && !terms.subsurface && !terms.residual && !terms.field)
        fail(json_join(where, "terms"),
             "every term of the shading equation is off; the image would be black");
    // A checkpoint's config builds its model before its state is read (core/limits.h).
    int64_t parameters = 0;
    for (const NetSpec& n : networks())
        for (int l = 0; l < n.layers(); ++l)
            parameters += int64_t(n.widths[size_t(l)] + 1) * n.widths[size_t(l) + 1];
    if (parameters > kMaxModelParameters)
        fail(json_object_path(where), "the networks hold {} parameters, more than the limit of {}",
             parameters, kMaxModelParameters);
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
