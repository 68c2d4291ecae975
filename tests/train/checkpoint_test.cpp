// Training checkpoints: round trip, atomicity (an interrupted write keeps the previous good
// checkpoint loadable) and rejection of truncated / corrupted files.
#include "autodiff/optimizers/adam.h"
#include "autodiff/serialize.h"
#include "core/error.h"
#include "core/fs.h"
#include "test_util.h"
#include "train/checkpoint.h"

#include <gtest/gtest.h>

namespace lsf::train {
namespace {

TrainCheckpoint sample_checkpoint(int64_t step, double w) {
    ad::ParameterSet params;
    params.add("w", ad::Tensor::from_values({2, 2}, {w, 2.0, 3.0, 4.0}, ad::DType::F32));
    ad::Adam adam(params, {});
    TrainCheckpoint c;
    c.train_config = {{"steps", 10}};
    c.step = step;
    ad::Rng rng(42);
    for (int i = 0; i < int(step); ++i) rng.next_u64();
    c.rng = rng_state(rng);
    c.elapsed_seconds = 1.0 / 3.0;
    c.extra = {{"note", "x"}};
    c.state = ad::save_checkpoint(params, &adam);
    return c;
}

TEST(Checkpoint, RoundTripIsBitExact) {
    const TrainCheckpoint c = sample_checkpoint(5, 1.5);
    const TrainCheckpoint d = decode_train_checkpoint(encode_train_checkpoint(c), "mem");
    EXPECT_EQ(d.step, 5);
    EXPECT_EQ(d.rng, c.rng);
    EXPECT_EQ(d.elapsed_seconds, c.elapsed_seconds);  // bits, not a decimal rendering
    EXPECT_EQ(d.state, c.state);
    EXPECT_EQ(d.train_config, c.train_config);
    // The RNG continues identically after a round trip.
    ad::Rng a = rng_from_state(c.rng), b = rng_from_state(d.rng);
    for (int i = 0; i < 8; ++i) EXPECT_EQ(a.next_u64(), b.next_u64());
}

TEST(Checkpoint, InterruptedWriteKeepsThePreviousCheckpoint) {
    const auto dir = lsf::test::temp_dir() / "ckpt_interrupt";
    std::filesystem::remove_all(dir);
    save_checkpoint(dir, sample_checkpoint(3, 1.0));
    CheckpointWriteOptions crash;
    crash.before_commit = [] { throw std::runtime_error("simulated crash"); };
    EXPECT_THROW(save_checkpoint(dir, sample_checkpoint(7, 2.0), crash), std::runtime_error);
    const TrainCheckpoint got = load_latest_checkpoint(dir);
    EXPECT_EQ(got.step, 3);
    // A later successful write wins and keeps step 3 as prev.
    save_checkpoint(dir, sample_checkpoint(9, 3.0));
    EXPECT_EQ(load_latest_checkpoint(dir).step, 9);
    EXPECT_EQ(decode_train_checkpoint(read_file_text(dir / kCheckpointPrevName), "prev").step, 3);
}

TEST(Checkpoint, CorruptNewestFallsBackToPrevious) {
    const auto dir = lsf::test::temp_dir() / "ckpt_corrupt";
    std::filesystem::remove_all(dir);
    save_checkpoint(dir, sample_checkpoint(2, 1.0));
    save_checkpoint(dir, sample_checkpoint(4, 1.0));
    std::string b = read_file_text(dir / kCheckpointName);
    b[b.size() / 2] ^= 0x01;
    atomic_write_text(dir / kCheckpointName, b);
    EXPECT_EQ(load_latest_checkpoint(dir).step, 2);
    std::filesystem::remove(dir / kCheckpointPrevName);
    EXPECT_THROW(load_latest_checkpoint(dir), Error);
}

TEST(Checkpoint, TruncatedOrFlippedBytesAreRejected) {
    const std::string b = encode_train_checkpoint(sample_checkpoint(1, 1.0));
    // Every truncation length, and a flip of every 7th byte (CRC-32 catches any single flip).
    for (size_t n = 0; n < b.size(); ++n)
        EXPECT_THROW(decode_train_checkpoint(std::string_view(b).substr(0, n), "cut"), Error) << n;
    for (size_t i = 0; i < b.size(); i += 7) {
        std::string bad = b;
        bad[i] ^= 0x20;
        EXPECT_THROW(decode_train_checkpoint(bad, "flip"), Error) << i;
    }
}

}  // namespace
}  // namespace lsf::train
