#include "train/trainer.h"

#include "autodiff/ops.h"
#include "autodiff/serialize.h"
#include "core/asset.h"
#include "core/communicator.h"
#include "core/envmap.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/json.h"
#include "core/gbuffer.h"
#include "core/log.h"
#include "core/metrics.h"
#include "core/raycast.h"
#include "model/prepare.h"
#include "datasets-synthetic/dataset.h"
#include "train/checkpoint.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>

namespace lsf::train {

namespace fs = std::filesystem;
using json = nlohmann::json;

ad::Tensor hdr_loss(const std::string& name, const ad::Tensor& pred, const ad::Tensor& target,
                    double eps) {
    if (name == "relative_l2") return ad::relative_l2_loss(pred, target, eps);
    if (name == "l2") return ad::l2_loss(pred, target);
    if (name == "log_l2") {
        // Clamp at 0 before the log: the model's radiance is >= 0 by construction, the clamp only
        // guards log against rounding below -1.
        const ad::Tensor lp = ad::log(ad::add(ad::relu(pred), 1.0));
        const ad::Tensor lt = ad::log(ad::add(ad::relu(target), 1.0));
        return ad::l2_loss(lp, lt);
    }
    fail("TrainConfig.loss", "unknown loss \"{}\"", name);
}

// ---- the sample cache --------------------------------------------------------------------------

namespace {

// One asset as the model reads it (model/prepare.h).
using AssetData = ModelAsset;

struct ViewData {  // one (asset, view)
    int asset = 0;
    Camera camera;
    std::vector<GBufferSample> pixels;
    std::vector<float> rows;  // pixels x F
    std::vector<uint8_t> mask;
    std::vector<uint32_t> train_pixels;  // indices into pixels the training batches draw from
};

struct ImageData {  // one dataset image
    size_t dataset_index = 0;
    int view = 0;      // into views
    int lighting = 0;  // into lightings
    Image reference;
    const std::vector<Vec3f>* back = nullptr;       // per-vertex B of (asset, lighting), or null
    const std::vector<Vec3f>* diffusion = nullptr;  // per-vertex Delta, or null
    std::vector<float> target;                      // pixels x 3, exposed
    float exposure = 1.0f;
};

void write_metrics_csv(const fs::path& path, const std::vector<MetricsRow>& rows) {
    std::string s = "step,loss,lr,val_loss,val_psnr,val_ssim,seconds,skipped_steps\n";
    for (const auto& r : rows)
        s += fmt::format("{},{:.9g},{:.9g},{:.9g},{:.6f},{:.6f},{:.3f},{}\n", r.step, r.loss, r.lr,
                         r.val_loss, r.val_psnr, r.val_ssim, r.seconds, r.skipped_steps);
    atomic_write_text(path, s);
}

json rows_to_json(const std::vector<MetricsRow>& rows) {
    json a = json::array();
    for (const auto& r : rows)
        a.push_back(
            {r.step, r.loss, r.lr, r.val_loss, r.val_psnr, r.val_ssim, r.seconds, r.skipped_steps});
    return a;
}

std::vector<MetricsRow> rows_from_json(const json& a) {
    std::vector<MetricsRow> rows;
    if (!a.is_array()) return rows;
    for (const auto& e : a) {
        MetricsRow r;
        r.step = e[0];
        r.loss = e[1];
        r.lr = e[2];
        r.val_loss = e[3];
        r.val_psnr = e[4];
        r.val_ssim = e[5];
        r.seconds = e[6];
        r.skipped_steps = e[7];
        rows.push_back(r);
    }
    return rows;
}

// Rows [r0, r1) of a heap [N, C] f64 tensor.
ad::Tensor heap_rows(const ad::Tensor& t, int64_t r0, int64_t r1) {
    if (r0 == 0 && r1 == t.dim(0)) return t;
    const int64_t c = t.dim(1);
    ad::Tensor out = ad::Tensor::empty(ad::Shape{r1 - r0, c}, ad::DType::F64);
    std::copy_n(t.data<double>() + r0 * c, (r1 - r0) * c, out.data<double>());
    return out;
}

// The trainable parameters' gradients (in their dtype) and the loss of each batch part this
// rank differentiates; sum_parts gathers every rank's parts and writes their sum, in part order
// and in double, into the parameters' grads. The sum starts from part 0's values, so one part
// passes through bit for bit (signed zeros included).
class GradientBuffer {
public:
    GradientBuffer(ad::ParameterSet& params, int parts) {
        for (ad::Parameter& p : params)
            if (p.trainable) {
                params_.push_back(&p);
                block_ += p.grad.nbytes();
            }
        block_ += sizeof(double);
        mine_.resize(block_ * size_t(parts));
    }

