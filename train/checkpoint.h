// Training checkpoints (DESIGN.md section 8): everything a bit-exact resume needs, written
// atomically, with the previous good checkpoint kept beside it.
//
// A run folder holds checkpoint.bin (newest) and checkpoint.prev.bin (the one before). Saving:
//   1. rename checkpoint.bin -> checkpoint.prev.bin (atomic; replaces the older prev),
//   2. atomic_write (core/fs.h: temp file, fsync, rename) the new checkpoint.bin.
// So at every instant at least one complete checkpoint exists under a final name; a kill during
// step 2 leaves checkpoint.prev.bin, which load_latest_checkpoint falls back to (with a warning).
//
// Byte layout (little-endian):
//   "LSFTRAIN"        8-byte magic
//   u32 version       kTrainCheckpointVersion
//   u64 meta_length   then meta_length bytes of JSON: {"train_config": TrainConfig JSON,
//                     "step": i64, "rng": [4 x u64 as hex strings], "elapsed_seconds": f64 bits
//                     as hex, "extra": any}
//   u64 state_length  then an autodiff checkpoint (autodiff/serialize.h: parameters + optimizer
//                     state, with its own CRC)
//   u32 crc32         CRC-32 (lsf::ad::crc32) of every byte before it
// Doubles travel as their bits, so resume is bit-exact. A truncated or corrupt file is rejected
// with lsf::Error naming the file and what is wrong; decoding never reads out of bounds.
#pragma once

#include "autodiff/optimizer.h"
#include "autodiff/parameter.h"
#include "autodiff/rng.h"

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

namespace lsf::train {

inline constexpr uint32_t kTrainCheckpointVersion = 1;
inline constexpr const char* kCheckpointName = "checkpoint.bin";
inline constexpr const char* kCheckpointPrevName = "checkpoint.prev.bin";

struct TrainCheckpoint {
    nlohmann::json train_config;    // TrainConfig::to_json()
    int64_t step = 0;               // completed trainer iterations (applied + skipped)
    std::array<uint64_t, 4> rng{};  // the batch sampler's generator state
    double elapsed_seconds = 0.0;   // training wall time so far
    nlohmann::json extra;           // free-form (last metrics)
    std::string state;              // lsf::ad::save_checkpoint(params, &optimizer) bytes
};

// Rng state access: ad::Rng is four u64 words with no accessor, trivially copyable.
std::array<uint64_t, 4> rng_state(const ad::Rng& rng);
ad::Rng rng_from_state(const std::array<uint64_t, 4>& state);

std::string encode_train_checkpoint(const TrainCheckpoint& ckpt);
// Validates magic, version, lengths, CRC and the meta JSON; `source` names the bytes in errors.
TrainCheckpoint decode_train_checkpoint(std::string_view bytes, const std::string& source);

struct CheckpointWriteOptions {
    // Test hook: called after the new bytes are written to the temp file and before it is
    // renamed into place (throwing here simulates a crash mid-write).
    std::function<void()> before_commit;
};

// Rotates checkpoint.bin to checkpoint.prev.bin and writes `ckpt` atomically as checkpoint.bin.
void save_checkpoint(const std::filesystem::path& run_dir, const TrainCheckpoint& ckpt,
                     const CheckpointWriteOptions& options = {});

// Reads checkpoint.bin, or checkpoint.prev.bin when the newest is missing or invalid. Throws
// lsf::Error when neither is a valid checkpoint (the message names both problems).
TrainCheckpoint load_latest_checkpoint(const std::filesystem::path& run_dir);
bool has_checkpoint(const std::filesystem::path& run_dir);

}  // namespace lsf::train
