// Shared pieces of the runtime tests: a model exported to .lsfw bytes through the trainer's
// export (train/export.h), loaded by the runtime, plus the train tests' tiny scene.
#pragma once

#include "autodiff/rng.h"
#include "lsf/shader.h"
#include "tests/train/model_fixtures.h"
#include "train/export.h"
#include "train/model.h"

#include <memory>
#include <string>
#include <vector>

namespace lsf::test {

// An untrained model with a fixed seed, its weights nudged off the initialisation (so nothing
// passes by re-seeding) and exported through the trainer's writer.
struct ExportedModel {
    std::unique_ptr<train::Model> model;
    std::vector<uint8_t> bytes;
};

inline ExportedModel export_tiny_model(const ModelConfig& cfg, uint64_t noise_seed = 99) {
    ExportedModel m;
    m.model = std::make_unique<train::Model>(cfg);
    ad::Rng rng(noise_seed);
    for (auto& p : m.model->parameters()) {
        float* d = p.value.data<float>();
        for (int64_t i = 0; i < p.value.numel(); ++i) d[i] += float(0.05 * rng.normal());
    }
    const std::string s = encode_weights_file(cfg, train::weights_tensors(*m.model));
    m.bytes.assign(s.begin(), s.end());
    return m;
}

// The fixture scene's camera (tests/train/model_fixtures.h) at `size` x `size`.
inline Camera fixture_camera(int size) {
    Camera cam;
    cam.position = Vec3f(0.1f, 0.15f, 0.5f);
    cam.fov_y_deg = 28.0f;
    cam.width = cam.height = size;
    return cam;
}

}  // namespace lsf::test