    void store(int part, double loss) {
        std::byte* out = mine_.data() + block_ * size_t(part);
        for (const ad::Parameter* p : params_) {
            ad::dispatch(p->grad.dtype(), [&](auto tag) {
                using T = decltype(tag);
                std::memcpy(out, p->grad.data<T>(), p->grad.nbytes());
            });
            out += p->grad.nbytes();
        }
        std::memcpy(out, &loss, sizeof(double));
    }

    // Returns the batch's loss, the sum of the parts'.
    double sum_parts(Communicator& comm) {
        const std::vector<std::byte> all =
            allgather_values<std::byte>(comm, std::span<const std::byte>(mine_));
        const size_t parts = all.size() / block_;
        size_t offset = 0;
        for (ad::Parameter* p : params_) {
            ad::dispatch(p->grad.dtype(), [&](auto tag) {
                using T = decltype(tag);
                const size_t n = size_t(p->grad.numel());
                T* g = p->grad.data<T>();
                std::vector<T> part(n);
                auto read = [&](size_t k) {
                    std::memcpy(part.data(), all.data() + k * block_ + offset, n * sizeof(T));
                };
                read(0);
                if (parts == 1) {
                    std::copy(part.begin(), part.end(), g);
                    return;
                }
                sum_.assign(part.begin(), part.end());
                for (size_t k = 1; k < parts; ++k) {
                    read(k);
                    for (size_t i = 0; i < n; ++i) sum_[i] += double(part[i]);
                }
                for (size_t i = 0; i < n; ++i) g[i] = T(sum_[i]);
            });
            offset += p->grad.nbytes();
        }
        double loss = 0.0;
        for (size_t k = 0; k < parts; ++k) {
            double v;
            std::memcpy(&v, all.data() + k * block_ + offset, sizeof(double));
            loss = k == 0 ? v : loss + v;
        }
        received_ = int64_t(all.size() - mine_.size());
        return loss;
    }

    int64_t received_bytes() const { return received_; }

private:
    std::vector<ad::Parameter*> params_;
    size_t block_ = 0;  // bytes per part: the gradients, then the loss (f64)
    std::vector<std::byte> mine_;
    std::vector<double> sum_;
    int64_t received_ = 0;
};

}  // namespace

struct Trainer::Impl {
    const data::Dataset& dataset;
    TrainConfig config;
    Model model;
    std::unique_ptr<ad::Optimizer> optimizer;
    std::unique_ptr<ad::Schedule> schedule;
    ad::Rng rng;
    int64_t step = 0;
    double elapsed = 0.0;
    double loss_sum = 0.0;
    int64_t loss_count = 0;
    std::vector<MetricsRow> rows;
    TrainTiming timing;

    std::vector<std::shared_ptr<const AssetData>> assets;
    std::vector<std::shared_ptr<const PreparedLighting>> lightings;
    std::vector<ViewData> views;
    std::vector<ImageData> train, val;
    std::vector<int64_t> train_prefix;  // cumulative masked pixels of train images
    std::map<std::string, int> asset_index, hdri_index;
    std::map<std::pair<int, std::string>, int> view_index;
    std::map<std::pair<int, int>, VertexLighting> lit;  // (asset, lighting) -> B, Delta

