// The trainer on the tiny synthetic dataset: the loss falls, runs are deterministic for a seed,
// a resumed run is bit-identical to an uninterrupted one, and data-parallel ranks (threads as
// ranks, tests/thread_communicator.h) give a 1-process run's weights.
#include "autodiff/serialize.h"
#include "core/error.h"
#include "datasets-synthetic/dataset.h"
#include "test_util.h"
#include "tests/train/dataset_fixtures.h"
#include "train/trainer.h"
#include "tests/train/model_fixtures.h"
#include "autodiff/ops.h"
#include "core/communicator.h"
#include "thread_communicator.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>

namespace lsf::train {
namespace {

// The validation loss after training must be at least this many times lower than at
// initialisation (the acceptance figure).
constexpr double kRequiredLossDrop = 5.0;
constexpr double kTimeBudgetSeconds = 60.0;
// Weights of batch_parts 2 against the one-tape step (the same gradient summed in another
// order), max |a - b| / max |a| of the worst tensor after 12 steps. Issue 20's 1e-6 is held
// bit-exactly by the like-for-like comparison (the same batch_parts, TwoRanksEqualOneProcess...);
// this one measures rounding, which depends on the kernels the CPU runs: 4.6e-7 on Zen 4
// (AVX-512), 1.01e-6 on Zen 3 (AVX2). Adam carries a sum's rounding into every weight's step,
// so the bound is ten times the larger; a part lost (its gradient not added) gives 0.39.
constexpr double kPartsTolerance = 1e-5;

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
    EXPECT_GT(before / after, kRequiredLossDrop)
        << "before " << before << " after " << after << " in " << seconds << " s";
}

// Mean square of a transfer field's outputs t over the fixture sphere under the fixture HDRI.
double transfer_mean_square(Trainer& t) {
    const ModelConfig& cfg = t.config().model;
    const auto scene = test::fixture_scene(cfg);
    const auto lighting = std::make_shared<PreparedLighting>(
        prepare_lighting(test::fixture_env(), cfg.skydome, cfg.lighting));
    std::vector<SampleRow> rows;
    const int F = cfg.feature_width();
    for (size_t r = 0; r < scene->pixels.size(); ++r)
        rows.push_back({scene->rows.data() + r * size_t(F), &scene->cache,
                        scene->asset.mesh.triangles[size_t(scene->pixels[r].tri)],
                        scene->pixels[r].bary, 0});
    const Batch b = make_batch(cfg, rows, {lighting});
    ad::Tape tape;
    ad::NoGrad ng(tape);
    const ModelOutputs out = t.model().forward_all(b, tape);
    EXPECT_TRUE(out.transfer.defined());
    return ad::mean(ad::square(out.transfer)).item();
}

TEST(Trainer, TransferL2ShrinksTheTransfer) {
    const auto& d = micro_dataset();
    TrainOptions o;
    o.progress = false;
    TrainConfig c = small_config(40);
    c.model.terms.transfer_field = true;
    c.transfer_l2 = 0.0;
    Trainer free(d, c);
    c.transfer_l2 = 10.0;
    Trainer ridge(d, c);
    free.train(o);
    ridge.train(o);
    EXPECT_LT(transfer_mean_square(ridge), 0.5 * transfer_mean_square(free));
    c.transfer_l2 = -1.0;
    EXPECT_THROW(c.validate(), Error);
    c.transfer_l2 = 0.25;
    EXPECT_EQ(TrainConfig::from_json(c.to_json()).transfer_l2, 0.25);
}

TEST(Trainer, AModelWithNothingToTrainIsAClearConfigError) {
    TrainConfig c = small_config(1);
    ModelTerms& t = c.model.terms;
    t.field = t.learned_specular = t.learned_scattering = t.roughness_correction = false;
    t.learned_gain = t.transmission = t.diffusion = false;
    try {
        Trainer trainer(micro_dataset(), c);
        FAIL() << "a model without a network trained";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("nothing to train"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("model.terms"), std::string::npos) << e.what();
    }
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

// Data parallelism (train/trainer.h): 2 ranks, each differentiating one of the 2 parts of every
// batch, give the weights of a 1-process run with batch_parts 2, bit for bit, and every rank
// ends with the same weights.
TEST(TrainerDataParallel, TwoRanksEqualOneProcessWithTheSameParts) {
    const auto& d = micro_dataset();
    TrainConfig cfg = small_config(12);
    cfg.batch_parts = 2;
    TrainOptions o;
    o.progress = false;
    Trainer one(d, cfg);
    one.train(o);

    std::vector<std::string> ranks(2);
    test::ThreadGroup group(2);
    group.run([&](Communicator& comm) {
        Trainer t(d, small_config(12));  // batch_parts 1: two ranks make it 2
        TrainOptions ro = o;
        ro.comm = &comm;
        t.train(ro);
        EXPECT_EQ(t.config().batch_parts, 2);
        ranks[size_t(comm.rank())] = weights_bytes(t);
    });
    EXPECT_EQ(ranks[0], ranks[1]) << "ranks disagree";
    EXPECT_EQ(ranks[0], weights_bytes(one)) << "2 ranks differ from 1 process with batch_parts 2";
}

// Parts add the same gradient in another order: the weights differ from the one-tape step by
// rounding only.
TEST(TrainerDataParallel, PartsDifferFromTheOneTapeStepByRoundingOnly) {
    const auto& d = micro_dataset();
    TrainOptions o;
    o.progress = false;
    Trainer a(d, small_config(12));
    a.train(o);
    TrainConfig cfg = small_config(12);
    cfg.batch_parts = 2;
    Trainer b(d, cfg);
    b.train(o);
    double worst = 0.0;
    for (const auto& [name, ta] : a.model().state_dict()) {
        const std::vector<double> va = ta.to_vector(),
                                  vb = b.model().state_dict().at(name).to_vector();
        double diff = 0.0, scale = 0.0;
        for (size_t i = 0; i < va.size(); ++i) {
            diff = std::max(diff, std::abs(va[i] - vb[i]));
            scale = std::max(scale, std::abs(va[i]));
        }
        if (scale > 0) worst = std::max(worst, diff / scale);
    }
    std::printf("batch_parts 2 vs 1 after 12 steps: max relative difference %.3g\n", worst);
    EXPECT_LT(worst, kPartsTolerance);
    EXPECT_GT(worst, 0.0) << "batch_parts 2 summed in the one-tape order: was it ignored?";
}

TEST(TrainerDataParallel, BatchPartsNotAMultipleOfTheRanksIsAClearError) {
    const auto& d = micro_dataset();
    TrainConfig cfg = small_config(2);
    cfg.batch_parts = 3;
    test::ThreadGroup group(2);
    std::vector<std::string> errors(2);
    group.run([&](Communicator& comm) {
        Trainer t(d, cfg);
        TrainOptions o;
        o.progress = false;
        o.comm = &comm;
        errors[size_t(comm.rank())] = test::error_of([&] { t.train(o); });
    });
    for (const std::string& e : errors) {
        EXPECT_NE(e.find("batch_parts: 3 is not a multiple of the 2"), std::string::npos) << e;
    }
    EXPECT_NE(test::error_of([&] {
                  TrainConfig c = small_config(2);
                  c.batch_parts = 0;
                  c.validate();
              }).find("batch_parts"),
              std::string::npos);
}

}  // namespace
}  // namespace lsf::train
