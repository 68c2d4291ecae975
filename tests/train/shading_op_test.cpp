// The fused shading op (train/shading_op.h): autodiff gradcheck in float64, equality with the
// model/ equation it wraps, determinism across thread counts, and shape checks (the E scale
// is the field head's: tests/train/network_ops_test.cpp).
#include "train/shading_op.h"

#include "autodiff/gradcheck.h"
#include "autodiff/ops.h"
#include "autodiff/rng.h"
#include "core/parallel.h"
#include "model_fixtures.h"

#include <gtest/gtest.h>

namespace lsf::train {
namespace {

using ad::DType;
using ad::Shape;
using ad::Tensor;

struct OpFixture {
    ModelConfig cfg = test::tiny_config();
    std::unique_ptr<test::FixtureScene> scene = test::fixture_scene(cfg);
    std::vector<std::shared_ptr<PreparedLighting>> lightings;
    int64_t N = 0;
    int S = 2;
    Tensor features, visibility, material, field;
    std::vector<int32_t> row_lighting;
    std::vector<Vec3f> row_back;       // B of the transmission term: every third row is "thin"
    std::vector<Vec3f> row_diffusion;  // Delta of the diffusion term, of either sign

    OpFixture() {
        lightings.push_back(std::make_shared<PreparedLighting>(
            prepare_lighting(test::fixture_env(), cfg.skydome, cfg.lighting)));
        lightings.push_back(std::make_shared<PreparedLighting>(
            prepare_lighting(test::fixture_env(0.5f, 120.0f), cfg.skydome, cfg.lighting)));
        N = int64_t(scene->pixels.size());
        const int F = scene->features.layout.count;
        size_t K = 0;
        for (const auto& P : lightings) K = std::max(K, P->lights.size());
        features = Tensor::empty(Shape{N, F}, DType::F64);
        visibility = Tensor::zeros(Shape{N, int64_t(K)}, DType::F32);
        material = Tensor::empty(Shape{N, kMaterialValues}, DType::F64);
        field = Tensor::empty(Shape{N, S * kFieldShCount}, DType::F64);
        ad::Rng rng(3);
        for (int64_t r = 0; r < N; ++r) {
            const int l = int(r % 2);
            row_lighting.push_back(l);
            for (int i = 0; i < F; ++i)
                features.data<double>()[r * F + i] = scene->rows[size_t(r * F + i)];
            const GBufferSample& px = scene->pixels[size_t(r)];
            sample_light_visibility(scene->cache, scene->asset.mesh.triangles[size_t(px.tri)],
                                    px.bary, lightings[size_t(l)]->lights.candidate_index,
                                    visibility.data<float>() + r * int64_t(K));
            double* m = material.data<double>() + r * kMaterialValues;
            m[0] = rng.uniform(0.5, 1.5);
            m[1] = rng.uniform(0.3, 0.9);
            m[2] = rng.uniform(0.1, 0.6);
            m[3] = rng.uniform(1.1, 1.6);
            m[4] = rng.uniform(0.7, 1.3);
            for (int c = 5; c < 8; ++c) m[c] = rng.uniform(0.7, 1.3);
            for (int c = 8; c < 11; ++c) m[c] = rng.uniform(0.2, 0.8);
            for (int c = 11; c < 14; ++c) m[c] = rng.uniform(0.2, 0.8);
            row_diffusion.push_back(
                Vec3f(float(rng.uniform(-0.3, 0.6)), float(rng.uniform(-0.2, 0.3)), 0.05f));
            row_back.push_back(r % 3 == 0 ? Vec3f(float(rng.uniform(0.5, 2.0)), 0.6f, 0.2f)
                                          : Vec3f::Zero());
            // As the field head hands them over: raw SH times the lighting's E.
            const double E = lightings[size_t(l)]->field_scale();
            for (int i = 0; i < S * kFieldShCount; ++i)
                field.data<double>()[r * S * kFieldShCount + i] =
                    E *
                    ((i % kFieldShCount) < 3 ? rng.uniform(0.05, 0.1) : rng.uniform(-0.02, 0.02));
        }
    }

