#include "train/export.h"

#include "autodiff/serialize.h"
#include "core/error.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

namespace lsf::train {

using json = nlohmann::json;

std::vector<WeightsTensor> weights_tensors(const Model& model) {
    const auto sd = model.state_dict();
    std::vector<WeightsTensor> out;
    for (const NetSpec& net : model.config().networks())
        for (int l = 0; l < net.layers(); ++l)
            for (const std::string& name : {net.weight_name(l), net.bias_name(l)}) {
                auto it = sd.find(name);
                if (it == sd.end()) fail("export", "model has no tensor \"{}\"", name);
                const ad::Tensor& t = it->second;
                WeightsTensor w;
                w.name = name;
                for (int64_t d : t.shape().dims()) w.shape.push_back(d);
                w.data.resize(size_t(t.numel()));
                ad::dispatch(t.dtype(), [&](auto zero) {
                    using T = decltype(zero);
                    const T* p = t.data<T>();
                    for (size_t i = 0; i < w.data.size(); ++i) w.data[i] = float(p[i]);
                });
                out.push_back(std::move(w));
            }
    return out;
}

void export_model(const Model& model, const std::filesystem::path& out, const json& producer) {
    write_weights_file(out, model.config(), weights_tensors(model), producer);
}

json export_run(const std::filesystem::path& run_dir, const std::filesystem::path& out) {
    const TrainCheckpoint ckpt = load_latest_checkpoint(run_dir);
    const TrainConfig cfg = TrainConfig::from_json(
        ckpt.train_config, (run_dir / kCheckpointName).string() + ":meta.train_config");
    Model model(cfg.model);
    ad::load_checkpoint(ckpt.state, model.parameters(), nullptr,
                        (run_dir / kCheckpointName).string());
    json producer = {{"producer", "lsf train"},
                     {"run", run_dir.string()},
                     {"step", ckpt.step},
                     {"elapsed_seconds", ckpt.elapsed_seconds},
                     {"metrics", ckpt.extra},
                     // The trainer settings, so a variant of this model can be retrained alike
                     // (`lsf bench ablations`).
                     {"train_config", cfg.to_json()}};
    export_model(model, out, producer);
    return producer;
}

std::unique_ptr<Model> model_from_weights(const WeightsFile& file, ad::DType dtype) {
    auto model = std::make_unique<Model>(file.config, dtype);
    std::map<std::string, ad::Tensor> tensors;
    for (const WeightsTensor& t : file.tensors)
        tensors[t.name] = ad::Tensor::from_floats(ad::Shape(std::span<const int64_t>(t.shape)),
                                                  std::span<const float>(t.data));
    model->load_state_dict(tensors, "weights file");
    return model;
}

}  // namespace lsf::train
