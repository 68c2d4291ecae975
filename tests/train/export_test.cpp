// Export then load reproduces the trainer's forward bit-exactly.
#include "autodiff/ops.h"
#include "core/error.h"
#include "model_fixtures.h"
#include "test_util.h"
#include "train/export.h"

#include <gtest/gtest.h>

namespace lsf::train {
namespace {

TEST(Export, WeightsFileReproducesForwardExactly) {
    const ModelConfig cfg = lsf::test::tiny_config();
    auto scene = lsf::test::fixture_scene(cfg);
    Model model(cfg);
    // Move the weights away from their initial values so the test does not pass by re-seeding.
    ad::Rng rng(99);
    for (auto& p : model.parameters()) {
        float* d = p.value.data<float>();
        for (int64_t i = 0; i < p.value.numel(); ++i) d[i] += float(0.05 * rng.normal());
    }
    const auto lighting = std::make_shared<const PreparedLighting>(
        prepare_lighting(lsf::test::fixture_env(), cfg.skydome, cfg.lighting));
    std::vector<SampleRow> rows;
    const int F = scene->features.layout.count;
    for (size_t i = 0; i < scene->pixels.size(); ++i)
        rows.push_back({scene->rows.data() + i * size_t(F), &scene->cache,
                        scene->asset.mesh.triangles[size_t(scene->pixels[i].tri)],
                        scene->pixels[i].bary, 0});
    ASSERT_FALSE(rows.empty());
    const Batch batch = make_batch(cfg, rows, {lighting});

    const auto path = lsf::test::temp_dir() / "export_test.lsfw";
    export_model(model, path, {{"test", true}});
    const WeightsFile file = read_weights_file(path);
    EXPECT_TRUE(file.config == cfg);
    auto loaded = model_from_weights(file);

    ad::Tape t1, t2;
    const auto a = model.forward(batch, t1).to_vector();
    const auto b = loaded->forward(batch, t2).to_vector();
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], b[i]) << "element " << i;
}

}  // namespace
}  // namespace lsf::train