    Impl(const data::Dataset& d, const TrainConfig& c)
        : dataset(d), config(c), model(c.model), rng(c.seed) {
        config.validate();
        if (model.parameters().size() == 0)
            fail("training config",
                 "model.terms: nothing to train: no term needs a network (field, "
                 "learned_specular, learned_scattering, roughness_correction, learned_gain, "
                 "transmission, diffusion are all off); turn one on");
        optimizer = ad::make_optimizer(model.parameters(), config.optimizer);
        schedule = config.make_schedule();
        for (size_t i = 0; i < d.images.size(); ++i) {
            const auto& im = d.images[i];
            if (im.split == "train")
                train.push_back(make_image(i));
            else if (im.split == "val")
                val.push_back(make_image(i));
        }
        if (train.empty()) fail(d.root.string(), "dataset has no training images");
        int64_t acc = 0;
        for (const auto& im : train) {
            acc += int64_t(views[size_t(im.view)].train_pixels.size());
            train_prefix.push_back(acc);
        }
        if (acc == 0) fail(d.root.string(), "training images have no masked pixels");
    }

    int get_asset(const std::string& id) {
        if (auto it = asset_index.find(id); it != asset_index.end()) return it->second;
        assets.push_back(prepare_model_asset(
            std::make_shared<const Asset>(load_asset(dataset.resolve(dataset.asset(id).path))),
            AssetPrepareSettings::for_model(config.model)));
        return asset_index[id] = int(assets.size() - 1);
    }

    int get_lighting(const std::string& id) {
        if (auto it = hdri_index.find(id); it != hdri_index.end()) return it->second;
        const auto& h = dataset.hdri(id);
        const EnvMap env = EnvMap::load(dataset.resolve(h.path), h.rotation_deg);
        lightings.push_back(std::make_shared<const PreparedLighting>(
            prepare_lighting(env, config.model.skydome, config.model.lighting,
                             config.model.terms.surface && config.model.terms.env_specular)));
        return hdri_index[id] = int(lightings.size() - 1);
    }

    int get_view(int asset, const std::string& view_id) {
        if (auto it = view_index.find({asset, view_id}); it != view_index.end()) return it->second;
        ViewData v;
        v.asset = asset;
        v.camera = dataset.view(view_id).camera;
        const AssetData& a = *assets[size_t(asset)];
        v.pixels = cast_primary(v.camera, *a.scene);
        const size_t F = size_t(a.features.layout.count);
        v.rows.resize(v.pixels.size() * F);
        v.mask.assign(size_t(v.camera.width) * size_t(v.camera.height), 0);
        for (size_t i = 0; i < v.pixels.size(); ++i) {
            sample_features(a.features, *a.asset, v.pixels[i].tri, v.pixels[i].bary, v.pixels[i].wo,
                            v.rows.data() + i * F, v.pixels[i].footprint_m);
            v.mask[size_t(v.pixels[i].pixel)] = 1;
        }
        const std::vector<uint8_t> silhouette = config.skip_silhouettes
                                                    ? edge_pixels(v.camera, v.pixels, false)
                                                    : std::vector<uint8_t>();
        for (size_t i = 0; i < v.pixels.size(); ++i)
            if (silhouette.empty() || !silhouette[size_t(v.pixels[i].pixel)])
                v.train_pixels.push_back(uint32_t(i));
        if (v.train_pixels.empty())  // a view that is all silhouette (tiny images): keep it all
            for (size_t i = 0; i < v.pixels.size(); ++i) v.train_pixels.push_back(uint32_t(i));
        views.push_back(std::move(v));
        return view_index[{asset, view_id}] = int(views.size() - 1);
    }