    ShadingOpConfig op_config() const {
        ShadingOpConfig c;
        c.layout = scene->features.layout;
        c.terms = cfg.terms.shade_terms();
        c.field_samples = S;
        for (const auto& P : lightings) c.lightings.push_back(P.get());
        c.row_lighting = row_lighting;
        c.row_back = row_back;
        c.row_diffusion = row_diffusion;
        return c;
    }
};

TEST(ShadingOp, GradcheckFloat64) {
    OpFixture f;
    ASSERT_GE(f.N, 8) << "the camera should see the sphere";
    for (const auto& P : f.lightings) ASSERT_GT(P->lights.size(), 2u);
    const ShadingOpConfig cfg = f.op_config();
    auto fn = [&](std::span<const Tensor> in) {
        return shade(cfg, in[0], in[1], f.features, f.visibility);
    };
    ad::GradcheckOptions opt;
    opt.max_elements = 256;
    const ad::GradcheckResult r = ad::gradcheck(fn, {f.material, f.field}, opt);
    EXPECT_TRUE(r.ok) << r.message;
    EXPECT_GT(r.checked, 200);
}

TEST(ShadingOp, GradcheckPerTerm) {
    OpFixture f;
    for (int term = 0; term < 6; ++term) {
        ShadingOpConfig cfg = f.op_config();
        cfg.terms = ShadeTerms{term == 0, term == 1, term == 2, term == 3};
        cfg.terms.transmission = term == 4;
        cfg.terms.diffusion = term == 5;
        auto fn = [&](std::span<const Tensor> in) {
            return shade(cfg, in[0], in[1], f.features, f.visibility);
        };
        ad::GradcheckOptions opt;
        opt.max_elements = 64;
        const ad::GradcheckResult r = ad::gradcheck(fn, {f.material, f.field}, opt);
        EXPECT_TRUE(r.ok) << "term " << term << ": " << r.message;
    }
}

TEST(ShadingOp, ForwardIsTheCoreEquation) {
    OpFixture f;
    for (bool effective : {false, true}) {
        ShadingOpConfig cfg = f.op_config();
        cfg.effective_albedo = effective;
        const Tensor rgb = shade(cfg, f.material, f.field, f.features, f.visibility);
        ASSERT_EQ(rgb.shape(), (Shape{f.N, 3}));
        const FeatureLayout& L = cfg.layout;
        const int64_t K = f.visibility.dim(1);
        double max_value = 0.0;
        int64_t remapped = 0;
        for (int64_t r = 0; r < f.N; ++r) {
            const PreparedLighting& P = *f.lightings[size_t(f.row_lighting[size_t(r)])];
            const double* row = f.features.data<double>() + r * L.count;
            ShadeGeometry<double> g = shade_geometry_from_row(L, row);
            // The fixture is skin: with the effective albedo every row shades a(A), not A.
            ASSERT_EQ(row[L.subsurface], 1.0);
            if (effective) {
                const Vec3d A = g.albedo;
                g.albedo = shading::effective_albedo(A, g.ior);
                remapped += (g.albedo - A).norm() > 1e-3;
            }
            const double* m = f.material.data<double>() + r * kMaterialValues;
            const double* field = f.field.data<double>() + r * f.S * kFieldShCount;
            ShadeInputs<double> in;
            in.n = g.n;
            in.wo = g.wo;
            in.albedo = g.albedo;
            in.roughness = g.roughness;
            in.eta = g.ior;
            in.specular = m[0];
            in.sigma = Vec3d(m[1], m[2], m[3]);
            in.roughness_factor = m[4];
            in.diffuse_gain = Vec3d(m[5], m[6], m[7]);
            in.transmittance = Vec3d(m[8], m[9], m[10]);
            in.back = f.row_back[size_t(r)].cast<double>();
            in.diffusion_weight = Vec3d(m[11], m[12], m[13]);
            in.diffusion = f.row_diffusion[size_t(r)].cast<double>();
            in.field_sh = field;
            in.field_samples = f.S;
            in.visibility = f.visibility.data<float>() + r * K;
            in.residual = &P.lights.residual;
            const Vec3d ref = shade_sample(in, lights_view(P.lights));
            for (int c = 0; c < 3; ++c) {
                EXPECT_EQ(rgb.at(r * 3 + c), ref[c]) << "row " << r << " effective " << effective;
                max_value = std::max(max_value, ref[c]);
            }
        }
        EXPECT_GT(max_value, 0.0);
        EXPECT_EQ(remapped, effective ? f.N : 0);
    }
}

TEST(ShadingOp, BitIdenticalForAnyThreadCount) {
    OpFixture f;
    const ShadingOpConfig cfg = f.op_config();
    auto run = [&](int threads) {
        ThreadLimit limit(threads);
        ad::Tape tape;
        ad::ParameterSet ps;
        ad::Parameter& m = ps.add("m", f.material);
        ad::Parameter& fl = ps.add("f", f.field);
        const Tensor y = shade(cfg, tape.param(m), tape.param(fl), f.features, f.visibility);
        tape.backward(ad::sum(y));
        std::vector<double> out = y.to_vector();
        for (double v : m.grad.to_vector()) out.push_back(v);
        for (double v : fl.grad.to_vector()) out.push_back(v);
        return out;
    };
    EXPECT_EQ(run(1), run(2));
}

TEST(ShadingOp, RejectsBadShapes) {
    OpFixture f;
    const ShadingOpConfig cfg = f.op_config();
    EXPECT_THROW(shade(cfg, ad::slice(f.material, 1, 0, 4), f.field, f.features, f.visibility),
                 ad::Error);
    EXPECT_THROW(shade(cfg, f.material, ad::slice(f.field, 1, 0, 12), f.features, f.visibility),
                 ad::Error);
    EXPECT_THROW(shade(cfg, f.material, f.field, f.features, ad::cast(f.visibility, DType::F64)),
                 ad::Error);
    EXPECT_THROW(shade(cfg, f.material, f.field, f.features, ad::slice(f.visibility, 1, 0, 1)),
                 ad::Error);
    ShadingOpConfig bad = cfg;
    bad.row_lighting[0] = 5;
    EXPECT_THROW(shade(bad, f.material, f.field, f.features, f.visibility), ad::Error);
    ShadingOpConfig short_back = cfg;
    short_back.row_back.pop_back();
    EXPECT_THROW(shade(short_back, f.material, f.field, f.features, f.visibility), ad::Error);
    ShadingOpConfig short_delta = cfg;
    short_delta.row_diffusion.pop_back();
    EXPECT_THROW(shade(short_delta, f.material, f.field, f.features, f.visibility), ad::Error);
}

}  // namespace
}  // namespace lsf::train
