// Scene files through load_scene_file, then what a renderer does next for the parts that need
// no other file: a procedural asset with the material overrides, a constant environment with
// the rotation and scale.
#include "core/envmap.h"
#include "core/scene.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const auto path = lsf::fuzz::write_scratch("scene.json", data, size);
    lsf::fuzz::load_or_reject([&] {
        const lsf::SceneDesc scene = lsf::load_scene_file(path);
        if (!scene.asset.procedural.empty()) lsf::load_scene_asset(scene);
        if (scene.hdri.constant) lsf::load_scene_environment(scene);
    });
    return 0;
}
