// HDRIs and images (EXR, Radiance HDR, PNG, JPEG) through EnvMap::load, as every renderer loads
// an HDRI: OpenImageIO's decoders behind lsf's checks, the bad pixel policy, the map's own
// checks. The file is named .exr whatever it holds: lsf tells the format by the bytes.
#include "core/envmap.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const auto path = lsf::fuzz::write_scratch("in.exr", data, size);
    lsf::fuzz::load_or_reject([&] { lsf::EnvMap::load(path); });
    return 0;
}