    ImageData make_image(size_t index) {
        const auto& im = dataset.images[index];
        ImageData d;
        d.dataset_index = index;
        const int asset = get_asset(im.asset);
        d.lighting = get_lighting(im.hdri);
        d.view = get_view(asset, im.view);
        const ModelTerms& terms = config.model.terms;
        if (terms.transmission || terms.diffusion) {
            const auto key = std::make_pair(asset, d.lighting);
            auto it = lit.find(key);
            if (it == lit.end()) {
                const AssetData& a = *assets[size_t(asset)];
                it = lit.emplace(key, a.lighting(lightings[size_t(d.lighting)]->lights,
                                                 terms.transmission, terms.diffusion))
                         .first;
            }
            if (!it->second.back.empty()) d.back = &it->second.back;
            if (!it->second.delta.empty()) d.diffusion = &it->second.delta;
        }
        d.reference = load_image(dataset.resolve(im.path));
        const ViewData& v = views[size_t(d.view)];
        if (d.reference.width != v.camera.width || d.reference.height != v.camera.height)
            fail(dataset.resolve(im.path).string(), "image is {}x{}, the view's camera is {}x{}",
                 d.reference.width, d.reference.height, v.camera.width, v.camera.height);
        d.exposure = float(metrics_exposure(d.reference, v.mask));
        d.target.resize(v.pixels.size() * 3);
        for (size_t i = 0; i < v.pixels.size(); ++i) {
            const int p = v.pixels[i].pixel;
            const Vec3f c = d.reference.rgb_at(p % d.reference.width, p / d.reference.width);
            for (int k = 0; k < 3; ++k) d.target[i * 3 + size_t(k)] = c[k] * d.exposure;
        }
        return d;
    }

    SampleRow sample_row(const ImageData& im, size_t pixel) const {
        const ViewData& v = views[size_t(im.view)];
        const AssetData& a = *assets[size_t(v.asset)];
        const GBufferSample& g = v.pixels[pixel];
        return {v.rows.data() + pixel * size_t(a.features.layout.count),
                &a.cache,
                a.asset->mesh.triangles[size_t(g.tri)],
                g.bary,
                im.lighting,
                im.back,
                im.diffusion};
    }

    // One optimisation step; returns the loss (NaN when the step was skipped). Every rank of
    // `comm` calls it alike (header comment, "Data parallelism").
    double train_step(ad::Tape& tape, Communicator& comm) {
        const int N = config.batch_rows;
        std::vector<SampleRow> rows(static_cast<size_t>(N));
        std::vector<float> target(static_cast<size_t>(N) * 3), exposure(static_cast<size_t>(N));
        for (int r = 0; r < N; ++r) {
            const int64_t g = int64_t(rng.below(uint64_t(train_prefix.back())));
            const size_t i = size_t(std::upper_bound(train_prefix.begin(), train_prefix.end(), g) -
                                    train_prefix.begin());
            const int64_t base = i == 0 ? 0 : train_prefix[i - 1];
            const size_t px = views[size_t(train[i].view)].train_pixels[size_t(g - base)];
            rows[size_t(r)] = sample_row(train[i], px);
            for (int k = 0; k < 3; ++k)
                target[size_t(r) * 3 + size_t(k)] = train[i].target[px * 3 + size_t(k)];
            exposure[size_t(r)] = train[i].exposure;
        }
        const ad::Tensor jitter = shell_jitter(config.model, rng, N);

        const int parts = config.batch_parts, ranks = comm.size();
        const int first = comm.rank() * (parts / ranks), last = first + parts / ranks;
        GradientBuffer grads(model.parameters(), last - first);
        for (int part = first; part < last; ++part) {
            const int r0 = int(int64_t(N) * part / parts),
                      r1 = int(int64_t(N) * (part + 1) / parts);
            const int n = r1 - r0;
            Batch batch = make_batch(
                config.model, std::span<const SampleRow>(rows).subspan(size_t(r0), size_t(n)),
                lightings);
            if (jitter.defined()) batch.shell_jitter = heap_rows(jitter, r0, r1);
            const ad::Tensor t = ad::Tensor::from_floats(
                {n, 3}, std::span<const float>(target).subspan(size_t(r0) * 3, size_t(n) * 3));
            const ad::Tensor k = ad::Tensor::from_floats(
                {n, 1}, std::span<const float>(exposure).subspan(size_t(r0), size_t(n)));

            optimizer->zero_grad();
            tape.reset();
            const ModelOutputs out = model.forward_all(batch, tape);
            ad::Tensor loss = hdr_loss(config.loss, ad::mul(out.rgb, tape.constant(k)),
                                       tape.constant(t), config.loss_eps);
            if (out.transfer.defined() && config.transfer_l2 > 0)
                loss = loss + ad::mean(ad::square(out.transfer)) * config.transfer_l2;
            // The part's share of the batch's mean.
            if (parts > 1) loss = loss * (double(n) / double(N));
            const double value = loss.item();
            tape.backward(loss);
            grads.store(part - first, value);
        }
        // The barrier splits the wait for the slowest rank from the transfer in the timings.
        auto since = [](auto t) {
            return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
        };
        const auto t_wait = std::chrono::steady_clock::now();
        if (comm.size() > 1) comm.barrier();
        timing.wait_seconds += since(t_wait);
        const auto t_exchange = std::chrono::steady_clock::now();
        const double value = grads.sum_parts(comm);
        timing.exchange_seconds += since(t_exchange);
        timing.exchange_bytes = grads.received_bytes();
        optimizer->set_learning_rate(schedule->lr(step));
        const ad::StepResult res = optimizer->step();
        ++step;
        return res.applied ? value : std::nan("");
    }

