// glTF 2.0 and GLB through load_asset, the loader every renderer calls: tinygltf's parse, the
// Draco decoder, the accessors, node transforms, textures (decoded through OpenImageIO) and
// finalize_mesh's repairs. Bytes that start with the GLB magic are written as a .glb, others
// as a .gltf.
#include "core/asset.h"
#include "fuzz_util.h"

#include <cstring>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const bool glb = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
    const auto path = lsf::fuzz::write_scratch(glb ? "in.glb" : "in.gltf", data, size);
    lsf::fuzz::load_or_reject([&] { lsf::load_asset(path); });
    return 0;
}
