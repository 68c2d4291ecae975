// The runtime's contract: Shader::render equals the trainer's Model::forward on the same pixels
// (same features, visibility and lighting) within 1e-4 relative, for the switches that change
// the function (shell samples, position encoding, direct code, terms, activations).
#include "autodiff/tape.h"
#include "model/diffusion.h"
#include "core/error.h"
#include "model/transmission.h"
#include "runtime_fixtures.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lsf {
namespace {

// Float32 GEMMs in a different blocking and order than the autodiff engine's, and the lighting
// code folded into the field's first-layer bias (sum in double, then rounded): differences of a
// few 1e-6 relative; the contract is 1e-4.
constexpr double kParityRelTol = 1e-4;
// Relative to the image's largest value: a channel that cancels to ~0 cannot be compared
// relatively. A transfer field's SH is a 9-term signed sum of network outputs per coefficient,
// so a near-cancelling channel keeps those terms' rounding (measured: 4e-7 x max on the default
// networks); 1e-6 x max is still far below one 16-bit half step (1e-3) of any stored image.
constexpr double kParityAbsTolOfMax = 1e-6;

void check_parity(const ModelConfig& cfg, const EnvMap& env, const std::string& label,
                  int size = 12, bool thin = false, float roughness = -1.0f) {
    SCOPED_TRACE(label);
    const test::ExportedModel em = test::export_tiny_model(cfg);
    const Shader shader = Shader::from_bytes(em.bytes, label);
    auto scene = test::fixture_scene(cfg, size, thin, roughness);

    // Trainer side: every masked pixel of the fixture camera through Model::forward.
    const auto lighting = std::make_shared<const PreparedLighting>(prepare_lighting(
        env, cfg.skydome, cfg.lighting, cfg.terms.surface && cfg.terms.env_specular));
    std::vector<Vec3f> back;  // the transmission term's B, as the trainer computes it
    if (cfg.terms.transmission)
        back = back_irradiance(
            build_back_visibility_cache(*scene->scene, scene->asset.mesh, cfg.skydome.candidates),
            lighting->lights);
    double max_back = 0.0;
    for (const Vec3f& b : back) max_back = std::max(max_back, double(b.maxCoeff()));
    if (thin && cfg.terms.transmission) {
        EXPECT_GT(max_back, 0.0) << "the slab should pass light from behind";
    } else {
        EXPECT_EQ(max_back, 0.0) << "the sphere is too thick to pass light";
    }
    std::vector<Vec3f> delta;  // the diffusion term's Delta, as the trainer computes it
    if (cfg.terms.diffusion)
        delta =
            diffusion_delta(build_diffusion_kernel(
                                scene->asset.mesh,
                                diffusion_widths_m(scene->asset.material, cfg.diffusion.width_scale,
                                                   nullptr, cfg.diffusion.max_width_mm)),
                            cache_irradiance(scene->cache, lighting->lights));
    double max_delta = 0.0;
    for (const Vec3f& d : delta) max_delta = std::max(max_delta, double(d.cwiseAbs().maxCoeff()));
    // The slab's faces are millimetres apart, so its lit back bleeds into the front; the sphere's
    // vertices are farther apart than the kernel reaches.
    if (thin && cfg.terms.diffusion) {
        EXPECT_GT(max_delta, 0.0) << "the slab should diffuse light";
    }
    std::vector<train::SampleRow> rows;
    const int F = scene->features.layout.count;
    for (size_t i = 0; i < scene->pixels.size(); ++i)
        rows.push_back({scene->rows.data() + i * size_t(F), &scene->cache,
                        scene->asset.mesh.triangles[size_t(scene->pixels[i].tri)],
                        scene->pixels[i].bary, 0, back.empty() ? nullptr : &back,
                        delta.empty() ? nullptr : &delta});
    ASSERT_GT(rows.size(), 20u);
    const train::Batch batch = train::make_batch(cfg, rows, {lighting});
    ad::Tape tape;
    ad::NoGrad ng(tape);
    const std::vector<double> y = em.model->forward(batch, tape).to_vector();

    // Runtime side.
    const PreparedAsset pa = shader.prepare(scene->asset);
    const PreparedEnvironment pe = shader.prepare(env);
    RenderOptions centre_only;  // the trainer shades pixel centres
    centre_only.antialias = 1;
    const RenderResult r = shader.render(pa, pe, test::fixture_camera(size), centre_only);
    ASSERT_EQ(r.stats.samples_shaded, int64_t(rows.size()));

    double max_y = 0.0;
    for (double v : y) max_y = std::max(max_y, std::abs(v));
    ASSERT_GT(max_y, 0.0);
    for (size_t i = 0; i < scene->pixels.size(); ++i) {
        const float* p = r.image.pixels.data() + int64_t(scene->pixels[i].pixel) * 4;
        EXPECT_EQ(p[3], 1.0f);
        for (int c = 0; c < 3; ++c) {
            const double want = y[i * 3 + size_t(c)];
            EXPECT_NEAR(p[c], want, kParityRelTol * std::abs(want) + kParityAbsTolOfMax * max_y)
                << "pixel " << scene->pixels[i].pixel << " channel " << c;
        }
    }
}

TEST(RuntimeParity, TinyModel) { check_parity(test::tiny_config(), test::fixture_env(), "tiny"); }

TEST(RuntimeParity, ShellSamplesAndPositionEncoding) {
    ModelConfig c = test::tiny_config();
    c.shell.samples = 3;
    c.position_encoding.frequencies = 2;
    c.position_encoding.material = true;
    check_parity(c, test::fixture_env(2.0f, 40.0f), "shell+pe");
}

TEST(RuntimeParity, SwitchesAndActivations) {
    ModelConfig c = test::tiny_config();
    c.terms.direct_code = false;
    c.terms.roughness_correction = false;
    c.field.activation = Activation::Softplus;
    c.material.activation = Activation::Tanh;
    c.encoder.activation = Activation::LeakyReLU;
    c.material.output_activation = Activation::Sigmoid;
    check_parity(c, test::fixture_env(), "switches");
    ModelConfig d = test::tiny_config();
    d.terms.field = false;
    d.terms.residual = false;
    check_parity(d, test::fixture_env(), "no field, no residual");
    ModelConfig e = test::tiny_config();
    e.terms.learned_specular = e.terms.learned_scattering = e.terms.roughness_correction =
        e.terms.learned_gain = false;
    e.terms.signed_field = false;
    check_parity(e, test::fixture_env(), "no material net");
}

TEST(RuntimeParity, EnvSpecularAndResidualSpecular) {
    // The specular from the prefiltered map and the mirror visibility (env_specular), and the
    // lights' specular without the residual's (version 7's model).
    ModelConfig c = test::tiny_config();
    c.terms.env_specular = true;
    check_parity(c, test::fixture_env(2.0f, 40.0f), "env specular, smooth", 12, false, 0.2f);
    check_parity(c, test::fixture_env(2.0f, 40.0f), "env specular, blended", 12, false, 0.3f);
    c.terms.env_specular = false;
    c.terms.residual_specular = false;
    check_parity(c, test::fixture_env(2.0f, 40.0f), "no residual specular");
}

TEST(RuntimeParity, TransferField) {
    ModelConfig c = test::tiny_config();
    c.terms.transfer_field = true;
    check_parity(c, test::fixture_env(), "transfer");
    c.shell.samples = 3;
    check_parity(c, test::fixture_env(2.0f, 40.0f), "transfer+shell");
}

TEST(RuntimeParity, TransmissionThroughAThinSlab) {
    // Lit from behind (the map's hot spot turned behind the slab): B > 0 on the visible face.
    ModelConfig c = test::tiny_config();
    c.terms.transmission = true;
    check_parity(c, test::fixture_env(1.0f, 180.0f), "thin slab", 12, /*thin=*/true);
    c.terms.transmission = false;
    check_parity(c, test::fixture_env(1.0f, 180.0f), "thin slab, no transmission", 12, true);
    c.terms.diffusion = false;
    check_parity(c, test::fixture_env(1.0f, 180.0f), "thin slab, no diffusion", 12, true);
}

TEST(RuntimeParity, DefaultSizedNetworks) {
    // The shipped network widths and SkyDome (800 candidates, up to 256 lights), tokens reduced
    // to keep the test fast.
    ModelConfig c;
    c.lighting.token_height = 10;
    c.lighting.token_width = 15;
    check_parity(c, test::fixture_env(), "default nets", 8);
}

}  // namespace
}  // namespace lsf