    // Prediction of a whole image (masked pixels), in linear radiance.
    Image render(const ImageData& im) {
        const ViewData& v = views[size_t(im.view)];
        Image out = Image::rgb(v.camera.width, v.camera.height);
        ad::Tape tape;
        const size_t chunk = size_t(config.batch_rows);
        for (size_t s = 0; s < v.pixels.size(); s += chunk) {
            const size_t e = std::min(v.pixels.size(), s + chunk);
            std::vector<SampleRow> rows;
            for (size_t p = s; p < e; ++p) rows.push_back(sample_row(im, p));
            const Batch batch = make_batch(config.model, rows, lightings);
            tape.reset();
            ad::NoGrad ng(tape);
            const ad::Tensor rgb = model.forward(batch, tape);
            const auto vals = rgb.to_vector();
            for (size_t p = s; p < e; ++p) {
                const int px = v.pixels[p].pixel;
                const size_t r = p - s;
                out.set_rgb(
                    px % out.width, px / out.width,
                    Vec3f(float(vals[r * 3]), float(vals[r * 3 + 1]), float(vals[r * 3 + 2])));
            }
        }
        return out;
    }

    double image_loss(const ImageData& im, const Image& pred) {
        const ViewData& v = views[size_t(im.view)];
        const int64_t n = int64_t(v.pixels.size());
        if (n == 0) return 0.0;
        std::vector<float> p(size_t(n) * 3);
        for (size_t i = 0; i < v.pixels.size(); ++i) {
            const int px = v.pixels[i].pixel;
            const Vec3f c = pred.rgb_at(px % pred.width, px / pred.width);
            for (int k = 0; k < 3; ++k) p[i * 3 + size_t(k)] = c[k] * im.exposure;
        }
        ad::Tape tape;
        ad::NoGrad ng(tape);
        return hdr_loss(config.loss, tape.constant(ad::Tensor::from_floats({n, 3}, p)),
                        tape.constant(ad::Tensor::from_floats({n, 3}, im.target)), config.loss_eps)
            .item();
    }

    std::vector<const ImageData*> val_set() const {
        const auto& src = val.empty() ? train : val;  // no val split: monitor on train images
        std::vector<const ImageData*> out;
        const size_t n =
            config.val_images > 0 ? std::min(src.size(), size_t(config.val_images)) : src.size();
        for (size_t i = 0; i < n; ++i) out.push_back(&src[i]);
        return out;
    }

    ValidationResult validate(const fs::path& preview_dir) {
        ValidationResult r;
        for (const ImageData* im : val_set()) {
            const Image pred = render(*im);
            const ViewData& v = views[size_t(im->view)];
            const ImageMetrics m = compare_images(pred, im->reference, v.mask);
            r.loss += image_loss(*im, pred);
            r.psnr += m.psnr;
            r.ssim += m.ssim;
            if (!preview_dir.empty() && r.images == 0) write_preview(preview_dir, *im, pred);
            ++r.images;
        }
        if (r.images > 0) {
            r.loss /= r.images;
            r.psnr /= r.images;
            r.ssim /= r.images;
        }
        return r;
    }

