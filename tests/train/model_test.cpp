// The whole model (train/model.h): gradients of a full forward against central differences in
// float64, scale equivariance under k x HDRI, equality with a core-only reference evaluation
// (what the runtime computes), the config switches, the config JSON and the state dict.
#include "train/model.h"

#include "autodiff/ops.h"
#include "core/error.h"
#include "model_fixtures.h"
#include "train/shading_op.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <set>

namespace lsf::train {
namespace {

using ad::DType;
using ad::Shape;
using ad::Tensor;

struct World {
    ModelConfig cfg;
    std::unique_ptr<test::FixtureScene> scene;
    std::vector<std::shared_ptr<const PreparedLighting>> lightings;

    explicit World(const ModelConfig& c,
                   std::vector<EnvMap> envs = {test::fixture_env(),
                                               test::fixture_env(0.3f, 200.0f)})
        : cfg(c), scene(test::fixture_scene(c)) {
        for (const EnvMap& e : envs)
            lightings.push_back(
                std::make_shared<PreparedLighting>(prepare_lighting(e, cfg.skydome, cfg.lighting)));
    }

    // Every masked pixel once per lighting (row r of lighting l at l * pixels + r).
    Batch batch(DType dtype, int max_rows = 1 << 30) const {
        std::vector<SampleRow> rows;
        const int F = cfg.feature_width();
        const int P = std::min<int>(int(scene->pixels.size()), max_rows);
        for (int l = 0; l < int(lightings.size()); ++l)
            for (int r = 0; r < P; ++r) {
                const GBufferSample& px = scene->pixels[size_t(r)];
                SampleRow s;
                s.features = scene->rows.data() + size_t(r) * F;
                s.visibility = &scene->cache;
                s.tri = scene->asset.mesh.triangles[size_t(px.tri)];
                s.bary = px.bary;
                s.lighting = l;
                rows.push_back(s);
            }
        return make_batch(cfg, rows, lightings, dtype);
    }
};

std::vector<double> forward_values(const Model& m, const Batch& b) {
    ad::Tape tape;
    ad::NoGrad ng(tape);
    return m.forward(b, tape).to_vector();
}

// ---- gradients -------------------------------------------------------------------------------

// Central differences in float64 (h = 1e-6 max(1, |w|)): truncation and rounding errors ~1e-9
// relative; a ReLU or clamp kink within h of a weight's perturbation would break this, which the
// fixed seeds avoid (the test is deterministic).
constexpr double kModelGradRelTol = 1e-5;
constexpr double kModelGradAbsTol = 1e-8;

void check_model_gradients(const ModelConfig& cfg, const std::string& label) {
    World w(cfg);
    Model model(cfg, DType::F64);
    const Batch b = w.batch(DType::F64, 6);
    const int64_t N = b.rows();
    ad::Rng rng(11);
    Tensor u = Tensor::empty(Shape{N, 3}, DType::F64);
    for (int64_t i = 0; i < u.numel(); ++i) u.data<double>()[i] = rng.uniform(-1.0, 1.0);
    auto objective = [&]() {
        const std::vector<double> y = forward_values(model, b);
        double s = 0.0;
        for (size_t i = 0; i < y.size(); ++i) s += u.data<double>()[i] * y[i];
        return s;
    };
    model.parameters().zero_grad();
    {
        ad::Tape tape;
        const Tensor y = model.forward(b, tape);
        tape.backward(y, tape.constant(u));
    }
    int64_t checked = 0, nonzero = 0;
    for (ad::Parameter& p : model.parameters()) {
        double* v = p.value.data<double>();
        for (int64_t i = 0; i < p.value.numel(); ++i) {
            const double x0 = v[i];
            const double h = 1e-6 * std::max(1.0, std::abs(x0));
            v[i] = x0 + h;
            const double sp = objective();
            v[i] = x0 - h;
            const double sm = objective();
            v[i] = x0;
            const double fd = (sp - sm) / (2 * h);
            const double an = p.grad.data<double>()[i];
            ASSERT_LE(std::abs(fd - an),
                      kModelGradAbsTol + kModelGradRelTol * std::max(std::abs(fd), std::abs(an)))
                << label << ": " << p.name << "[" << i << "]: analytic " << an
                << ", central difference " << fd;
            ++checked;
            nonzero += an != 0.0;
        }
    }
    EXPECT_GT(checked, 100) << label;
    EXPECT_GT(nonzero, checked / 2) << label << ": most parameters should receive a gradient";
}

TEST(Model, GradcheckWholeForwardFloat64) { check_model_gradients(test::tiny_config(), "default"); }

TEST(Model, GradcheckWithShellAndPositionEncoding) {
    ModelConfig c = test::tiny_config();
    c.shell.samples = 3;
    c.position_encoding.frequencies = 2;
    c.position_encoding.material = true;
    check_model_gradients(c, "shell+pe");
}

TEST(Model, GradcheckCodeField) {
    ModelConfig c = test::tiny_config();
    c.terms.transfer_field = false;
    check_model_gradients(c, "code field");
}

TEST(Model, GradcheckTransferField) {
    ModelConfig c = test::tiny_config();
    c.terms.transfer_field = true;
    c.terms.transfer_residual = false;
    check_model_gradients(c, "transfer");
    c.shell.samples = 2;
    check_model_gradients(c, "transfer+shell");
}

// ---- transfer field: linear in the environment
// ---------------------------------------------------

// A field-only model's output for environments A, B and A + B (pixel sums of two maps).
std::array<std::vector<double>, 3> field_only_outputs(bool transfer) {
    ModelConfig c = test::tiny_config();
    c.terms.surface = c.terms.subsurface = c.terms.residual = false;
    c.terms.transfer_field = transfer;
    // The whole map's SH: the residual's depends on which cells the SkyDome keeps, which is
    // not linear in the map.
    c.terms.transfer_residual = false;
    Image a = Image::rgb(32, 16), b = Image::rgb(32, 16), ab = Image::rgb(32, 16);
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 32; ++x) {
            const Vec3f va(0.2f + 0.05f * float(y), 0.4f, 0.6f + (x < 8 ? 2.0f : 0.0f));
            const Vec3f vb(1.5f * float(x % 5 == 0), 0.1f + 0.02f * float(x), 0.3f);
            a.set_rgb(x, y, va);
            b.set_rgb(x, y, vb);
            ab.set_rgb(x, y, va + vb);
        }
    World w(c, {EnvMap(a, 0.0f, 1.0f), EnvMap(b, 0.0f, 1.0f), EnvMap(ab, 0.0f, 1.0f)});
    Model model(c, DType::F64);
    const std::vector<double> y = forward_values(model, w.batch(DType::F64));
    const size_t third = y.size() / 3;
    return {std::vector<double>(y.begin(), y.begin() + long(third)),
            std::vector<double>(y.begin() + long(third), y.begin() + long(2 * third)),
            std::vector<double>(y.begin() + long(2 * third), y.end())};
}

// Light transport is linear in the environment; a transfer field keeps that by construction
// (model/model_config.h), a field of lighting codes does not: out(A + B) = out(A) + out(B) for
// the transfer field only, on every channel the outer clamp leaves alone.
TEST(Model, TransferFieldIsLinearInTheEnvironment) {
    for (bool transfer : {true, false}) {
        const auto [ya, yb, yab] = field_only_outputs(transfer);
        double worst = 0.0;
        int compared = 0;
        for (size_t i = 0; i < ya.size(); ++i) {
            if (!(ya[i] > 0.0 && yb[i] > 0.0 && yab[i] > 0.0)) continue;  // clamped somewhere
            worst = std::max(worst, std::abs(yab[i] - ya[i] - yb[i]) / yab[i]);
            ++compared;
        }
        ASSERT_GT(compared, int(ya.size() / 4)) << "transfer " << transfer;
        if (transfer)
            EXPECT_LT(worst, 1e-6);  // the environment SH is stored in float (PreparedLighting)
        else
            EXPECT_GT(worst, 1e-3) << "a code field happened to be linear: the test shows nothing";
    }
}

// ---- scale equivariance ------------------------------------------------------------------------

// Networks in float32: the normalised inputs of k x HDRI equal those of the HDRI up to one float
// rounding (~6e-8), which the networks and the equation carry through at a few ulps.
constexpr double kScaleRelTol = 1e-5;

TEST(Model, ScaleEquivariance) {
    for (float k : {1e-4f, 3.0f, 1e4f}) {
        ModelConfig cfg = test::tiny_config();
        World w(cfg, {test::fixture_env(1.0f, 30.0f), test::fixture_env(k, 30.0f)});
        ASSERT_EQ(w.lightings[0]->lights.size(), w.lightings[1]->lights.size());
        Model model(cfg, DType::F32);
        const Batch b = w.batch(DType::F32);
        const std::vector<double> y = forward_values(model, b);
        const size_t half = y.size() / 2;
        double max_y = 0.0;
        for (size_t i = 0; i < half; ++i) {
            EXPECT_NEAR(y[half + i] / k, y[i], kScaleRelTol * std::abs(y[i]) + 1e-30)
                << "k " << k << " element " << i;
            max_y = std::max(max_y, y[i]);
        }
        EXPECT_GT(max_y, 0.0);
    }
}

TEST(Model, BlackHdriGivesABlackImage) {
    ModelConfig cfg = test::tiny_config();
    World w(cfg, {EnvMap::constant(Vec3f::Zero())});
    EXPECT_EQ(w.lightings[0]->energy, 0.0);
    Model model(cfg);
    for (double v : forward_values(model, w.batch(DType::F32))) EXPECT_EQ(v, 0.0);
}

// ---- a core-only reference (what the runtime computes) ----------------------------------------

std::vector<float> mlp_ref(const NetSpec& spec, const std::map<std::string, Tensor>& sd,
                           std::vector<float> x) {
    for (int l = 0; l < spec.layers(); ++l) {
        const Tensor& W = sd.at(spec.weight_name(l));
        const Tensor& B = sd.at(spec.bias_name(l));
        const int in = spec.widths[size_t(l)], out = spec.widths[size_t(l + 1)];
        std::vector<float> y(static_cast<size_t>(out));
        const Activation act = l + 1 == spec.layers() ? spec.output_activation : spec.activation;
        for (int o = 0; o < out; ++o) {
            double a = B.data<float>()[o];
            for (int i = 0; i < in; ++i) a += double(W.data<float>()[o * in + i]) * x[size_t(i)];
            y[size_t(o)] = apply_activation(act, float(a));
        }
        x = std::move(y);
    }
    return x;
}

std::vector<float> code_ref(const NetSpec& enc, const std::map<std::string, Tensor>& sd,
                            const std::vector<float>& tokens, const std::vector<float>& weights,
                            int D) {
    const int T = int(weights.size());
    std::vector<float> emb(size_t(T) * D), z(size_t(D), 0.0f);
    for (int t = 0; t < T; ++t) {
        const std::vector<float> e =
            mlp_ref(enc, sd,
                    std::vector<float>(tokens.begin() + t * kTokenWidth,
                                       tokens.begin() + (t + 1) * kTokenWidth));
        std::copy(e.begin(), e.end(), emb.begin() + size_t(t) * D);
    }
    pool_tokens(emb.data(), weights.data(), T, D, z.data());
    return z;
}

// Float32 GEMMs and sums in different orders: ~1e-6 relative; the runtime contract is 1e-4.
constexpr double kReferenceRelTol = 2e-5;

void check_core_only_reference(bool transfer) {
    ModelConfig cfg = test::tiny_config();
    cfg.terms.transfer_field = transfer;
    cfg.shell.samples = 2;
    cfg.position_encoding.frequencies = 1;
    World w(cfg);
    Model model(cfg, DType::F32);
    const Batch b = w.batch(DType::F32);
    const std::vector<double> y = forward_values(model, b);
    const auto sd = model.state_dict();
    std::map<std::string, NetSpec> nets;
    for (const NetSpec& n : cfg.networks()) nets[n.name] = n;
    const FeatureLayout L = FeatureLayout::make(cfg.features);
    const int D = cfg.code_width;
    for (int64_t r = 0; r < b.rows(); ++r) {
        const float* row = b.features.data<float>() + r * L.count;
        const PreparedLighting& P = *b.lightings[size_t(b.lighting[size_t(r)])];
        std::vector<float> x_net(row, row + L.network_count);
        const std::vector<float> raw = mlp_ref(nets.at("material"), sd, x_net);
        const MaterialValues<float> mv = material_heads(cfg, raw.data());
        std::vector<float> z, zd;
        if (!transfer) {
            z = code_ref(nets.at("encoder"), sd, P.env_tokens, P.env_weights, D);
            zd = code_ref(nets.at("encoder"), sd, P.light_tokens, P.light_weights, D);
        }
        std::vector<float> field;
        for (int j = 0; j < cfg.shell.samples; ++j) {
            std::vector<float> in = x_net;
            const float d = shell_depth_m(cfg.shell, j);
            Vec3f p;
            for (int c = 0; c < 3; ++c)
                p[c] = row[L.position + c] - d * row[L.inv_half_extent] * row[L.n_geometric + c];
            std::vector<float> pe(static_cast<size_t>(cfg.position_encoding.width()));
            position_encode(cfg.position_encoding, p, pe.data());
            in.insert(in.end(), pe.begin(), pe.end());
            in.push_back(d / (cfg.shell.depth_mm * 1e-3f));
            in.insert(in.end(), z.begin(), z.end());
            in.insert(in.end(), zd.begin(), zd.end());
            std::vector<float> raw_field = mlp_ref(nets.at("field"), sd, in);
            if (transfer) {  // model/model_config.h's formula, spelled out independently
                const std::array<float, 27>& env = P.residual_sh;  // transfer_residual default
                std::vector<float> sh(kFieldShCount, 0.0f);
                for (int kk = 0; kk < kFieldShCoeffs; ++kk)
                    for (int ch = 0; ch < 3; ++ch)
                        for (int i = 0; i < 9; ++i)
                            sh[size_t(kk * 3 + ch)] +=
                                raw_field[size_t(kk * 9 + i)] * env[size_t(i * 3 + ch)];
                raw_field = sh;
            }
            for (float v : raw_field) field.push_back(v * P.field_scale());
        }
        const ShadeGeometry<float> g = shade_geometry_from_row(L, row, cfg.terms.effective_albedo);
        ShadeInputs<float> si;
        si.n = g.n;
        si.wo = g.wo;
        si.albedo = g.albedo;
        si.roughness = g.roughness;
        si.eta = g.ior;
        set_material(si, mv);
        si.field_sh = field.data();
        si.field_samples = cfg.shell.samples;
        si.visibility = b.visibility.data<float>() + r * b.visibility.dim(1);
        si.residual = &P.lights.residual;
        si.terms = cfg.terms.shade_terms();
        const Vec3f ref = shade_sample(si, lights_view(P.lights));
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(y[size_t(r * 3 + c)], ref[c], kReferenceRelTol * std::abs(ref[c]) + 1e-12)
                << (transfer ? "transfer" : "code") << " field, row " << r << " channel " << c;
    }
}

TEST(Model, MatchesACoreOnlyReferenceEvaluation) {
    check_core_only_reference(/*transfer=*/true);
    check_core_only_reference(/*transfer=*/false);
}

// ---- switches ----------------------------------------------------------------------------------

std::set<std::string> param_names(const Model& m) {
    std::set<std::string> s;
    for (const ad::Parameter& p : m.parameters()) s.insert(p.name);
    return s;
}
bool has_net(const Model& m, const std::string& net) {
    for (const std::string& n : param_names(m))
        if (n.rfind(net + ".", 0) == 0) return true;
    return false;
}

TEST(Model, EveryComponentSwitchChangesTheGraphAsDocumented) {
    // The code field, whose switches (codes, direct code) are the most; the transfer field's
    // graph is the block below.
    ModelConfig base = test::tiny_config();
    base.terms.transfer_field = false;
    World w(base);
    const Batch b = w.batch(DType::F32, 10);
    const int64_t N = b.rows();
    Model m0(base);
    const std::vector<double> y0 = forward_values(m0, b);
    EXPECT_TRUE(has_net(m0, "encoder") && has_net(m0, "material") && has_net(m0, "field"));
    const int field_in = base.field_input_width();
    EXPECT_EQ(field_in, base.network_feature_width() + 2 * base.code_width);

    auto run = [&](const ModelConfig& c) {
        auto m = std::make_unique<Model>(c);
        ad::Tape tape;
        ad::NoGrad ng(tape);
        ModelOutputs o = m->forward_all(b, tape);
        struct R {
            std::unique_ptr<Model> model;
            std::vector<double> rgb, material, field;
            bool has_code, has_direct;
        };
        return R{std::move(m),        o.rgb.to_vector(),         o.material.to_vector(),
                 o.field.to_vector(), o.lighting_code.defined(), o.direct_code.defined()};
    };
    auto differs = [&](const std::vector<double>& y) {
        for (size_t i = 0; i < y.size(); ++i)
            if (y[i] != y0[i]) return true;
        return false;
    };

    {  // No field: no encoder, no field net, zero field, no codes.
        ModelConfig c = base;
        c.terms.field = false;
        auto r = run(c);
        EXPECT_FALSE(has_net(*r.model, "encoder"));
        EXPECT_FALSE(has_net(*r.model, "field"));
        EXPECT_FALSE(r.has_code);
        for (double v : r.field) EXPECT_EQ(v, 0.0);
        EXPECT_TRUE(differs(r.rgb));
    }
    {  // Transfer field: no encoder, no codes in the field input, 36 outputs a sample, mapped
       // to the 12 field SH numbers.
        for (bool residual : {false, true}) {
            ModelConfig c = base;
            c.terms.transfer_field = true;
            c.terms.transfer_residual = residual;
            auto r = run(c);
            EXPECT_FALSE(has_net(*r.model, "encoder"));
            EXPECT_EQ(r.model->field()->layer(0).config().in, base.network_feature_width());
            EXPECT_EQ(r.model->field()->layer(int(r.model->field()->num_layers()) - 1).config().out,
                      kFieldTransferCount);
            EXPECT_FALSE(r.has_code);
            EXPECT_EQ(r.field.size(), size_t(N) * kFieldShCount);
            EXPECT_TRUE(differs(r.rgb));
        }
    }
    {  // No direct code: the field input loses code_width columns.
        ModelConfig c = base;
        c.terms.direct_code = false;
        auto r = run(c);
        EXPECT_EQ(r.model->field()->layer(0).config().in, field_in - base.code_width);
        EXPECT_FALSE(r.has_direct);
        EXPECT_TRUE(r.has_code);
        EXPECT_TRUE(differs(r.rgb));
    }
    {  // Fixed specular strength: s = 1, 13 material outputs.
        ModelConfig c = base;
        c.terms.learned_specular = false;
        auto r = run(c);
        EXPECT_EQ(r.model->material()->config().widths.back(), 13);
        for (int64_t i = 0; i < N; ++i) EXPECT_EQ(r.material[size_t(i * kMaterialValues)], 1.0);
        EXPECT_TRUE(differs(r.rgb));
    }
    {  // No learned scattering: sigma = 0 (Lambert cosine).
        ModelConfig c = base;
        c.terms.learned_scattering = false;
        auto r = run(c);
        EXPECT_EQ(r.model->material()->config().widths.back(), 11);
        for (int64_t i = 0; i < N; ++i)
            for (int k = 1; k < 4; ++k) EXPECT_EQ(r.material[size_t(i * kMaterialValues + k)], 0.0);
        EXPECT_TRUE(differs(r.rgb));
    }
    {  // No roughness correction: rf = 1.
        ModelConfig c = base;
        c.terms.roughness_correction = false;
        auto r = run(c);
        for (int64_t i = 0; i < N; ++i) EXPECT_EQ(r.material[size_t(i * kMaterialValues + 4)], 1.0);
        EXPECT_TRUE(differs(r.rgb));
    }
    {  // No diffuse gain: gamma = 1.
        ModelConfig c = base;
        c.terms.learned_gain = false;
        auto r = run(c);
        EXPECT_EQ(r.model->material()->config().widths.back(), 11);
        for (int64_t i = 0; i < N; ++i)
            for (int k = 5; k < 8; ++k) EXPECT_EQ(r.material[size_t(i * kMaterialValues + k)], 1.0);
        EXPECT_TRUE(differs(r.rgb));
    }
    // No transmission (tau = 0, columns 8-10) or no diffusion (beta = 0, columns 11-13): 11
    // material outputs, the term's columns 0.
    for (const auto& [term, first] :
         {std::pair{&ModelTerms::transmission, 8}, std::pair{&ModelTerms::diffusion, 11}}) {
        ModelConfig c = base;
        c.terms.*term = false;
        auto r = run(c);
        EXPECT_EQ(r.model->material()->config().widths.back(), 11) << "column " << first;
        for (int64_t i = 0; i < N; ++i)
            for (int k = first; k < first + 3; ++k)
                EXPECT_EQ(r.material[size_t(i * kMaterialValues + k)], 0.0) << "column " << k;
    }
    {  // No material outputs at all: no material net.
        ModelConfig c = base;
        c.terms.learned_specular = c.terms.learned_scattering = c.terms.roughness_correction =
            c.terms.learned_gain = c.terms.transmission = c.terms.diffusion = false;
        auto r = run(c);
        EXPECT_FALSE(has_net(*r.model, "material"));
        EXPECT_TRUE(differs(r.rgb));
    }
    for (int term = 0; term < 3; ++term) {  // Equation terms: the image loses that term.
        ModelConfig c = base;
        (term == 0 ? c.terms.surface : term == 1 ? c.terms.subsurface : c.terms.residual) = false;
        auto r = run(c);
        EXPECT_EQ(param_names(*r.model), param_names(m0));
        EXPECT_TRUE(differs(r.rgb)) << "term " << term;
        for (size_t i = 0; i < r.rgb.size(); ++i) EXPECT_LE(r.rgb[i], y0[i] * (1 + 1e-6) + 1e-12);
    }
    {  // Shell samples: S x 12 field outputs and a depth input.
        ModelConfig c = base;
        c.shell.samples = 3;
        auto r = run(c);
        EXPECT_EQ(r.field.size(), size_t(N * 3 * kFieldShCount));
        EXPECT_EQ(r.model->field()->layer(0).config().in, field_in + 1);
        EXPECT_TRUE(differs(r.rgb));
    }
    {  // Position encoding: (3 + 6 F) more field inputs (and material inputs when asked).
        ModelConfig c = base;
        c.position_encoding.frequencies = 2;
        c.position_encoding.material = true;
        auto r = run(c);
        EXPECT_EQ(r.model->field()->layer(0).config().in, field_in + 15);
        EXPECT_EQ(r.model->material()->layer(0).config().in, base.material_input_width() + 15);
        EXPECT_TRUE(differs(r.rgb));
    }
    {  // Feature groups off: narrower inputs.
        ModelConfig c = base;
        c.features.visibility = false;
        World w2(c);
        Model m(c);
        EXPECT_EQ(m.material()->layer(0).config().in, base.material_input_width() - 10);
        EXPECT_EQ(forward_values(m, w2.batch(DType::F32, 4)).size(), size_t(4 * 3 * 2));
    }
}

TEST(Model, ShellJitterMovesOnlyTheShellSamples) {
    ModelConfig c = test::tiny_config();
    c.shell.samples = 3;
    c.position_encoding.frequencies = 2;
    World w(c);
    Model m(c);
    Batch b = w.batch(DType::F32, 6);
    const std::vector<double> eval = forward_values(m, b);
    ad::Rng rng(5);
    fill_shell_jitter(b, c, rng);
    ASSERT_EQ(b.shell_jitter.shape(), (Shape{b.rows(), 2}));
    const std::vector<double> jittered = forward_values(m, b);
    EXPECT_NE(eval, jittered);
    // All jitters 0.5 is the evaluation placement.
    b.shell_jitter.fill(0.5);
    EXPECT_EQ(forward_values(m, b), eval);
}

// ---- config and state --------------------------------------------------------------------------

TEST(ModelConfig, JsonRoundTrip) {
    ModelConfig c = test::tiny_config();
    c.seed = 1234567;
    c.features.thickness_max_mm = 20.0f;
    c.lighting.colour_encoding = ColourEncoding::Linear;
    c.skydome.tau_I = 50.0f;
    c.terms.direct_code = false;
    c.terms.roughness_correction = false;
    c.terms.transfer_field = true;
    c.field.activation = Activation::Softplus;
    c.material.output_activation = Activation::Tanh;
    c.encoder.hidden = {8, 4};
    c.position_encoding.frequencies = 3;
    c.shell = {4, 1.5f};
    c.diffusion.albedo_width = !c.diffusion.albedo_width;
    c.heads.specular_max = 3.0f;
    const std::string text = c.to_json().dump();
    const ModelConfig back = ModelConfig::from_json(nlohmann::json::parse(text));
    EXPECT_TRUE(back == c) << text << "\nvs\n" << back.to_json().dump();
    EXPECT_EQ(back.to_json(), c.to_json());
    EXPECT_TRUE(ModelConfig::from_json(nlohmann::json::object()) == ModelConfig());
    ModelConfig off = c;
    off.terms.transmission = false;
    off.terms.effective_albedo = true;  // a version-6 model, saved again
    off.diffusion.width_scale = 2.0f;
    EXPECT_TRUE(ModelConfig::from_json(off.to_json()) == off);
}

TEST(ModelConfig, OlderVersionsReadAsTheModelsTheyWere) {
    // Version 7 shades the map's albedo (the ground truth shows it); version 6 files shade the
    // effective albedo; version 5 files the map's albedo; version 4 files have no diffusion term
    // either; version 3 files no transmission; version 2 files also mean the code field.
    EXPECT_EQ(ModelConfig::kVersion, 9);
    // Version 9 mirrors the prefiltered map on smooth surfaces; version 8 files do not, unless
    // they say so.
    EXPECT_TRUE(ModelConfig().terms.env_specular);
    EXPECT_FALSE(ModelConfig::from_json({{"version", 8}}).terms.env_specular);
    EXPECT_TRUE(ModelConfig::from_json({{"version", 8}, {"terms", {{"env_specular", true}}}})
                    .terms.env_specular);
    // Version 8 reflects the residual SH in the specular; version 7 files reflect the lights.
    EXPECT_TRUE(ModelConfig().terms.residual_specular);
    EXPECT_FALSE(ModelConfig::from_json({{"version", 7}}).terms.residual_specular);
    EXPECT_TRUE(ModelConfig::from_json({{"version", 8}}).terms.residual_specular);
    EXPECT_TRUE(ModelConfig().terms.transmission);
    EXPECT_TRUE(ModelConfig().terms.diffusion);
    EXPECT_FALSE(ModelConfig().terms.effective_albedo);
    EXPECT_FALSE(ModelConfig::from_json({{"version", 7}}).terms.effective_albedo);
    EXPECT_TRUE(ModelConfig::from_json({{"version", 6}}).terms.effective_albedo);
    EXPECT_FALSE(ModelConfig::from_json({{"version", 6}, {"terms", {{"effective_albedo", false}}}})
                     .terms.effective_albedo);
    // diffusion.albedo_width is an option of version 6, off unless a file says so.
    EXPECT_FALSE(ModelConfig::from_json({{"version", 6}}).diffusion.albedo_width);
    EXPECT_TRUE(ModelConfig::from_json({{"version", 6}, {"diffusion", {{"albedo_width", true}}}})
                    .diffusion.albedo_width);
    const ModelConfig v5 = ModelConfig::from_json({{"version", 5}});
    EXPECT_FALSE(v5.terms.effective_albedo);
    EXPECT_TRUE(v5.terms.diffusion);
    EXPECT_EQ(v5.material_outputs(), ModelConfig().material_outputs());
    EXPECT_TRUE(ModelConfig::from_json({{"version", 5}, {"terms", {{"effective_albedo", true}}}})
                    .terms.effective_albedo);
    const ModelConfig v4 = ModelConfig::from_json({{"version", 4}});
    EXPECT_FALSE(v4.terms.diffusion);
    EXPECT_FALSE(v4.terms.effective_albedo);
    EXPECT_TRUE(v4.terms.transmission);
    EXPECT_TRUE(v4.features.texture_filtering);
    EXPECT_EQ(v4.material_outputs(), ModelConfig().material_outputs() - 3);
    const ModelConfig v3 = ModelConfig::from_json({{"version", 3}});
    EXPECT_FALSE(v3.terms.transmission);
    EXPECT_FALSE(v3.terms.diffusion);
    EXPECT_FALSE(v3.features.texture_filtering) << "version 3 read textures with one tap";
    // A version's default is only a default: what the file's features block says wins, in
    // either order of the keys (it was overwritten by the version default once).
    EXPECT_TRUE(
        ModelConfig::from_json({{"version", 3}, {"features", {{"texture_filtering", true}}}})
            .features.texture_filtering);
    EXPECT_TRUE(
        ModelConfig::from_json(
            nlohmann::json::parse(R"({"features": {"texture_filtering": true}, "version": 3})"))
            .features.texture_filtering);
    EXPECT_FALSE(ModelConfig::from_json({{"version", 3}, {"features", {{"curvature", true}}}})
                     .features.texture_filtering);
    EXPECT_TRUE(ModelConfig().features.texture_filtering);
    EXPECT_TRUE(v3.terms.transfer_field);
    EXPECT_EQ(v3.material_outputs(), ModelConfig().material_outputs() - 6);
    const ModelConfig v2 = ModelConfig::from_json({{"version", 2}});
    EXPECT_FALSE(v2.terms.transmission);
    EXPECT_FALSE(v2.terms.transfer_field);
    EXPECT_TRUE(ModelConfig::from_json({{"version", 3}, {"terms", {{"transmission", true}}}})
                    .terms.transmission);
    EXPECT_TRUE(
        ModelConfig::from_json({{"version", 4}, {"terms", {{"diffusion", true}}}}).terms.diffusion);
}

TEST(ModelConfig, RejectsBadFieldsNamingThem) {
    auto message = [](const nlohmann::json& j) -> std::string {
        try {
            ModelConfig::from_json(j, "w.lsfw:model");
        } catch (const Error& e) {
            return e.what();
        }
        return "";
    };
    EXPECT_NE(message({{"feild", {}}}).find("w.lsfw:model.feild"), std::string::npos);
    EXPECT_NE(message({{"field", {{"hidden", {32, -1}}}}}).find("field.hidden[1]"),
              std::string::npos);
    EXPECT_NE(message({{"field", {{"activation", "gelu"}}}}).find("gelu"), std::string::npos);
    EXPECT_NE(message({{"terms", {{"field", "yes"}}}}).find("terms.field"), std::string::npos);
    EXPECT_NE(message({{"version", 99}}).find("version"), std::string::npos);
    EXPECT_NE(message({{"shell", {{"samples", 0}}}}).find("shell.samples"), std::string::npos);
    EXPECT_NE(message({{"diffusion", {{"width_scale", 0}}}}).find("diffusion.width_scale"),
              std::string::npos);
    EXPECT_NE(message({{"diffusion", {{"width", 1}}}}).find("width"), std::string::npos);
    EXPECT_NE(message({{"diffusion", {{"max_width_mm", 0}}}}).find("diffusion.max_width_mm"),
              std::string::npos);
    EXPECT_NE(message({{"diffusion", {{"max_width_mm", 80}}}}).find("(0, 50]"), std::string::npos);
    EXPECT_NE(
        message(
            {{"terms",
              {{"surface", false}, {"subsurface", false}, {"residual", false}, {"field", false}}}})
            .find("black"),
        std::string::npos);
    EXPECT_NE(message({{"version", 1}}).find("version"), std::string::npos);
}

TEST(Model, StateDictNamesShapesAndRoundTrip) {
    const ModelConfig cfg = test::tiny_config();
    Model a(cfg);
    const auto sd = a.state_dict();
    std::set<std::string> expected;
    for (const NetSpec& n : cfg.networks())
        for (int l = 0; l < n.layers(); ++l) {
            expected.insert(n.weight_name(l));
            expected.insert(n.bias_name(l));
            EXPECT_EQ(sd.at(n.weight_name(l)).shape(),
                      (Shape{n.widths[size_t(l + 1)], n.widths[size_t(l)]}));
            EXPECT_EQ(sd.at(n.bias_name(l)).shape(), (Shape{n.widths[size_t(l + 1)]}));
        }
    std::set<std::string> got;
    for (const auto& [k, v] : sd) got.insert(k);
    EXPECT_EQ(got, expected);

    ModelConfig other = cfg;
    other.seed = 99;
    Model b(other);
    World w(cfg);
    const Batch batch = w.batch(DType::F32, 6);
    EXPECT_NE(forward_values(a, batch), forward_values(b, batch));
    b.load_state_dict(sd);
    EXPECT_EQ(forward_values(a, batch), forward_values(b, batch));

    // A float64 model loads float32 tensors (converted).
    Model c64(cfg, DType::F64);
    c64.load_state_dict(sd);
    EXPECT_EQ(c64.parameters().at("field.0.weight").value.at(3),
              double(a.parameters().at("field.0.weight").value.data<float>()[3]));

    auto missing = sd;
    missing.erase("field.0.bias");
    EXPECT_THROW(b.load_state_dict(missing), Error);
    auto extra = sd;
    extra["field.9.weight"] = Tensor::zeros(Shape{1, 1});
    EXPECT_THROW(b.load_state_dict(extra), Error);
    auto wrong = sd;
    wrong["field.0.weight"] = Tensor::zeros(Shape{2, 2});
    EXPECT_THROW(b.load_state_dict(wrong), Error);
}

TEST(Model, InitialisationIsDeterministic) {
    const ModelConfig cfg = test::tiny_config();
    Model a(cfg), b(cfg);
    for (const auto& [name, t] : a.state_dict())
        EXPECT_EQ(t.to_vector(), b.state_dict().at(name).to_vector()) << name;
}

TEST(Model, MakeBatchRejectsBadRows) {
    const ModelConfig cfg = test::tiny_config();
    World w(cfg);
    SampleRow r;
    r.features = w.scene->rows.data();
    r.visibility = &w.scene->cache;
    r.tri = w.scene->asset.mesh.triangles[0];
    r.lighting = 2;
    EXPECT_THROW(make_batch(cfg, std::span<const SampleRow>(&r, 1), w.lightings), Error);
    r.lighting = 0;
    r.features = nullptr;
    EXPECT_THROW(make_batch(cfg, std::span<const SampleRow>(&r, 1), w.lightings), Error);
}

}  // namespace
}  // namespace lsf::train
