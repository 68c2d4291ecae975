// The asset and settings of the prepared-asset harness (prepared_fuzz.cpp) and of its seeds
// (make_corpus.cpp): a prepared-asset file is keyed by its mesh and settings, so both must
// build the same ones. Small, so a rebuild after a rejected file costs little, and with every
// part a file can hold: back cache, and a diffusion kernel.
#pragma once

#include "core/asset.h"
#include "core/procedural_mesh.h"
#include "model/prepare.h"

#include <memory>

namespace lsf::fuzz {

inline std::shared_ptr<const Asset> prepared_fixture_asset() {
    auto a = std::make_shared<Asset>();
    a->mesh = make_icosphere(0.05f, 1);
    finalize_mesh(a->mesh, a->report, "fuzz icosphere");
    return a;
}

inline AssetPrepareSettings prepared_fixture_settings() {
    AssetPrepareSettings s;
    s.candidates = 16;
    s.back_visibility = true;
    s.diffusion = DiffusionConfig{};
    return s;
}

}  // namespace lsf::fuzz
