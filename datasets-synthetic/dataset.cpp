#include "datasets-synthetic/dataset.h"

#include "core/json.h"

#include "core/envmap.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/image.h"
#include "core/log.h"
#include "core/scene.h"
#include "datasets-synthetic/path_tracer.h"
#include "datasets-synthetic/procedural_hdri.h"
#include "datasets-synthetic/procedural_head.h"
#include "datasets-synthetic/procedural_jade.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <map>
#include <set>

namespace lsf::data {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kManifest = "manifest.json";

uint64_t mix_seed(uint64_t a, uint64_t b) {
    // splitmix64 step over a ^ golden-ratio-spread b: distinct, well-mixed per-image seeds.
    uint64_t z = a ^ (b + 0x9e3779b97f4a7c15ull + (a << 6) + (a >> 2));
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

// Train and test HDRIs each cycle through the kinds from the start, so a small preset's held-out
// maps are kinds it trained on (the interiors first: real interiors were the worst case).
const char* kHdriKinds[] = {"studio", "sky", "interior", "overcast", "random"};

// Views on an orbit around the head: yaw/pitch pairs spread over the frontal half, so held-out
// views sit between and beside training views.
std::vector<std::pair<float, float>> view_angles(int n, uint64_t seed, float yaw_span) {
    std::vector<std::pair<float, float>> out;
    for (int i = 0; i < n; ++i) {
        const float t = n == 1 ? 0.5f : float(i) / float(n - 1);
        const float yaw = -yaw_span + 2.0f * yaw_span * t;
        const uint64_t h = mix_seed(seed, uint64_t(i));
        const float pitch = -10.0f + 25.0f * float(h % 1000) / 999.0f;
        out.emplace_back(yaw, pitch);
    }
    return out;
}

std::string split_of_image(const std::string& asset_split, const std::string& hdri_split,
                           const std::string& view_split) {
    if (asset_split == "test") {
        return (hdri_split == "train" && view_split == "train") ? "test_asset" : "";
    }
    if (view_split == "val") return hdri_split == "train" ? "val" : "";
    if (hdri_split == "test" && view_split == "train") return "test_hdri";
    if (hdri_split == "train" && view_split == "test") return "test_view";
    if (hdri_split == "train" && view_split == "train") return "train";
    return "";
}

void write_beauty(const fs::path& path, const Image& beauty, const Image* mask_source) {
    write_exr(path, beauty, /*half=*/false);
    // Preview exposure by the DESIGN.md rule: masked median luminance -> 0.18.
    std::vector<float> lum;
    const int mask_c = mask_source ? mask_source->channel_index("mask.Y") : -1;
    for (int y = 0; y < beauty.height; ++y)
        for (int x = 0; x < beauty.width; ++x) {
            if (mask_c >= 0 && mask_source->at(x, y)[mask_c] < 0.5f) continue;
            lum.push_back(luminance(beauty.rgb_at(x, y)));
        }
    float exposure = 0.0f;
    if (!lum.empty()) {
        std::nth_element(lum.begin(), lum.begin() + lum.size() / 2, lum.end());
        const float median = lum[lum.size() / 2];
        if (median > 0.0f) exposure = std::log2(0.18f / median);
    }
    fs::path png = path;
    png.replace_extension(".png");
    write_png(png, beauty, exposure);
}

}  // namespace

std::vector<float> head_tones(int train, int test) {
    // Evenly over MST 1-10 (bin centres), the held-out heads at interior levels so the test
    // measures interpolation between trained tones, not extrapolation past them.
    const int n = train + test;
    std::vector<int> test_k;
    for (int j = 0; j < test; ++j)
        test_k.push_back(int(std::lround(double(j + 1) * (n - 1) / (test + 1))));
    std::vector<float> train_tones, test_tones;
    for (int k = 0; k < n; ++k) {
        const float level = 1.0f + 9.0f * (float(k) + 0.5f) / float(n);
        (std::find(test_k.begin(), test_k.end(), k) != test_k.end() ? test_tones : train_tones)
            .push_back(level);
    }
    train_tones.insert(train_tones.end(), test_tones.begin(), test_tones.end());
    return train_tones;
}

DatasetPreset dataset_preset(const std::string& name) {
    DatasetPreset p;
    p.name = name;
    if (name == "tiny") {
        p.train_assets = 1, p.test_assets = 0, p.jade_assets = 0;
        p.train_hdris = 2, p.test_hdris = 1;
        p.train_views = 3, p.val_views = 1, p.test_views = 1;
        p.width = p.height = 48;
        p.train_spp = 16, p.test_spp = 128;
        p.hdri_width = 256;
        p.texture_size = 256;
        p.head_triangles = 8000;
        p.head_cell_mm = 3.0f;
        p.rotate_hdris = false;
    } else if (name == "micro") {
        // The trainer tests' and the stress bench's: weights, not quality, so seconds to make.
        p.train_assets = 1, p.test_assets = 0, p.jade_assets = 0;
        p.train_hdris = 1, p.test_hdris = 1;
        p.train_views = 2, p.val_views = 1, p.test_views = 1;
        p.width = p.height = 24;
        p.train_spp = 4, p.test_spp = 8;
        p.hdri_width = 128;
        p.texture_size = 128;
        p.head_triangles = 4000;
        p.head_cell_mm = 3.0f;
        p.rotate_hdris = false;
    } else if (name == "demo") {
        // Sized for the 10-minute budget on 2 cores: 24 train images at 16 spp and 46
        // high-spp (val / test) images, ~60M paths.
        p.train_assets = 2, p.test_assets = 1, p.jade_assets = 1;
        p.train_hdris = 3, p.test_hdris = 2;
        p.train_views = 4, p.val_views = 1, p.test_views = 2;
        p.width = p.height = 96;
        p.train_spp = 16, p.test_spp = 128;
        p.hdri_width = 512;
        p.texture_size = 512;
        p.head_triangles = 30000;
        p.head_cell_mm = 2.0f;
    } else if (name == "general") {
        // The general model's world (models/README.md): many tones, shapes, densities and
        // lights at demo image size. Its own test splits are a check; the held-out evaluation
        // with 1024-spp references is `lsf bench generalization`.
        p.train_assets = 6, p.test_assets = 2, p.jade_assets = 2;
        p.train_hdris = 10, p.test_hdris = 3;
        p.train_views = 4, p.val_views = 1, p.test_views = 1;
        p.width = p.height = 96;
        p.train_spp = 16, p.test_spp = 64;
        p.hdri_width = 512;
        p.texture_size = 512;
        p.head_triangles = 30000;
        p.head_cell_mm = 2.0f;
        p.vary_density = true;
        p.seed = 18;
    } else if (name == "full") {
        p.train_assets = 6, p.test_assets = 2, p.jade_assets = 1;
        p.train_hdris = 9, p.test_hdris = 3;
        p.train_views = 12, p.val_views = 2, p.test_views = 4;
        p.width = p.height = 256;
        p.train_spp = 64, p.test_spp = 1024;
        p.hdri_width = 1024;
        p.texture_size = 1024;
        p.head_triangles = 60000;
        p.head_cell_mm = 1.5f;
    } else {
        fail("--preset",
             "unknown dataset preset '{}' (expected tiny, demo, general or full; micro for tests)",
             name);
    }
    return p;
}

const DatasetAssetEntry& Dataset::asset(const std::string& id) const {
    for (const auto& a : assets)
        if (a.id == id) return a;
    fail((root / kManifest).string(), "unknown asset id '{}'", id);
}
const DatasetHdriEntry& Dataset::hdri(const std::string& id) const {
    for (const auto& h : hdris)
        if (h.id == id) return h;
    fail((root / kManifest).string(), "unknown hdri id '{}'", id);
}
const DatasetView& Dataset::view(const std::string& id) const {
    for (const auto& v : views)
        if (v.id == id) return v;
    fail((root / kManifest).string(), "unknown view id '{}'", id);
}
std::vector<uint8_t> load_gbuffer_mask(const Dataset& d, const std::string& asset,
                                       const std::string& view, int width, int height) {
    const DatasetGBuffer* gb = d.gbuffer(asset, view);
    if (!gb) return {};
    const fs::path path = d.resolve(gb->path);
    const Image g = load_image_channels(path);
    const int mc = g.channel_index("mask.Y");
    if (mc < 0) fail(path.string(), "no mask.Y channel");
    if (g.width != width || g.height != height)
        fail(path.string(), "G-buffer is {} x {}, expected {} x {}", g.width, g.height, width,
             height);
    std::vector<uint8_t> mask(size_t(g.pixel_count()));
    for (size_t i = 0; i < mask.size(); ++i)
        mask[i] = g.pixels[i * size_t(g.channels) + size_t(mc)] > 0.5f;
    return mask;
}

const DatasetGBuffer* Dataset::gbuffer(const std::string& a, const std::string& v) const {
    for (const auto& g : gbuffers)
        if (g.asset == a && g.view == v) return &g;
    return nullptr;
}
std::vector<const DatasetImage*> Dataset::images_in(const std::string& prefix) const {
    std::vector<const DatasetImage*> out;
    for (const auto& im : images)
        if (im.split.rfind(prefix, 0) == 0) out.push_back(&im);
    return out;
}

json dataset_to_json(const Dataset& d) {
    json j;
    j["format"] = "lsf-dataset";
    j["version"] = kDatasetFormatVersion;
    j["preset"] = d.preset;
    j["renderer"] = d.renderer;
    j["total_render_seconds"] = d.total_render_seconds;
    for (const auto& a : d.assets) {
        json e = {{"id", a.id},
                  {"path", a.path.string()},
                  {"kind", a.kind},
                  {"seed", a.seed},
                  {"split", a.split}};
        if (a.monk > 0.0f) e["monk_level"] = a.monk;
        j["assets"].push_back(e);
    }
    for (const auto& h : d.hdris)
        j["hdris"].push_back({{"id", h.id},
                              {"path", h.path.string()},
                              {"kind", h.kind},
                              {"seed", h.seed},
                              {"rotation_deg", h.rotation_deg},
                              {"split", h.split}});
    for (const auto& v : d.views)
        j["views"].push_back(
            {{"id", v.id}, {"camera", camera_to_json(v.camera)}, {"split", v.split}});
    for (const auto& g : d.gbuffers)
        j["gbuffers"].push_back({{"asset", g.asset}, {"view", g.view}, {"path", g.path.string()}});
    for (const auto& im : d.images)
        j["images"].push_back({{"asset", im.asset},
                               {"hdri", im.hdri},
                               {"view", im.view},
                               {"path", im.path.string()},
                               {"split", im.split},
                               {"spp", im.spp},
                               {"seed", im.seed},
                               {"render_seconds", im.render_seconds}});
    return j;
}

Dataset generate_dataset(const DatasetPreset& p, const fs::path& root,
                         const DatasetOptions& options) {
    if (fs::exists(root / kManifest) && !options.overwrite)
        fail(root.string(), "already holds a dataset (manifest.json); choose another folder");
    fs::create_directories(root / "assets");
    fs::create_directories(root / "hdris");
    fs::create_directories(root / "gbuffer");
    fs::create_directories(root / "beauty");
    fs::create_directories(root / "scenes");
    // A stale manifest must not describe the new, half-written folder.
    fs::remove(root / kManifest);

    Dataset d;
    d.root = root;
    d.preset = p.name;
    const auto t_start = std::chrono::steady_clock::now();

    // Assets: procedural heads (train first, then held out), then jade objects (train).
    std::vector<Asset> assets;
    const int heads = p.train_assets + p.test_assets;
    const std::vector<float> tones = head_tones(p.train_assets, p.test_assets);
    for (int i = 0; i < heads + p.jade_assets; ++i) {
        DatasetAssetEntry e;
        e.seed = mix_seed(p.seed, 100 + uint64_t(i));
        Asset asset;
        if (i < heads) {
            HeadOptions ho;
            ho.seed = e.seed;
            ho.texture_size = p.texture_size;
            static constexpr double kDensity[3] = {0.25, 1.0, 2.0};
            ho.target_triangles = p.vary_density
                                      ? int64_t(double(p.head_triangles) * kDensity[i % 3])
                                      : p.head_triangles;
            ho.cell_mm = p.head_cell_mm;
            ho.monk_level = tones[size_t(i)];
            asset = make_procedural_head(ho).asset;
            e.kind = "head";
            e.monk = ho.monk_level;
            e.split = i < p.train_assets ? "train" : "test";
        } else {
            JadeOptions jo;
            jo.seed = e.seed;
            jo.texture_size = p.texture_size;
            asset = make_procedural_jade(jo).asset;
            e.kind = "jade";
            e.split = "train";
        }
        e.id = fmt::format("{}{}", e.kind, i);
        e.path = fs::path("assets") / (e.id + ".glb");
        write_gltf(root / e.path, asset);
        spdlog::info("dataset: asset {} ({} triangles, {})", e.id, asset.mesh.triangle_count(),
                     e.split);
        d.assets.push_back(e);
        assets.push_back(std::move(asset));
    }

    // HDRIs, kinds cycled so train and test both see studio, sky and random lighting.
    std::vector<EnvMap> envs;
    for (int i = 0; i < p.train_hdris + p.test_hdris; ++i) {
        DatasetHdriEntry e;
        const bool train = i < p.train_hdris;
        e.kind = kHdriKinds[(train ? i : i - p.train_hdris) % 5];
        e.seed = mix_seed(p.seed, 200 + uint64_t(i));
        e.split = train ? "train" : "test";
        // Seeded rotations: the same kinds lit from every side.
        e.rotation_deg = p.rotate_hdris ? float(mix_seed(e.seed, 7) % 360) : 0.0f;
        e.id = fmt::format("{}{}", e.kind, i);
        e.path = fs::path("hdris") / (e.id + ".exr");
        HdriOptions ho;
        ho.kind = parse_hdri_kind(e.kind);
        ho.seed = e.seed;
        ho.width = p.hdri_width;
        Image img = make_procedural_hdri(ho).image;
        write_exr(root / e.path, img);
        envs.emplace_back(std::move(img), e.rotation_deg, 1.0f);
        d.hdris.push_back(e);
    }

    // Views: train, val and test angles interleaved on the same orbit.
    const int nviews = p.train_views + p.val_views + p.test_views;
    const auto angles = view_angles(nviews, p.seed, 55.0f);
    for (int i = 0; i < nviews; ++i) {
        DatasetView v;
        v.id = fmt::format("view{}", i);
        // Deterministic interleave: every k-th view is held out (test first, then val).
        const int k = std::max(1, nviews / std::max(1, p.test_views + p.val_views));
        const int slot = i % k == k / 2 ? i / k : -1;
        v.split = slot >= 0 && slot < p.test_views                            ? "test"
                  : slot >= p.test_views && slot < p.test_views + p.val_views ? "val"
                                                                              : "train";
        v.camera = orbit_camera(Vec3f(0.0f, 0.01f, 0.0f), 0.62f, angles[i].first, angles[i].second,
                                30.0f, p.width, p.height);
        d.views.push_back(v);
    }
    // Make the split counts exact whatever the interleave gave.
    auto count = [&](const char* s) {
        return int(std::count_if(d.views.begin(), d.views.end(),
                                 [&](const DatasetView& v) { return v.split == s; }));
    };
    for (auto& v : d.views) {
        if (v.split == "train" && count("test") < p.test_views)
            v.split = "test";
        else if (v.split == "train" && count("val") < p.val_views)
            v.split = "val";
    }

    d.renderer = {{"name", "lsf reference path tracer"},
                  {"max_depth", RenderSettings{}.max_depth},
                  {"rr_start_depth", RenderSettings{}.rr_start_depth},
                  {"train_spp", p.train_spp},
                  {"test_spp", p.test_spp},
                  {"width", p.width},
                  {"height", p.height}};

    // The work list, then render it (one PathTracer per (asset, hdri, spp)).
    struct Job {
        int asset, hdri, view;
        std::string split;
    };
    std::vector<Job> jobs;
    for (int a = 0; a < int(d.assets.size()); ++a)
        for (int h = 0; h < int(d.hdris.size()); ++h)
            for (int v = 0; v < int(d.views.size()); ++v) {
                const std::string s =
                    split_of_image(d.assets[a].split, d.hdris[h].split, d.views[v].split);
                if (!s.empty()) jobs.push_back({a, h, v, s});
            }
    int64_t total_pixels = 0;
    for (const Job& j : jobs)
        total_pixels +=
            int64_t(p.width) * p.height * (j.split == "train" ? p.train_spp : p.test_spp);
    Progress progress(fmt::format("dataset {} ({} images)", p.name, jobs.size()), total_pixels);
    if (!options.progress) progress.finish();

    std::set<std::pair<int, int>> gbuffer_done;
    for (const Job& job : jobs) {
        const int spp = job.split == "train" ? p.train_spp : p.test_spp;
        const bool need_gbuffer = !gbuffer_done.count({job.asset, job.view});
        RenderSettings rs;
        rs.spp = spp;
        rs.seed = mix_seed(mix_seed(p.seed, uint64_t(job.asset)),
                           mix_seed(uint64_t(job.hdri), uint64_t(job.view)));
        rs.aovs = need_gbuffer;
        rs.progress = false;
        const PathTraceResult r =
            render_reference(assets[job.asset], envs[job.hdri], d.views[job.view].camera, rs);
        const auto& ae = d.assets[job.asset];
        const auto& he = d.hdris[job.hdri];
        const auto& ve = d.views[job.view];
        if (need_gbuffer) {
            DatasetGBuffer g{ae.id, ve.id, fs::path("gbuffer") / (ae.id + "_" + ve.id + ".exr")};
            write_exr(root / g.path, r.aovs);
            d.gbuffers.push_back(g);
            gbuffer_done.insert({job.asset, job.view});
        }
        DatasetImage im;
        im.asset = ae.id, im.hdri = he.id, im.view = ve.id, im.split = job.split;
        im.spp = r.spp_done;
        im.seed = rs.seed;
        im.render_seconds = r.seconds;
        im.path = fs::path("beauty") / (ae.id + "_" + he.id + "_" + ve.id + ".exr");
        Image gb;
        const DatasetGBuffer* g = d.gbuffer(ae.id, ve.id);
        if (g) gb = need_gbuffer ? r.aovs : load_image_channels(root / g->path);
        write_beauty(root / im.path, r.beauty, gb.empty() ? nullptr : &gb);
        // The image as a scene file, so any renderer (render-reference, render, the baselines)
        // can render exactly this (asset, HDRI, view) and be compared with the beauty.
        {
            SceneDesc scene;
            scene.asset.path = fs::path("..") / ae.path;
            scene.hdri.path = fs::path("..") / he.path;
            scene.hdri.rotation_deg = he.rotation_deg;
            scene.camera = ve.camera;
            const fs::path scene_path =
                fs::path("scenes") / (ae.id + "_" + he.id + "_" + ve.id + ".json");
            atomic_write_text(root / scene_path, scene_to_json(scene).dump(2));
        }
        d.total_render_seconds += r.seconds;
        d.images.push_back(im);
        progress.add(int64_t(p.width) * p.height * spp);
    }
    progress.finish();

    atomic_write_text(root / kManifest, dataset_to_json(d).dump(2));
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    spdlog::info("dataset {}: {} images in {:.1f} s ({:.1f} s rendering) -> {}", p.name,
                 d.images.size(), wall, d.total_render_seconds, root.string());
    return d;
}

Dataset load_dataset(const fs::path& root) {
    const fs::path mpath = root / kManifest;
    const std::string where = mpath.string();
    if (!fs::exists(mpath)) {
        if (!fs::exists(root)) fail(root.string(), "dataset folder not found");
        fail(where, "not found: not a dataset folder, or its generation did not finish");
    }
    const json j = read_json_file(mpath);
    JsonObject r(j, where + ":", "a JSON object (the dataset manifest)");
    std::string format;
    r.string("format", format);
    if (format != "lsf-dataset")
        fail(r.field("format"), "expected \"lsf-dataset\", got \"{}\"", format);
    int version = 0;
    r.integer("version", version, kRequired);
    if (version != kDatasetFormatVersion)
        fail(r.field("version"), "{} is not supported (this lsf reads version {})", version,
             kDatasetFormatVersion);
    Dataset d;
    d.root = root;
    r.string("preset", d.preset);
    d.renderer = json::object();
    if (const json* v = r.get("renderer")) d.renderer = *v;  // free-form: the renderer's settings
    r.number("total_render_seconds", d.total_render_seconds);
    auto check_file = [&](const JsonObject& o, const fs::path& rel) {
        if (rel.is_absolute() || rel.string().find("..") != std::string::npos)
            fail(o.field("path"), "'{}' must be relative to the dataset folder", rel.string());
        if (!fs::exists(root / rel)) fail(o.field("path"), "file '{}' is missing", rel.string());
    };
    auto text = [](JsonObject& o, std::string_view key) {
        std::string v;
        o.string(key, v, kRequired);
        return v;
    };
    // The fields an asset and an HDRI entry share: id, path (a file that must exist), kind,
    // seed, split.
    auto read_source = [&](JsonObject& o, auto& e) {
        e.id = text(o, "id");
        e.path = text(o, "path");
        e.kind = "external";
        o.string("kind", e.kind);
        o.integer("seed", e.seed);
        e.split = text(o, "split");
        check_file(o, e.path);
    };
    for (JsonObject& a : r.objects("assets", kRequired)) {
        DatasetAssetEntry e;
        read_source(a, e);
        a.number("monk_level", e.monk);
        a.finish();
        d.assets.push_back(e);
    }
    for (JsonObject& h : r.objects("hdris", kRequired)) {
        DatasetHdriEntry e;
        read_source(h, e);
        h.number("rotation_deg", e.rotation_deg);
        h.finish();
        d.hdris.push_back(e);
    }
    size_t index = 0;
    for (JsonObject& v : r.objects("views", kRequired)) {
        DatasetView e;
        e.id = text(v, "id");
        e.split = text(v, "split");
        e.camera =
            camera_from_json(v.require("camera"), where, fmt::format("views[{}].camera", index++));
        v.finish();
        d.views.push_back(e);
    }
    for (JsonObject& g : r.objects("gbuffers")) {
        DatasetGBuffer e{
            .asset = text(g, "asset"), .view = text(g, "view"), .path = text(g, "path")};
        g.finish();
        check_file(g, e.path);
        d.gbuffers.push_back(e);
    }
    for (JsonObject& im : r.objects("images", kRequired)) {
        DatasetImage e;
        e.asset = text(im, "asset"), e.hdri = text(im, "hdri"), e.view = text(im, "view");
        e.path = text(im, "path");
        e.split = text(im, "split");
        im.integer("spp", e.spp);
        im.integer("seed", e.seed);
        im.number("render_seconds", e.render_seconds);
        im.finish();
        check_file(im, e.path);
        d.asset(e.asset), d.hdri(e.hdri), d.view(e.view);  // ids must resolve
        d.images.push_back(e);
    }
    r.finish();
    return d;
}

json describe_dataset(const Dataset& d) {
    json j;
    j["kind"] = "dataset";
    j["path"] = d.root.string();
    j["preset"] = d.preset;
    j["assets"] = d.assets.size();
    j["hdris"] = d.hdris.size();
    j["views"] = d.views.size();
    j["images"] = d.images.size();
    j["total_render_seconds"] = d.total_render_seconds;
    std::map<std::string, json> splits;
    for (const auto& im : d.images) {
        json& s = splits[im.split];
        if (s.is_null()) s = json::object();
        s["images"] = s.value("images", 0) + 1;
        s["spp"] = im.spp;
        s["render_seconds"] = s.value("render_seconds", 0.0) + im.render_seconds;
    }
    j["splits"] = splits;
    j["renderer"] = d.renderer;
    for (const auto& a : d.assets) j["asset_splits"][a.id] = a.split;
    for (const auto& h : d.hdris) j["hdri_splits"][h.id] = h.split;
    for (const auto& v : d.views) j["view_splits"][v.id] = v.split;
    return j;
}

}  // namespace lsf::data
