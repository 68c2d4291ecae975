// Export of a trained model to the .lsfw weights file (model/weights_file.h) and the way back,
// which the tests use to prove that export + load reproduces the trainer's forward bit-exactly.
//
// The weights are always stored as f32 (the runtime's dtype); a model trained in f64 is rounded
// once on export.
#pragma once

#include "model/weights_file.h"
#include "train/model.h"

#include <filesystem>
#include <memory>
#include <vector>

namespace lsf::train {

// The model's state_dict as f32 WeightsTensors (config().networks() order).
std::vector<WeightsTensor> weights_tensors(const Model& model);

// Writes model.config() + weights atomically. `producer` is stored in the header as provenance.
void export_model(const Model& model, const std::filesystem::path& out,
                  const nlohmann::json& producer = nullptr);

// Loads the run's latest checkpoint (train/checkpoint.h), rebuilds its Model and exports it.
// Returns the producer block written (run, step, ...).
nlohmann::json export_run(const std::filesystem::path& run_dir, const std::filesystem::path& out);

// Rebuilds a Model from a weights file: config from the header, tensors loaded by name.
std::unique_ptr<Model> model_from_weights(const WeightsFile& file,
                                          ad::DType dtype = ad::DType::F32);

}  // namespace lsf::train
