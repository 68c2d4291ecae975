// Training at 1000 x the default learning rate (issue 7): a few steps on the trainer tests'
// micro dataset must leave no NaN / Inf in the weights, the checkpoint (parameters and
// optimizer moments) or the exported .lsfw (bench/stress_cases.h huge_lr_training).
#include "bench/stress_cases.h"
#include "test_util.h"
#include "tests/train/dataset_fixtures.h"
#include "train/trainer.h"

#include <gtest/gtest.h>

namespace lsf::stress {
namespace {

constexpr int kSteps = 8;

TEST(TrainerStress, ThousandTimesTheLearningRateWritesNoNaN) {
    const TrainingCheck c =
        huge_lr_training(test::micro_dataset(), kSteps, test::temp_dir() / "run");
    EXPECT_EQ(c.steps, kSteps);
    EXPECT_DOUBLE_EQ(c.lr, 1000.0 * train::TrainConfig().optimizer.lr);
    EXPECT_TRUE(c.weights_finite) << c.problem;
    EXPECT_TRUE(c.checkpoint_finite) << c.problem;
    EXPECT_TRUE(c.export_finite) << c.problem;
    RecordProperty("skipped_steps", int(c.skipped_steps));
    RecordProperty("max_abs_weight", std::to_string(c.max_abs_weight));
}

}  // namespace
}  // namespace lsf::stress
