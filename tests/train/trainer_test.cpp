// The trainer on the tiny synthetic dataset: the loss falls, runs are deterministic for a seed,
// and a resumed run is bit-identical to an uninterrupted one.
#include "autodiff/serialize.h"
#include "datasets-synthetic/dataset.h"
#include "test_util.h"
#include "tests/train/dataset_fixtures.h"
#include "train/trainer.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>

namespace lsf::train {
namespace {

// The validation loss after training must be at least this many times lower than at
// initialisation (the acceptance figure).
constexpr double kRequiredLossDrop = 5.0;
constexpr double kTimeBudgetSeconds = 60.0;

using test::micro_dataset;
using test::tiny_dataset;

TrainConfig small_config(int64_t steps) {
    TrainConfig c;
    c.steps = steps;
    c.batch_rows = 1024;
    c.warmup_steps = 10;
    c.val_interval = 0;
    c.checkpoint_interval = 0;
    c.val_images = 2;
    c.model.lighting.token_height = 25;
    c.model.lighting.token_width = 50;
    c.model.field.hidden = {32, 32};
    return c;
}

std::string weights_bytes(Trainer& t) { return ad::save_checkpoint(t.model().parameters()); }

// "Slow": a timing acceptance test, meaningless under the sanitizers (excluded there).
TEST(TrainerSlow, LowersValidationLossFivefoldWithinAMinute) {
    const auto& d = tiny_dataset();
    const auto t0 = std::chrono::steady_clock::now();  // training only: the data is given
    Trainer trainer(d, small_config(400));
    const double before = trainer.validate().loss;
    TrainOptions o;
    o.progress = false;
    trainer.train(o);
    const double after = trainer.validate().loss;
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(seconds, kTimeBudgetSeconds);
    EXPECT_GT(before / after, kRequiredLossDrop) << "before " << before << " after " << after;
}

TEST(Trainer, DeterministicFromScratch) {
    const auto& d = micro_dataset();
    TrainOptions o;
    o.progress = false;
    Trainer a(d, small_config(15)), b(d, small_config(15));
    a.train(o);
    b.train(o);
    EXPECT_EQ(weights_bytes(a), weights_bytes(b));
}

TEST(Trainer, ResumeIsBitExact) {
    const auto& d = micro_dataset();
    const auto root = lsf::test::temp_dir() / "trainer_resume";
    std::filesystem::remove_all(root);
    TrainOptions straight;
    straight.progress = false;
    straight.write_previews = false;
    straight.run_dir = root / "straight";
    Trainer a(d, small_config(20));
    a.train(straight);

    TrainOptions first = straight;
    first.run_dir = root / "resumed";
    first.max_steps_this_call = 10;  // stops and checkpoints at step 10: the "kill"
    {
        Trainer b(d, small_config(20));
        b.train(first);
        EXPECT_EQ(b.step(), 10);
    }
    TrainOptions second = first;
    second.max_steps_this_call = 0;
    second.resume = true;
    Trainer c(d, small_config(20));
    c.train(second);
    EXPECT_EQ(c.step(), 20);
    EXPECT_EQ(weights_bytes(a), weights_bytes(c));
}

}  // namespace
}  // namespace lsf::train
