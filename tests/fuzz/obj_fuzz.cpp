// Wavefront OBJ + MTL through load_asset. The bytes are written both as in.obj and as in.mtl,
// so one input holds OBJ statements and, behind "mtllib in.mtl", MTL statements (each parser
// skips the other's lines); "map_Kd t.png" finds a small PNG beside them.
#include "core/asset.h"
#include "core/image.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const bool texture = [] {
        lsf::write_png(lsf::fuzz::scratch_dir() / "t.png", lsf::Image::rgb(2, 2, 0.5f));
        return true;
    }();
    (void)texture;
    lsf::fuzz::write_scratch("in.mtl", data, size);
    const auto path = lsf::fuzz::write_scratch("in.obj", data, size);
    lsf::fuzz::load_or_reject([&] { lsf::load_asset(path); });
    return 0;
}
