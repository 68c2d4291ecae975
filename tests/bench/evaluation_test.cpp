#include "bench/evaluation.h"
#include "core/error.h"
#include "core/image.h"
#include "model/weights_file.h"
#include "test_util.h"
#include "train/dataset_fixtures.h"
#include "train/export.h"
#include "train/model.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace {

namespace fs = std::filesystem;
using lsf::bench::path_tracer_time_at;

TEST(TimeVsError, EqualPsnrTimeInterpolatesInLogTime) {
    // 20 dB at 1 ms, 30 dB at 10 ms, 40 dB at 100 ms (given unsorted): 35 dB is halfway between
    // 10 and 100 ms in log time, i.e. sqrt(10 x 100).
    const std::vector<std::pair<double, double>> pts = {{100, 40}, {1, 20}, {10, 30}};
    const auto t = path_tracer_time_at(pts, 35.0);
    EXPECT_NEAR(t.ms, std::sqrt(1000.0), 1e-9);
    EXPECT_FALSE(t.below_range);
    EXPECT_FALSE(t.above_range);
    EXPECT_NEAR(path_tracer_time_at(pts, 30.0).ms, 10.0, 1e-9);
    EXPECT_NEAR(path_tracer_time_at(pts, 22.0).ms, std::pow(10.0, 0.2), 1e-9);
}

TEST(TimeVsError, EqualPsnrTimeFlagsTheEndsAndRejectsBadPoints) {
    const std::vector<std::pair<double, double>> pts = {{1, 20}, {10, 30}};
    const auto hi = path_tracer_time_at(pts, 45.0);  // better than the slowest point
    EXPECT_TRUE(hi.above_range);
    EXPECT_DOUBLE_EQ(hi.ms, 10.0);
    const auto lo = path_tracer_time_at(pts, 10.0);  // worse than 1 spp
    EXPECT_TRUE(lo.below_range);
    EXPECT_DOUBLE_EQ(lo.ms, 1.0);
    // A noisy curve that dips: the first crossing from the fastest point counts.
    const auto dip = path_tracer_time_at({{1, 20}, {10, 30}, {100, 28}, {1000, 40}}, 29.0);
    EXPECT_NEAR(dip.ms, std::pow(10.0, 0.9), 1e-9);
    EXPECT_THROW(path_tracer_time_at({}, 30.0), lsf::Error);
    EXPECT_THROW(path_tracer_time_at({{0, 20}}, 30.0), lsf::Error);
    EXPECT_THROW(path_tracer_time_at({{1, NAN}}, 30.0), lsf::Error);
}

TEST(TimeVsError, PicksImagesAsDifferentAsPossible) {
    // Asset-major order, as a dataset lists them: the first two entries share asset and HDRI.
    std::vector<lsf::data::DatasetImage> store;
    for (const char* a : {"a0", "a1"})
        for (const char* h : {"h0", "h1"})
            for (const char* v : {"v0", "v1"}) store.push_back({a, h, v, "", "test_hdri"});
    std::vector<const lsf::data::DatasetImage*> all;
    for (const auto& im : store) all.push_back(&im);
    const auto two = lsf::bench::pick_diverse(all, 2);
    ASSERT_EQ(two.size(), 2u);
    EXPECT_EQ(two[0], all[0]);
    EXPECT_NE(two[1]->asset, two[0]->asset);
    EXPECT_NE(two[1]->hdri, two[0]->hdri);
    EXPECT_NE(two[1]->view, two[0]->view);
    EXPECT_EQ(lsf::bench::pick_diverse(all, 20).size(), all.size());
}

// An untrained model of the default config: its PSNR is poor, but every row is computed the
// same way as for a trained one.
fs::path untrained_model(const fs::path& dir) {
    lsf::train::Model model(lsf::ModelConfig{});
    const fs::path p = dir / "model.lsfw";
    lsf::train::export_model(model, p);
    return p;
}

int count_lines(const fs::path& p) {
    std::ifstream f(p);
    std::string line;
    int n = 0;
    while (std::getline(f, line)) ++n;
    return n;
}