    // prediction | reference | error heatmap, exposed like the metrics.
    void write_preview(const fs::path& dir, const ImageData& im, const Image& pred) {
        const int W = pred.width, H = pred.height;
        Image out = Image::rgb(3 * W, H);
        const ViewData& v = views[size_t(im.view)];
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const Vec3f p = pred.rgb_at(x, y) * im.exposure;
                const Vec3f t = im.reference.rgb_at(x, y) * im.exposure;
                out.set_rgb(x, y, p);
                out.set_rgb(W + x, y, t);
                if (!v.mask[size_t(y * W + x)]) continue;
                // Relative error e in [0, 1] mapped blue -> green -> red.
                const float e =
                    std::min(1.0f, std::abs(luminance(p) - luminance(t)) / (luminance(t) + 0.05f));
                const Vec3f c =
                    e < 0.5f ? Vec3f(0, 2 * e, 1 - 2 * e) : Vec3f(2 * e - 1, 2 - 2 * e, 0);
                out.set_rgb(2 * W + x, y, c);
            }
        fs::create_directories(dir);
        write_png(dir / fmt::format("step_{:07d}.png", step), out);
    }

    TrainCheckpoint make_checkpoint() const {
        TrainCheckpoint c;
        c.train_config = config.to_json();
        c.step = step;
        c.rng = rng_state(rng);
        c.elapsed_seconds = elapsed;
        c.extra = {
            {"metrics", rows_to_json(rows)}, {"loss_sum", loss_sum}, {"loss_count", loss_count}};
        c.state = ad::save_checkpoint(model.parameters(), optimizer.get());
        return c;
    }

    void restore(const TrainCheckpoint& c, const std::string& source) {
        ad::load_checkpoint(c.state, model.parameters(), optimizer.get(), source);
        step = c.step;
        rng = rng_from_state(c.rng);
        elapsed = c.elapsed_seconds;
        rows = rows_from_json(c.extra.value("metrics", json()));
        loss_sum = c.extra.value("loss_sum", 0.0);
        loss_count = c.extra.value("loss_count", int64_t(0));
    }
};

Trainer::Trainer(const data::Dataset& dataset, const TrainConfig& config)
    : impl_(std::make_unique<Impl>(dataset, config)) {}
Trainer::~Trainer() = default;

const TrainConfig& Trainer::config() const { return impl_->config; }
Model& Trainer::model() { return impl_->model; }
int64_t Trainer::step() const { return impl_->step; }
const std::vector<MetricsRow>& Trainer::metrics() const { return impl_->rows; }
const TrainTiming& Trainer::timing() const { return impl_->timing; }
ValidationResult Trainer::validate() { return impl_->validate({}); }

Image Trainer::render_image(size_t image_index) {
    for (const auto* set : {&impl_->train, &impl_->val})
        for (const auto& im : *set)
            if (im.dataset_index == image_index) return impl_->render(im);
    fail("Trainer::render_image", "image {} is not a train or val image", image_index);
}

