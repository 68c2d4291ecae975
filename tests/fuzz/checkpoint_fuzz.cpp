// Training checkpoints through what `lsf export` and a resumed `lsf train` read from a run
// folder: load_latest_checkpoint (magic, lengths, meta JSON), TrainConfig::from_json of its
// train_config, and lsf::ad::decode_checkpoint of the parameter and optimizer state (what
// ad::load_checkpoint decodes before it matches names and shapes against the model). Both CRCs
// (the file's and the autodiff state's) are resealed first, so mutations reach the checks
// behind them, as a hostile file's forged CRCs do.
#include "autodiff/serialize.h"
#include "fuzz_util.h"
#include "train/checkpoint.h"
#include "train/train_config.h"

#include <vector>

namespace {

uint64_t load_le(const uint8_t* p, int n) {
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= uint64_t(p[i]) << (8 * i);
    return v;
}

// The layouts of train/checkpoint.h and autodiff/serialize.h: the state's CRC closes the state
// bytes, the file's closes the file.
void reseal(std::vector<uint8_t>& b) {
    constexpr size_t kMeta = 20;  // magic, version, meta length
    if (b.size() < kMeta + 8 + 4) return;
    const uint64_t meta_len = load_le(b.data() + 12, 8);
    if (meta_len <= b.size() - kMeta - 8 - 4) {
        const size_t state_at = kMeta + size_t(meta_len) + 8;
        const uint64_t state_len = load_le(b.data() + kMeta + meta_len, 8);
        if (state_len >= 4 && state_len == b.size() - 4 - state_at) {
            uint8_t* crc_at = b.data() + state_at + state_len - 4;
            lsf::fuzz::store_le(crc_at, lsf::ad::crc32(b.data() + state_at, state_len - 4));
        }
    }
    lsf::fuzz::store_le(b.data() + b.size() - 4, lsf::ad::crc32(b.data(), b.size() - 4));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::vector<uint8_t> bytes(data, data + size);
    reseal(bytes);
    const std::filesystem::path run = lsf::fuzz::scratch_dir() / "run";
    std::filesystem::create_directories(run);
    lsf::fuzz::write_scratch("run/checkpoint.bin", bytes.data(), bytes.size());
    try {
        const lsf::train::TrainCheckpoint c = lsf::train::load_latest_checkpoint(run);
        lsf::train::TrainConfig::from_json(c.train_config, "checkpoint.bin:meta.train_config");
        lsf::ad::decode_checkpoint(c.state, "checkpoint.bin");
    } catch (const lsf::Error&) {
    } catch (const lsf::ad::Error&) {
    }
    return 0;
}
