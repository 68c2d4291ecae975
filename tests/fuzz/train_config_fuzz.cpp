// Training configs through TrainConfig::load, what `lsf train --config` reads: the JSON, the
// optimizer, schedule and loss parts (nested and flat forms) and the model config with its
// validation.
#include "fuzz_util.h"
#include "train/train_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const auto path = lsf::fuzz::write_scratch("config.json", data, size);
    lsf::fuzz::load_or_reject([&] { lsf::train::TrainConfig::load(path); });
    return 0;
}