void Trainer::train(const TrainOptions& o) {
    Impl& s = *impl_;
    Communicator& comm = o.comm ? *o.comm : single_process();
    // Rank 0 alone writes the run folder; every rank holds the same state.
    const bool writer = comm.rank() == 0;
    if (o.resume) {
        const TrainCheckpoint c = load_latest_checkpoint(o.run_dir);
        s.restore(c, (o.run_dir / kCheckpointName).string());
        spdlog::info("resumed {} at step {}", o.run_dir.string(), s.step);
    }
    const int ranks = comm.size();
    if (ranks > 1 && s.config.batch_parts == 1 && s.step == 0) {
        s.config.batch_parts = std::min(ranks, s.config.batch_rows);
        spdlog::info(
            "data-parallel: {} ranks, so batch_parts {} (a 1-process run with "
            "\"batch_parts\": {} gives the same weights)",
            ranks, s.config.batch_parts, s.config.batch_parts);
    }
    if (s.config.batch_parts % ranks != 0)
        fail("training config",
             "batch_parts: {} is not a multiple of the {} data-parallel ranks (each rank "
             "differentiates batch_parts / ranks parts of the batch){}",
             s.config.batch_parts, ranks,
             s.step > 0 ? "; resume this run on a rank count that divides it" : "");
    if (!o.run_dir.empty() && writer) {
        fs::create_directories(o.run_dir);
        atomic_write_text(o.run_dir / "config.json", s.config.to_json().dump(2));
    }
    const int64_t end = o.max_steps_this_call > 0
                            ? std::min(s.config.steps, s.step + o.max_steps_this_call)
                            : s.config.steps;
    Progress progress("train", end - s.step);
    ad::Tape tape;
    const auto t0 = std::chrono::steady_clock::now();
    const double elapsed0 = s.elapsed;
    auto now_elapsed = [&] {
        return elapsed0 +
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    };
    s.timing = TrainTiming{};
    while (s.step < end) {
        const auto t_step = std::chrono::steady_clock::now();
        const double loss = s.train_step(tape, comm);
        s.timing.step_seconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t_step).count();
        ++s.timing.steps;
        if (std::isfinite(loss)) {
            s.loss_sum += loss;
            ++s.loss_count;
        }
        s.elapsed = now_elapsed();
        if (o.progress) {
            progress.add(1);
            if (s.step % 10 == 0)
                progress.set_suffix(fmt::format("loss {:.4g} {:.1f} it/s", loss,
                                                double(s.step) / std::max(1e-9, s.elapsed)));
        }
        const bool last = s.step == s.config.steps;
        if (writer &&
            ((s.config.val_interval > 0 && s.step % s.config.val_interval == 0) || last)) {
            const fs::path previews =
                (o.write_previews && !o.run_dir.empty()) ? o.run_dir / "previews" : fs::path();
            const ValidationResult v = s.validate(previews);
            MetricsRow r;
            r.step = s.step;
            r.loss = s.loss_count > 0 ? s.loss_sum / double(s.loss_count) : std::nan("");
            r.lr = s.optimizer->learning_rate();
            r.val_loss = v.loss;
            r.val_psnr = v.psnr;
            r.val_ssim = v.ssim;
            r.seconds = s.elapsed;
            r.skipped_steps = s.optimizer->skipped_steps();
            s.rows.push_back(r);
            s.loss_sum = 0.0;
            s.loss_count = 0;
            spdlog::info("step {} loss {:.5g} val_loss {:.5g} psnr {:.2f} ssim {:.4f} skipped {}",
                         r.step, r.loss, r.val_loss, r.val_psnr, r.val_ssim, r.skipped_steps);
            if (!o.run_dir.empty()) {
                write_metrics_csv(o.run_dir / "metrics.csv", s.rows);
                write_png(o.run_dir / "loss_plot.png", plot_metrics(s.rows));
            }
        }
        if (!o.run_dir.empty() && writer &&
            ((s.config.checkpoint_interval > 0 && s.step % s.config.checkpoint_interval == 0) ||
             s.step == end))
            save_checkpoint(o.run_dir, s.make_checkpoint());
    }
    progress.finish();
    const TrainTiming& t = s.timing;
    if (t.steps > 0)
        spdlog::info(
            "train: {} steps, {:.2f} ms per step ({} rank{} x {} part{}; gradient exchange "
            "{:.3f} ms per step, {} KB per rank, after waiting {:.3f} ms for the slowest rank)",
            t.steps, 1e3 * t.step_seconds / double(t.steps), ranks, ranks > 1 ? "s" : "",
            s.config.batch_parts / ranks, s.config.batch_parts / ranks > 1 ? "s" : "",
            1e3 * t.exchange_seconds / double(t.steps), t.exchange_bytes / 1024,
            1e3 * t.wait_seconds / double(t.steps));
}