TEST(TimeVsError, ScoresThePathTracerCurveAndTheRuntimeAndCachesReferences) {
    const lsf::data::Dataset& d = lsf::test::micro_dataset();
    const fs::path dir = lsf::test::temp_dir();
    lsf::bench::TimeVsErrorOptions o;
    o.data = d.root;
    o.model = untrained_model(dir);
    o.out = dir / "out";
    o.images_per_split = 1;
    o.reference.spp = 64;
    o.path_tracer_spp = {1, 16};
    o.repeats = 1;
    o.train_steps = 2;  // the direct-only variant: its rows, not its quality
    o.fit_pixels = 500;
    o.progress = false;
    const auto r = lsf::bench::run_time_vs_error(o);
    const std::vector<std::string> ids = {
        "pt_1", "pt_16", "neural", "direct_only", "uniform_skydome", "lambert_sh", "analytic"};
    ASSERT_EQ(r.rows.size(), ids.size());
    for (size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(r.rows[i].id, ids[i]);
    EXPECT_FALSE(
        lsf::read_weights_file(r.rows[3].info["model"].get<std::string>()).config.terms.field);
    // The uniform SkyDome makes every candidate a light: more than the model's K_max.
    EXPECT_GT(r.rows[4].info["mean_lights"].get<double>(),
              r.rows[2].info["mean_lights"].get<double>());
    EXPECT_GT(r.rows[6].info["fit_pixels"].get<int>(), 0);
    // 16x the samples: 1/16 of the variance, ~12 dB less noise at equal reference; the
    // 64-spp reference's own noise caps it, so ask for a clear 4 dB.
    EXPECT_GT(r.rows[1].all.psnr, r.rows[0].all.psnr + 4.0);
    EXPECT_GT(r.rows[1].all.ms, r.rows[0].all.ms);
    for (const auto& row : r.rows) {
        EXPECT_GT(row.all.ms, 0.0) << row.id;
        EXPECT_TRUE(std::isfinite(row.all.psnr)) << row.id;
        // micro holds out HDRIs and views but no asset: the empty split is left out.
        EXPECT_EQ(row.splits.count("test_hdri"), 1u) << row.id;
        EXPECT_EQ(row.splits.count("test_view"), 1u) << row.id;
        EXPECT_EQ(row.splits.count("test_asset"), 0u) << row.id;
        EXPECT_EQ(row.all.images, 2) << row.id;
    }
    EXPECT_TRUE(std::isfinite(r.speedup));
    EXPECT_GT(r.speedup, 0.0);
    EXPECT_EQ(count_lines(o.out / "time_vs_error.csv"), 1 + int(ids.size()));
    const lsf::Image plot = lsf::load_image(o.out / "time_vs_error.png");
    EXPECT_GT(plot.width, 100);
    const auto j = nlohmann::json::parse(std::ifstream(o.out / "time_vs_error.json"));
    EXPECT_EQ(j["rows"].size(), ids.size());
    std::stringstream md;
    md << std::ifstream(o.out / "time_vs_error.md").rdbuf();
    EXPECT_NE(md.str().find("| path tracer 16 spp |"), std::string::npos);
    EXPECT_NE(md.str().find("Speed-up"), std::string::npos);

    // The references are reused by a second run with the same spp and seed, re-rendered for
    // another spp.
    lsf::bench::ReferenceOptions ro = o.reference;
    ro.dir = o.out / "references";
    ro.progress = false;
    const auto again = lsf::bench::select_and_reference(d, 1, ro);
    ASSERT_EQ(again.size(), 2u);
    for (const auto& e : again) {
        EXPECT_TRUE(e.reference_cached) << e.name;
        EXPECT_FALSE(e.mask.empty());
        EXPECT_TRUE(fs::exists(ro.dir / (e.name + ".png"))) << "the reference's preview";
    }
    ro.spp = 8;
    const auto other = lsf::bench::select_and_reference(d, 1, ro);
    EXPECT_FALSE(other[0].reference_cached);
    EXPECT_NE(other[0].reference.pixels, again[0].reference.pixels);
}

TEST(Ablations, RuntimeRowsAndATrainedVariantThatIsReusedWhenUnchanged) {
    const lsf::data::Dataset& d = lsf::test::micro_dataset();
    const fs::path dir = lsf::test::temp_dir();
    lsf::bench::AblationOptions o;
    o.data = d.root;
    o.model = untrained_model(dir);
    o.out = dir / "out";
    o.images_per_split = 1;
    o.reference.spp = 16;
    o.repeats = 1;
    o.train_steps = 2;
    o.progress = false;
    o.only = {"k_max_64", "exact_visibility", "no_field"};
    const auto r = lsf::bench::run_ablations(o);
    ASSERT_EQ(r.rows.size(), 4u);
    EXPECT_EQ(r.rows[0].id, "full");
    EXPECT_EQ(r.rows[1].id, "k_max_64");
    EXPECT_EQ(r.rows[2].id, "exact_visibility");
    EXPECT_EQ(r.rows[3].id, "no_field");
    EXPECT_LE(r.rows[1].info["mean_lights"].get<double>(), 64.0);
    EXPECT_GT(r.rows[0].info["mean_lights"].get<double>(), 64.0);
    EXPECT_TRUE(r.rows[2].info["exact_visibility"].get<bool>());
    // The trained variant really has no field, and carries the settings it was trained with.
    const fs::path w = o.out / "variants" / "no_field" / "model.lsfw";
    const lsf::WeightsFile wf = lsf::read_weights_file(w);
    EXPECT_FALSE(wf.config.terms.field);
    EXPECT_EQ(wf.header["producer"]["train_config"]["steps"].get<int>(), 2);
    EXPECT_EQ(count_lines(o.out / "ablations.csv"), 5);

    const auto stamp = fs::last_write_time(w);
    o.only = {"no_field"};
    const auto again = lsf::bench::run_ablations(o);
    ASSERT_EQ(again.rows.size(), 2u);
    EXPECT_EQ(fs::last_write_time(w), stamp);  // reused, not retrained
    EXPECT_DOUBLE_EQ(again.rows[1].all.psnr, r.rows[3].all.psnr);

    o.train_steps = 3;  // other settings: retrained
    lsf::bench::run_ablations(o);
    EXPECT_EQ(lsf::read_weights_file(w).header["producer"]["train_config"]["steps"].get<int>(), 3);

    o.only = {"no_such_ablation"};
    EXPECT_THROW(lsf::bench::run_ablations(o), lsf::Error);
}

}  // namespace
