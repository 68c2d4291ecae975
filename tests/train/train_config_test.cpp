// The training config (train/train_config.h): its parts read their own objects or the flat form,
// every field is named in errors, and the sizes a file gives are capped (core/limits.h).
#include "core/error.h"
#include "core/fs.h"
#include "core/limits.h"
#include "test_util.h"
#include "train/train_config.h"

#include <gtest/gtest.h>

namespace lsf::train {
namespace {

TEST(TrainConfigJson, OptimizerScheduleAndLossReadTheirOwnObjects) {
    TrainConfig c;
    c.optimizer.lr = 2e-3;
    c.optimizer.beta2 = 0.95;
    c.schedule = "step";
    c.step_size = 300;
    c.loss = "log_l2";
    c.loss_eps = 0.05;
    const nlohmann::json j = c.to_json();
    ASSERT_TRUE(j["optimizer"].is_object());
    EXPECT_EQ(j["optimizer"]["type"], "adam");
    EXPECT_EQ(j["schedule"]["type"], "step");
    EXPECT_EQ(j["loss"]["type"], "log_l2");
    const TrainConfig back = TrainConfig::from_json(j);
    EXPECT_EQ(back.to_json(), j);
    // The flat form of run folders and weights files written before the sub-objects reads the
    // same, as do short flat overrides.
    nlohmann::json flat = {{"optimizer", "adam"}, {"lr", 2e-3},       {"beta2", 0.95},
                           {"schedule", "step"},  {"step_size", 300}, {"loss", "log_l2"},
                           {"loss_eps", 0.05}};
    EXPECT_EQ(TrainConfig::from_json(flat).to_json(), j);
    EXPECT_EQ(TrainConfig::from_json({{"lr", 2e-3}}).optimizer.lr, 2e-3);
    // Each object names its own fields.
    auto message = [](const nlohmann::json& bad) {
        try {
            (void)TrainConfig::from_json(bad, "t.json:train");
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    EXPECT_NE(message({{"optimizer", {{"momentm", 0.9}}}}).find("t.json:train.optimizer.momentm"),
              std::string::npos);
    EXPECT_NE(message({{"optimizer", {{"lr", -1}}}}).find("t.json:train.optimizer.lr"),
              std::string::npos);
    EXPECT_NE(message({{"loss", {{"type", "l1"}}}}).find("t.json:train.loss.type"),
              std::string::npos);
    // A flat parameter beside its part's object is not silently dropped.
    EXPECT_NE(message({{"optimizer", {{"type", "adam"}}}, {"lr", 1.0}})
                  .find("t.json:train.lr: unknown field"),
              std::string::npos);
    EXPECT_NE(message({{"model", {{"shell", {{"samples", 0}}}}}})
                  .find("t.json:train.model.shell.samples: expected 1 .. 64, got 0"),
              std::string::npos);
}

// A config file is untrusted: a count that sizes an allocation is capped, as in every format.
TEST(TrainConfigJson, SizesAreCapped) {
    const std::string batch = test::error_of([] {
        (void)TrainConfig::from_json({{"batch_rows", kMaxBatchRows + 1}}, "t.json:");
    });
    EXPECT_NE(batch.find("t.json:batch_rows: expected 1 .. "), std::string::npos) << batch;
    // Three 4096-wide hidden layers: 34M parameters, built before a checkpoint's state is read.
    const nlohmann::json wide = {{"model", {{"field", {{"hidden", {4096, 4096, 4096}}}}}}};
    const std::string params =
        test::error_of([&] { (void)TrainConfig::from_json(wide, "t.json:"); });
    EXPECT_NE(params.find("more than the limit of"), std::string::npos) << params;
}

// An invalid schedule was a lsf::ad::Error from the schedule factory, naming no file or field.
TEST(TrainConfigJson, BadScheduleNamesTheField) {
    const std::string msg = test::error_of([] {
        (void)TrainConfig::from_json({{"schedule", {{"type", "Cosine"}}}}, "t.json:");
    });
    EXPECT_NE(msg.find("t.json:schedule: unknown schedule type 'Cosine'"), std::string::npos)
        << msg;
}

// The optimizer's type and values were checked only when the trainer built it, as an ad::Error
// naming no file.
TEST(TrainConfigJson, BadOptimizerNamesTheField) {
    for (const auto& [bad, expected] :
         {std::pair{nlohmann::json{{"type", "Adam"}},
                    "t.json:optimizer: unknown optimizer type 'Adam'"},
          std::pair{nlohmann::json{{"type", "adam"}, {"beta2", 1.5}},
                    "t.json:optimizer: optimizer: beta2 must be in [0, 1)"}}) {
        const nlohmann::json& optimizer = bad;  // a lambda cannot capture a binding in clang 14
        const std::string msg = test::error_of([&] {
            (void)TrainConfig::from_json({{"optimizer", optimizer}}, "t.json:");
        });
        EXPECT_NE(msg.find(expected), std::string::npos) << msg;
    }
}

TEST(TrainConfigJson, LoadNamesTheFile) {
    const auto dir = test::temp_dir();
    atomic_write_text(dir / "cfg.json", R"({"steps": 12, "lr": 1e-3})");
    EXPECT_EQ(TrainConfig::load(dir / "cfg.json").steps, 12);
    atomic_write_text(dir / "cfg.json", R"({"steps": 12,)");
    EXPECT_NE(test::error_of([&] { TrainConfig::load(dir / "cfg.json"); }).find("cfg.json"),
              std::string::npos);
    atomic_write_text(dir / "cfg.json", R"({"stepz": 12})");
    EXPECT_NE(test::error_of([&] {
                  TrainConfig::load(dir / "cfg.json");
              }).find("cfg.json:stepz: unknown field"),
              std::string::npos);
}

}  // namespace
}  // namespace lsf::train
