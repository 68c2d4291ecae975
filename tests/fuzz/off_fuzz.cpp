// OFF / COFF through load_asset.
#include "core/asset.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const auto path = lsf::fuzz::write_scratch("in.off", data, size);
    lsf::fuzz::load_or_reject([&] { lsf::load_asset(path); });
    return 0;
}