void run_training(const fs::path& data_dir, const TrainConfig& config, const TrainOptions& options,
                  int64_t steps) {
    const data::Dataset dataset = data::load_dataset(data_dir);
    TrainConfig cfg = config;
    if (options.resume) {
        const TrainCheckpoint c = load_latest_checkpoint(options.run_dir);
        cfg = TrainConfig::from_json(
            c.train_config, (options.run_dir / kCheckpointName).string() + ":meta.train_config");
    }
    if (steps > 0) cfg.steps = options.resume ? std::max(cfg.steps, steps) : steps;
    Trainer trainer(dataset, cfg);
    trainer.train(options);
}

// ---- plot --------------------------------------------------------------------------------------

Image plot_metrics(const std::vector<MetricsRow>& rows, int width, int height) {
    Image img = Image::rgb(width, height, 1.0f);
    const int left = 40, right = width - 40, top = 20, bottom = height - 30;
    auto put = [&](int x, int y, const Vec3f& c) {
        if (x >= 0 && y >= 0 && x < width && y < height) img.set_rgb(x, y, c);
    };
    auto line = [&](float x0, float y0, float x1, float y1, const Vec3f& c) {
        const int n = int(std::max(std::abs(x1 - x0), std::abs(y1 - y0))) + 1;
        for (int i = 0; i <= n; ++i) {
            const float t = float(i) / float(n);
            put(int(std::lround(x0 + t * (x1 - x0))), int(std::lround(y0 + t * (y1 - y0))), c);
        }
    };
    const Vec3f axis(0.2f, 0.2f, 0.2f), grid(0.85f, 0.85f, 0.85f);
    // Grid: ten vertical and horizontal ticks.
    for (int i = 0; i <= 10; ++i) {
        const float x = left + (right - left) * i / 10.0f, y = top + (bottom - top) * i / 10.0f;
        line(x, top, x, bottom, grid);
        line(left, y, right, y, grid);
        line(x, bottom, x, bottom + 5, axis);
        line(left - 5, y, left, y, axis);
        line(right, y, right + 5, y, axis);
    }
    line(left, bottom, right, bottom, axis);
    line(left, top, left, bottom, axis);
    line(right, top, right, bottom, axis);
    if (rows.empty()) return img;
    const double s0 = 0, s1 = double(std::max<int64_t>(1, rows.back().step));
    double lmin = 1e300, lmax = -1e300, pmin = 1e300, pmax = -1e300;
    for (const auto& r : rows) {
        if (std::isfinite(r.loss) && r.loss > 0) {
            lmin = std::min(lmin, std::log10(r.loss));
            lmax = std::max(lmax, std::log10(r.loss));
        }
        pmin = std::min(pmin, r.val_psnr);
        pmax = std::max(pmax, r.val_psnr);
    }
    // Whole decades for the log loss axis (each tick on the left = a tenth of the span).
    lmin = std::floor(lmin), lmax = std::max(lmin + 1, std::ceil(lmax));
    pmin = std::floor(pmin), pmax = std::max(pmin + 1, std::ceil(pmax));
    auto X = [&](double s) { return float(left + (right - left) * (s - s0) / (s1 - s0)); };
    auto YL = [&](double l) { return float(bottom - (bottom - top) * (l - lmin) / (lmax - lmin)); };
    auto YP = [&](double p) { return float(bottom - (bottom - top) * (p - pmin) / (pmax - pmin)); };
    const Vec3f loss_c(0.85f, 0.2f, 0.1f), psnr_c(0.1f, 0.3f, 0.85f);
    for (size_t i = 1; i < rows.size(); ++i) {
        const auto &a = rows[i - 1], &b = rows[i];
        if (std::isfinite(a.loss) && std::isfinite(b.loss) && a.loss > 0 && b.loss > 0)
            line(X(double(a.step)), YL(std::log10(a.loss)), X(double(b.step)),
                 YL(std::log10(b.loss)), loss_c);
        line(X(double(a.step)), YP(a.val_psnr), X(double(b.step)), YP(b.val_psnr), psnr_c);
    }
    return img;
}

}  // namespace lsf::train
