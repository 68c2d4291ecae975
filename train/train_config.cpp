#include "train/train_config.h"

#include "core/error.h"
#include "core/json.h"
#include "core/limits.h"

#include <algorithm>
#include <cmath>

namespace lsf::train {

namespace fs = std::filesystem;
using json = nlohmann::json;

void TrainConfig::validate(const std::string& where) const {
    require_field(steps >= 0, where, "steps", ">= 0", steps);
    require_field(batch_rows > 0 && batch_rows <= kMaxBatchRows, where, "batch_rows",
                  fmt::format("1 .. {}", kMaxBatchRows), batch_rows);
    require_field(batch_parts >= 1 && batch_parts <= batch_rows, where, "batch_parts",
                  "in [1, batch_rows]", batch_parts);
    require_field(loss == "relative_l2" || loss == "log_l2" || loss == "l2", where, "loss.type",
                  "relative_l2 | log_l2 | l2", loss);
    require_field(loss_eps > 0, where, "loss.eps", "> 0", loss_eps);
    require_field(transfer_l2 >= 0 && std::isfinite(transfer_l2), where, "transfer_l2",
                  "a finite number >= 0", transfer_l2);
    require_field(optimizer.lr > 0, where, "optimizer.lr", "> 0", optimizer.lr);
    require_field(optimizer.clip_norm >= 0, where, "optimizer.grad_clip", ">= 0",
                  optimizer.clip_norm);
    require_field(val_interval >= 0, where, "val_interval", ">= 0", val_interval);
    require_field(checkpoint_interval >= 0, where, "checkpoint_interval", ">= 0",
                  checkpoint_interval);
    require_field(preview_interval >= 0, where, "preview_interval", ">= 0", preview_interval);
    // The optimizer and schedule factories check the rest; their ad::Error names no file.
    try {
        ad::validate(optimizer);
    } catch (const ad::Error& e) {
        fail(json_join(where, "optimizer"), "{}", e.what());
    }
    try {
        make_schedule();
    } catch (const ad::Error& e) {
        fail(json_join(where, "schedule"), "{}", e.what());
    }
    model.validate(json_join(where, "model"));
}

json TrainConfig::to_json() const {
    return {{"steps", steps},
            {"batch_rows", batch_rows},
            {"batch_parts", batch_parts},
            {"seed", seed},
            {"loss", {{"type", loss}, {"eps", loss_eps}}},
            {"transfer_l2", transfer_l2},
            {"skip_silhouettes", skip_silhouettes},
            {"optimizer",
             {{"type", optimizer.type},
              {"lr", optimizer.lr},
              {"beta1", optimizer.beta1},
              {"beta2", optimizer.beta2},
              {"eps", optimizer.eps},
              {"weight_decay", optimizer.weight_decay},
              {"grad_clip", optimizer.clip_norm}}},
            {"schedule",
             {{"type", schedule},
              {"min_lr", min_lr},
              {"warmup_steps", warmup_steps},
              {"step_size", step_size},
              {"gamma", gamma}}},
            {"val_interval", val_interval},
            {"checkpoint_interval", checkpoint_interval},
            {"preview_interval", preview_interval},
            {"val_images", val_images},
            {"model", model.to_json()}};
}

namespace {

// The optimizer, schedule and loss each read their own object (the shape of tiny-cuda-nn's
// create_optimizer(json)): {"type": ..., its parameters}. `r` is that object, or for the flat
// form (run folders and weights files written before issue 17, and short --config strings
// such as {"lr": 1e-3}) the config itself.
void read_optimizer(JsonObject& r, ad::OptimizerConfig& o, bool flat) {
    r.string(flat ? "optimizer" : "type", o.type);
    r.number("lr", o.lr);
    r.number("beta1", o.beta1);
    r.number("beta2", o.beta2);
    r.number("eps", o.eps);
    r.number("weight_decay", o.weight_decay);
    r.number("grad_clip", o.clip_norm);
}

void read_schedule(JsonObject& r, TrainConfig& c, bool flat) {
    r.string(flat ? "schedule" : "type", c.schedule);
    r.number("min_lr", c.min_lr);
    r.integer("warmup_steps", c.warmup_steps);
    r.integer("step_size", c.step_size);
    r.number("gamma", c.gamma);
}

void read_loss(JsonObject& r, TrainConfig& c, bool flat) {
    r.string(flat ? "loss" : "type", c.loss);
    r.number(flat ? "loss_eps" : "eps", c.loss_eps);
}

}  // namespace

TrainConfig TrainConfig::from_json(const json& j, const std::string& where) {
    JsonObject r(j, where, "a JSON object (the training config)");
    TrainConfig c;
    r.integer("steps", c.steps);
    r.integer("batch_rows", c.batch_rows);
    r.integer("batch_parts", c.batch_parts);
    r.integer("seed", c.seed);
    r.number("transfer_l2", c.transfer_l2);
    r.boolean("skip_silhouettes", c.skip_silhouettes);
    r.integer("val_interval", c.val_interval);
    r.integer("checkpoint_interval", c.checkpoint_interval);
    r.integer("preview_interval", c.preview_interval);
    r.integer("val_images", c.val_images);
    // A part holding an object is read from it; otherwise (its type's name, or absent) from the
    // top level, the flat form. A flat parameter beside an object is left unread: finish() names
    // it.
    auto part = [&](const char* key, auto read) {
        if (j.contains(key) && j[key].is_object()) {
            JsonObject o = *r.object(key);
            read(o, false);
            o.finish();
        } else {
            read(r, true);
        }
    };
    part("optimizer", [&](JsonObject& o, bool flat) { read_optimizer(o, c.optimizer, flat); });
    part("schedule", [&](JsonObject& o, bool flat) { read_schedule(o, c, flat); });
    part("loss", [&](JsonObject& o, bool flat) { read_loss(o, c, flat); });
    // The model last, after finish(): a misspelt key is named before the model is checked.
    const json* model = r.get("model");
    r.finish();
    if (model) c.model = ModelConfig::from_json(*model, r.field("model"));
    c.validate(where);
    return c;
}

TrainConfig TrainConfig::load(const fs::path& path) {
    return from_json(read_json_file(path), path.string() + ":");
}

std::unique_ptr<ad::Schedule> TrainConfig::make_schedule() const {
    ad::ScheduleConfig s;
    s.type = schedule;
    s.lr = optimizer.lr;
    s.min_lr = min_lr;
    s.total_steps = std::max<int64_t>(1, steps - warmup_steps);
    s.step_size = step_size;
    s.gamma = gamma;
    s.warmup_steps = warmup_steps;
    return ad::make_schedule(s);
}

}  // namespace lsf::train
