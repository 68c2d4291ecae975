// The trainer's network-side ops (train/network_ops.h): their values are model/forward.h's
// templates row for row (what the runtime evaluates in floats), their VJPs (ceres::Jet through
// the same templates, or the pooling's transpose) match central differences in float64, and the
// field head scales by the lighting's E.
#include "train/network_ops.h"

#include "autodiff/gradcheck.h"
#include "autodiff/ops.h"
#include "autodiff/rng.h"
#include "model/forward.h"
#include "model_fixtures.h"

#include <gtest/gtest.h>

namespace lsf::train {
namespace {

using ad::DType;
using ad::Shape;
using ad::Tensor;

Tensor uniform(Shape shape, double lo, double hi, uint64_t seed) {
    Tensor t = Tensor::empty(shape, DType::F64);
    ad::Rng rng(seed);
    for (int64_t i = 0; i < t.numel(); ++i) t.data<double>()[i] = rng.uniform(lo, hi);
    return t;
}

// Every head on, then each alone, then none but the transmission and diffusion shares.
std::vector<ModelConfig> head_configs() {
    std::vector<ModelConfig> out{test::tiny_config()};
    for (int only = 0; only < 6; ++only) {
        ModelConfig c = test::tiny_config();
        c.terms.learned_specular = only == 0;
        c.terms.learned_scattering = only == 1;
        c.terms.roughness_correction = only == 2;
        c.terms.learned_gain = only == 3;
        c.terms.transmission = only == 4;
        c.terms.diffusion = only == 5;
        out.push_back(c);
    }
    out.back().heads.specular_max = 3.0f;  // a non-default range reaches the op too
    return out;
}

TEST(NetworkOps, MaterialHeadsAreTheTemplateAndTheirVjpIsExact) {
    for (const ModelConfig& cfg : head_configs()) {
        const int mo = cfg.material_outputs();
        const Tensor raw = uniform(Shape{9, mo}, -4.0, 4.0, 11 + uint64_t(mo));
        ad::Tape tape;
        const Tensor v = material_values(cfg, raw, 9, DType::F64, tape);
        ASSERT_EQ(v.shape(), (Shape{9, kMaterialValues}));
        for (int64_t r = 0; r < 9; ++r) {
            double expect[kMaterialValues];
            material_heads(cfg, raw.data<double>() + r * mo).write(expect);
            for (int k = 0; k < kMaterialValues; ++k)
                EXPECT_EQ(v.data<double>()[r * kMaterialValues + k], expect[k]) << r << " " << k;
        }
        auto fn = [&](std::span<const Tensor> in) {
            ad::Tape t;
            return material_values(cfg, in[0], 9, DType::F64, t);
        };
        const ad::GradcheckResult g = ad::gradcheck(fn, {raw});
        EXPECT_TRUE(g.ok) << mo << " outputs: " << g.message;
        EXPECT_EQ(g.checked, 9 * mo);
    }
}

TEST(NetworkOps, WithoutMaterialOutputsTheValuesAreThePhysicalDefaults) {
    ModelConfig cfg = test::tiny_config();
    cfg.terms.learned_specular = cfg.terms.learned_scattering = false;
    cfg.terms.roughness_correction = cfg.terms.learned_gain = false;
    cfg.terms.transmission = cfg.terms.diffusion = false;
    ASSERT_EQ(cfg.material_outputs(), 0);
    ad::Tape tape;
    const Tensor v = material_values(cfg, Tensor(), 4, DType::F32, tape);
    const float expect[kMaterialValues] = {1, 0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0};
    for (int64_t r = 0; r < 4; ++r)
        for (int k = 0; k < kMaterialValues; ++k)
            EXPECT_EQ(v.data<float>()[r * kMaterialValues + k], expect[k]);
}

struct Lightings {
    ModelConfig cfg = test::tiny_config();
    std::vector<std::shared_ptr<const PreparedLighting>> lightings;
    std::vector<int32_t> rows{0, 1, 1, 0, 1};
    explicit Lightings(float scale = 1.0f) {
        lightings.push_back(std::make_shared<const PreparedLighting>(
            prepare_lighting(test::fixture_env(scale), cfg.skydome, cfg.lighting)));
        lightings.push_back(std::make_shared<const PreparedLighting>(
            prepare_lighting(test::fixture_env(0.5f * scale, 120.0f), cfg.skydome, cfg.lighting)));
    }
};

TEST(NetworkOps, FieldHeadIsTheTemplateAndItsVjpIsExact) {
    for (bool transfer : {true, false})
        for (bool residual : {true, false}) {
            Lightings l;
            ModelTerms terms;
            terms.transfer_field = transfer;
            terms.transfer_residual = residual;
            const int outs = transfer ? kFieldTransferCount : kFieldShCount;
            const Tensor raw = uniform(Shape{5, outs}, -1.0, 1.0, 5);
            const Tensor y = field_sh(terms, raw, l.lightings, l.rows);
            ASSERT_EQ(y.shape(), (Shape{5, kFieldShCount}));
            for (int64_t r = 0; r < 5; ++r) {
                double expect[kFieldShCount];
                field_head(terms, raw.data<double>() + r * outs, *l.lightings[size_t(l.rows[r])],
                           expect);
                for (int k = 0; k < kFieldShCount; ++k)
                    EXPECT_EQ(y.data<double>()[r * kFieldShCount + k], expect[k]);
            }
            auto fn = [&](std::span<const Tensor> in) {
                return field_sh(terms, in[0], l.lightings, l.rows);
            };
            // Linear in raw: central differences have no truncation error, so a long step
            // keeps their rounding (~ eps |y| / step, and E makes y large) far below atol.
            ad::GradcheckOptions opt;
            opt.step = 1e-2;
            const ad::GradcheckResult g = ad::gradcheck(fn, {raw}, opt);
            EXPECT_TRUE(g.ok) << "transfer " << transfer << " residual " << residual << ": "
                              << g.message;
        }
}

TEST(NetworkOps, FieldIsScaledByTheLightingEnergy) {
    // The same environments at 4 x the scale: E is 4 x, so the same raw field gives 4 x the
    // light, for either kind of field (the transfer reads SH normalised by E).
    for (bool transfer : {true, false}) {
        ModelTerms terms;
        terms.transfer_field = transfer;
        const Tensor raw =
            uniform(Shape{5, transfer ? kFieldTransferCount : kFieldShCount}, -1.0, 1.0, 9);
        Lightings l1(1.0f), l4(4.0f);
        const Tensor y1 = field_sh(terms, raw, l1.lightings, l1.rows);
        const Tensor y4 = field_sh(terms, raw, l4.lightings, l4.rows);
        for (int64_t i = 0; i < y1.numel(); ++i)
            EXPECT_NEAR(y4.at(i), 4.0 * y1.at(i), 1e-5 * std::abs(4.0 * y1.at(i)) + 1e-12) << i;
    }
}

TEST(NetworkOps, PoolingIsTheWeightedTokenSumAndItsVjpIsExact) {
    const Tensor emb = uniform(Shape{6, 4}, -2.0, 2.0, 3);
    const std::vector<float> w{0.1f, 0.4f, 0.05f, 0.2f, 0.15f, 0.1f};
    const Tensor z = pool_tokens(emb, w);
    ASSERT_EQ(z.shape(), (Shape{1, 4}));
    for (int d = 0; d < 4; ++d) {
        double expect = 0.0;  // spelled out here, independently of model/forward.h
        for (int t = 0; t < 6; ++t) expect += double(w[size_t(t)]) * emb.data<double>()[t * 4 + d];
        EXPECT_NEAR(z.data<double>()[d], expect, 1e-15);
    }
    auto fn = [&](std::span<const Tensor> in) { return pool_tokens(in[0], w); };
    ad::GradcheckOptions opt;
    opt.step = 1e-2;  // linear, as the field head's
    const ad::GradcheckResult g = ad::gradcheck(fn, {emb}, opt);
    EXPECT_TRUE(g.ok) << g.message;
    EXPECT_THROW(pool_tokens(emb, {0.5f, 0.5f}), ad::Error);
}

TEST(NetworkOps, RejectBadShapes) {
    const ModelConfig cfg = test::tiny_config();
    ad::Tape tape;
    EXPECT_THROW(material_values(cfg, uniform(Shape{3, cfg.material_outputs() + 1}, 0, 1, 1), 3,
                                 DType::F64, tape),
                 ad::Error);
    Lightings l;
    EXPECT_THROW(
        field_sh(cfg.terms, uniform(Shape{5, kFieldShCount}, 0, 1, 1), l.lightings, l.rows),
        ad::Error);  // the default transfer field has 36 numbers per sample
    EXPECT_THROW(
        field_sh(cfg.terms, uniform(Shape{2, kFieldTransferCount}, 0, 1, 1), l.lightings, {0, 2}),
        ad::Error);  // lighting index 2 of 2
}

}  // namespace
}  // namespace lsf::train
