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
#include <cstdio>
#include <functional>
#include <map>
#include <optional>
#include <sstream>

namespace lsf::data {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kManifest = "manifest.json";
constexpr const char* kManifestFormat = "lsf-dataset";
constexpr const char* kShardDir = "shards";
constexpr const char* kShardFormat = "lsf-dataset-shard";
constexpr int kShardFormatVersion = 1;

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

// `mask`: the (asset, view) hit mask, one byte per pixel.
void write_beauty(const fs::path& path, const Image& beauty, const std::vector<uint8_t>& mask) {
    write_exr(path, beauty, /*half=*/false);
    // Preview exposure by the DESIGN.md rule: masked median luminance -> 0.18.
    std::vector<float> lum;
    for (int y = 0; y < beauty.height; ++y)
        for (int x = 0; x < beauty.width; ++x) {
            if (!mask[size_t(y) * size_t(beauty.width) + size_t(x)]) continue;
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

// The "format" and "version" fields that open a manifest and a shard record.
void read_format(JsonObject& r, const char* format, int version) {
    std::string f;
    r.string("format", f, kRequired);
    if (f != format) fail(r.field("format"), "expected \"{}\", got \"{}\"", format, f);
    int v = 0;
    r.integer("version", v, kRequired);
    if (v != version)
        fail(r.field("version"), "{} is not supported (this lsf reads version {})", v, version);
}

// An image's manifest entry (also a shard record's), and back.
json image_to_json(const DatasetImage& im) {
    return {{"asset", im.asset}, {"hdri", im.hdri},
            {"view", im.view},   {"path", im.path.string()},
            {"split", im.split}, {"spp", im.spp},
            {"seed", im.seed},   {"render_seconds", im.render_seconds}};
}

DatasetImage image_from_json(JsonObject& im) {
    auto text = [&](std::string_view key) {
        std::string v;
        im.string(key, v, kRequired);
        return v;
    };
    DatasetImage e;
    e.asset = text("asset"), e.hdri = text("hdri"), e.view = text("view");
    e.path = text("path");
    e.split = text("split");
    im.integer("spp", e.spp);
    im.integer("seed", e.seed);
    im.number("render_seconds", e.render_seconds);
    im.finish();
    return e;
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
    j["format"] = kManifestFormat;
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
    for (const auto& im : d.images) j["images"].push_back(image_to_json(im));
    return j;
}

json preset_to_json(const DatasetPreset& p) {
    return {{"name", p.name},
            {"train_assets", p.train_assets},
            {"test_assets", p.test_assets},
            {"jade_assets", p.jade_assets},
            {"train_hdris", p.train_hdris},
            {"test_hdris", p.test_hdris},
            {"train_views", p.train_views},
            {"val_views", p.val_views},
            {"test_views", p.test_views},
            {"width", p.width},
            {"height", p.height},
            {"train_spp", p.train_spp},
            {"test_spp", p.test_spp},
            {"hdri_width", p.hdri_width},
            {"texture_size", p.texture_size},
            {"head_triangles", p.head_triangles},
            {"head_cell_mm", p.head_cell_mm},
            {"vary_density", p.vary_density},
            {"rotate_hdris", p.rotate_hdris},
            {"seed", p.seed}};
}

DatasetPreset preset_from_json(const json& j, const std::string& where) {
    JsonObject r(j, where, "a JSON object (a dataset preset)");
    DatasetPreset p;
    r.string("name", p.name, kRequired);
    r.integer("train_assets", p.train_assets, kRequired);
    r.integer("test_assets", p.test_assets, kRequired);
    r.integer("jade_assets", p.jade_assets, kRequired);
    r.integer("train_hdris", p.train_hdris, kRequired);
    r.integer("test_hdris", p.test_hdris, kRequired);
    r.integer("train_views", p.train_views, kRequired);
    r.integer("val_views", p.val_views, kRequired);
    r.integer("test_views", p.test_views, kRequired);
    r.integer("width", p.width, kRequired);
    r.integer("height", p.height, kRequired);
    r.integer("train_spp", p.train_spp, kRequired);
    r.integer("test_spp", p.test_spp, kRequired);
    r.integer("hdri_width", p.hdri_width, kRequired);
    r.integer("texture_size", p.texture_size, kRequired);
    r.integer("head_triangles", p.head_triangles, kRequired);
    r.number("head_cell_mm", p.head_cell_mm, kRequired);
    r.boolean("vary_density", p.vary_density, kRequired);
    r.boolean("rotate_hdris", p.rotate_hdris, kRequired);
    r.integer("seed", p.seed, kRequired);
    r.finish();
    return p;
}

Shard parse_shard(const std::string& text, const std::string& flag) {
    auto bad = [&]() -> Shard {
        fail(flag,
             "expected K/N, shard K of N with 0 <= K < N (e.g. 0/4 .. 3/4; under mpirun the "
             "rank is the shard), got '{}'",
             text);
    };
    const size_t slash = text.find('/');
    if (slash == std::string::npos || slash == 0 || slash + 1 == text.size()) return bad();
    auto number = [&](const std::string& s, int& out) {
        if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos)
            return false;
        out = std::stoi(s);
        return true;
    };
    Shard s;
    if (!number(text.substr(0, slash), s.index) || !number(text.substr(slash + 1), s.count) ||
        s.count < 1 || s.index >= s.count)
        return bad();
    return s;
}

std::vector<int> shard_assignment(const std::vector<int64_t>& costs, int count) {
    LSF_CHECK_GE(count, 1);
    // Item i goes to the shard whose share [k C / N, (k + 1) C / N) of the total cost C holds
    // the middle of its own span [S_i, S_i + c_i) (S_i: the cost before it): runs in order,
    // each within one item's cost of C / N. In 128 bits: S x N overflows 64 at scale.
    using u128 = unsigned __int128;
    u128 total = 0;
    for (int64_t c : costs) total += u128(std::max<int64_t>(1, c));
    std::vector<int> shard(costs.size(), 0);
    u128 before = 0;
    for (size_t i = 0; i < costs.size(); ++i) {
        const u128 c = u128(std::max<int64_t>(1, costs[i]));
        shard[i] =
            int(std::min<u128>(u128(count - 1), (2 * before + c) * u128(count) / (2 * total)));
        before += c;
    }
    return shard;
}

namespace {

// One image to render, in manifest order.
struct Job {
    int asset, hdri, view;
    std::string split;
    int spp;
    uint64_t seed;
};

// Everything known about a dataset before a pixel is rendered: its entries, views and images
// in manifest order, each image's seed, and which shard renders it and writes each shared
// file. A pure function of the preset and the shard count.
struct Plan {
    DatasetPreset preset;
    Dataset d;  // root, preset, renderer, assets, hdris, views; no images or G-buffers yet
    std::vector<float> tones;
    std::vector<Job> jobs;
    std::vector<int> shard_of;                          // per job
    std::vector<int> asset_owner, hdri_owner;           // the shard that writes the file
    std::map<std::pair<int, int>, size_t> gbuffer_job;  // (asset, view) -> its first job
    std::vector<std::pair<int, int>> gbuffer_order;     // (asset, view) by first job

    const DatasetAssetEntry& asset(const Job& j) const { return d.assets[size_t(j.asset)]; }
    const DatasetHdriEntry& hdri(const Job& j) const { return d.hdris[size_t(j.hdri)]; }
    const DatasetView& view(const Job& j) const { return d.views[size_t(j.view)]; }
    std::string stem(const Job& j) const {
        return asset(j).id + "_" + hdri(j).id + "_" + view(j).id;
    }
    fs::path beauty_path(const Job& j) const { return fs::path("beauty") / (stem(j) + ".exr"); }
    fs::path scene_path(const Job& j) const { return fs::path("scenes") / (stem(j) + ".json"); }
    DatasetGBuffer gbuffer(int a, int v) const {
        const std::string& aid = d.assets[size_t(a)].id;
        const std::string& vid = d.views[size_t(v)].id;
        return {aid, vid, fs::path("gbuffer") / (aid + "_" + vid + ".exr")};
    }
    // The job's manifest entry; spp and render_seconds are filled in by the render.
    DatasetImage image(const Job& j) const {
        DatasetImage im;
        im.asset = asset(j).id, im.hdri = hdri(j).id, im.view = view(j).id, im.split = j.split;
        im.spp = j.spp;
        im.seed = j.seed;
        im.path = beauty_path(j);
        return im;
    }
    // Every file the job's image consists of.
    std::vector<fs::path> image_files(const Job& j) const {
        fs::path png = beauty_path(j);
        png.replace_extension(".png");
        return {beauty_path(j), png, scene_path(j)};
    }
};

HeadOptions head_options(const DatasetPreset& p, int i, uint64_t seed, float tone) {
    HeadOptions ho;
    ho.seed = seed;
    ho.texture_size = p.texture_size;
    static constexpr double kDensity[3] = {0.25, 1.0, 2.0};
    ho.target_triangles =
        p.vary_density ? int64_t(double(p.head_triangles) * kDensity[i % 3]) : p.head_triangles;
    ho.cell_mm = p.head_cell_mm;
    ho.monk_level = tone;
    return ho;
}

Plan make_plan(const DatasetPreset& p, const fs::path& root, int shards) {
    Plan plan;
    plan.preset = p;
    Dataset& d = plan.d;
    d.root = root;
    d.preset = p.name;

    // Assets: procedural heads (train first, then held out), then jade objects (train).
    const int heads = p.train_assets + p.test_assets;
    plan.tones = head_tones(p.train_assets, p.test_assets);
    for (int i = 0; i < heads + p.jade_assets; ++i) {
        DatasetAssetEntry e;
        e.seed = mix_seed(p.seed, 100 + uint64_t(i));
        if (i < heads) {
            e.kind = "head";
            e.monk = plan.tones[size_t(i)];
            e.split = i < p.train_assets ? "train" : "test";
        } else {
            e.kind = "jade";
            e.split = "train";
        }
        e.id = fmt::format("{}{}", e.kind, i);
        e.path = fs::path("assets") / (e.id + ".glb");
        d.assets.push_back(e);
    }

    // HDRIs, kinds cycled so train and test both see studio, sky and random lighting.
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

    // The images, each with its own seed (never a running RNG), so any shard renders any image.
    std::vector<int64_t> costs;
    for (int a = 0; a < int(d.assets.size()); ++a)
        for (int h = 0; h < int(d.hdris.size()); ++h)
            for (int v = 0; v < int(d.views.size()); ++v) {
                const std::string s =
                    split_of_image(d.assets[a].split, d.hdris[h].split, d.views[v].split);
                if (s.empty()) continue;
                const int spp = s == "train" ? p.train_spp : p.test_spp;
                const uint64_t seed =
                    mix_seed(mix_seed(p.seed, uint64_t(a)), mix_seed(uint64_t(h), uint64_t(v)));
                plan.jobs.push_back({a, h, v, s, spp, seed});
                costs.push_back(int64_t(p.width) * p.height * spp);
            }
    plan.shard_of = shard_assignment(costs, shards);
    plan.asset_owner.assign(d.assets.size(), -1);
    plan.hdri_owner.assign(d.hdris.size(), -1);
    for (size_t j = 0; j < plan.jobs.size(); ++j) {
        const Job& job = plan.jobs[j];
        const int k = plan.shard_of[j];
        if (plan.asset_owner[size_t(job.asset)] < 0) plan.asset_owner[size_t(job.asset)] = k;
        if (plan.hdri_owner[size_t(job.hdri)] < 0) plan.hdri_owner[size_t(job.hdri)] = k;
        if (plan.gbuffer_job.emplace(std::make_pair(job.asset, job.view), j).second)
            plan.gbuffer_order.emplace_back(job.asset, job.view);
    }
    // An asset or HDRI no image uses is still part of the dataset: shard 0 writes it.
    for (int& k : plan.asset_owner) k = std::max(k, 0);
    for (int& k : plan.hdri_owner) k = std::max(k, 0);
    return plan;
}

Asset make_asset(const Plan& plan, int i) {
    const DatasetAssetEntry& e = plan.d.assets[size_t(i)];
    if (e.kind == "head")
        return make_procedural_head(head_options(plan.preset, i, e.seed, plan.tones[size_t(i)]))
            .asset;
    JadeOptions jo;
    jo.seed = e.seed;
    jo.texture_size = plan.preset.texture_size;
    return make_procedural_jade(jo).asset;
}

// The dataset of the finished images (`done`: job index -> entry, every job present).
Dataset assemble(const Plan& plan, const std::map<size_t, DatasetImage>& done) {
    Dataset d = plan.d;
    for (const auto& [a, v] : plan.gbuffer_order) d.gbuffers.push_back(plan.gbuffer(a, v));
    for (size_t j = 0; j < plan.jobs.size(); ++j) {
        const DatasetImage& im = done.at(j);
        d.total_render_seconds += im.render_seconds;
        d.images.push_back(im);
    }
    return d;
}

std::vector<uint8_t> aov_mask(const Image& aovs) {
    const int c = aovs.channel_index("mask.Y");
    LSF_CHECK_GE(c, 0);
    std::vector<uint8_t> mask(size_t(aovs.pixel_count()));
    for (size_t i = 0; i < mask.size(); ++i)
        mask[i] = aovs.pixels[i * size_t(aovs.channels) + size_t(c)] >= 0.5f;
    return mask;
}

// Renders the jobs of `shard` that `done` does not hold, writes every file the shard owns,
// and adds each image to `done` (then calls after_image with it) once its files are written.
// The owned assets and HDRIs are written before the first image, so a shard that recorded one
// has them (atomic writes) and makes only those its remaining images need.
void render_shard(const Plan& plan, const fs::path& root, const Shard& shard,
                  std::map<size_t, DatasetImage>& done, bool show_progress,
                  const std::function<void(const DatasetImage&)>& after_image) {
    const DatasetPreset& p = plan.preset;
    std::vector<size_t> todo;
    for (size_t j = 0; j < plan.jobs.size(); ++j)
        if (plan.shard_of[j] == shard.index && !done.count(j)) todo.push_back(j);
    // The files to write, then everything to make (those and what the images need).
    auto to_write = [&](const std::vector<int>& owner, auto& entries) {
        std::vector<uint8_t> w(owner.size());
        for (size_t i = 0; i < w.size(); ++i)
            w[i] = owner[i] == shard.index && (done.empty() || !fs::exists(root / entries[i].path));
        return w;
    };
    const std::vector<uint8_t> write_asset = to_write(plan.asset_owner, plan.d.assets);
    const std::vector<uint8_t> write_hdri = to_write(plan.hdri_owner, plan.d.hdris);
    std::vector<uint8_t> need_asset = write_asset, need_hdri = write_hdri;
    for (size_t j : todo) {
        need_asset[size_t(plan.jobs[j].asset)] = 1;
        need_hdri[size_t(plan.jobs[j].hdri)] = 1;
    }

    std::vector<std::optional<Asset>> assets(plan.d.assets.size());
    for (size_t i = 0; i < assets.size(); ++i) {
        if (!need_asset[i]) continue;
        const DatasetAssetEntry& e = plan.d.assets[i];
        assets[i] = make_asset(plan, int(i));
        if (write_asset[i]) write_gltf(root / e.path, *assets[i]);
        spdlog::info("dataset: asset {} ({} triangles, {})", e.id, assets[i]->mesh.triangle_count(),
                     e.split);
    }
    std::vector<std::optional<EnvMap>> envs(plan.d.hdris.size());
    for (size_t i = 0; i < envs.size(); ++i) {
        if (!need_hdri[i]) continue;
        const DatasetHdriEntry& e = plan.d.hdris[i];
        HdriOptions ho;
        ho.kind = parse_hdri_kind(e.kind);
        ho.seed = e.seed;
        ho.width = p.hdri_width;
        Image img = make_procedural_hdri(ho).image;
        if (write_hdri[i]) write_exr(root / e.path, img);
        envs[i].emplace(std::move(img), e.rotation_deg, 1.0f);
    }

    int64_t total_pixels = 0;
    for (size_t j : todo) total_pixels += int64_t(p.width) * p.height * plan.jobs[j].spp;
    const std::string label =
        shard.count == 1
            ? fmt::format("dataset {} ({} images)", p.name, todo.size())
            : fmt::format("dataset {} shard {} ({} images)", p.name, shard.str(), todo.size());
    Progress progress(label, total_pixels);
    if (!show_progress) progress.finish();

    // The preview's exposure needs the (asset, view) mask: from the G-buffer this shard writes,
    // or traced again (one ray per pixel) where another shard writes it.
    std::map<std::pair<int, int>, std::vector<uint8_t>> masks;
    for (size_t j : todo) {
        const Job& job = plan.jobs[j];
        const auto av = std::make_pair(job.asset, job.view);
        const bool writes_gbuffer = plan.gbuffer_job.at(av) == j;
        RenderSettings rs;
        rs.spp = job.spp;
        rs.seed = job.seed;
        rs.aovs = writes_gbuffer || !masks.count(av);
        rs.progress = false;
        const PathTraceResult r = render_reference(
            *assets[size_t(job.asset)], *envs[size_t(job.hdri)], plan.view(job).camera, rs);
        if (rs.aovs) masks[av] = aov_mask(r.aovs);
        if (writes_gbuffer) write_exr(root / plan.gbuffer(job.asset, job.view).path, r.aovs);
        DatasetImage im = plan.image(job);
        im.spp = r.spp_done;
        im.render_seconds = r.seconds;
        write_beauty(root / im.path, r.beauty, masks.at(av));
        // The image as a scene file, so any renderer (render-reference, render, the baselines)
        // can render exactly this (asset, HDRI, view) and be compared with the beauty.
        SceneDesc scene;
        scene.asset.path = fs::path("..") / plan.asset(job).path;
        scene.hdri.path = fs::path("..") / plan.hdri(job).path;
        scene.hdri.rotation_deg = plan.hdri(job).rotation_deg;
        scene.camera = plan.view(job).camera;
        atomic_write_text(root / plan.scene_path(job), scene_to_json(scene).dump(2));
        done[j] = im;
        if (after_image) after_image(im);
        progress.add(int64_t(p.width) * p.height * job.spp);
    }
    progress.finish();
}

// A folder ready for images: no stale manifest may describe it while it is half written.
void prepare_folder(const fs::path& root, const DatasetOptions& options) {
    if (fs::exists(root / kManifest) && !options.overwrite)
        fail(root.string(), "already holds a dataset (manifest.json); choose another folder");
    for (const char* sub : {"assets", "hdris", "gbuffer", "beauty", "scenes"})
        fs::create_directories(root / sub);
    fs::remove(root / kManifest);
}

// A shard's record, in JSON Lines: a header {"format", "version", "shard", "count", "preset"},
// then a line per finished image (its manifest entry), and {"complete": true} once the shard
// has finished. Lines are appended (append_text), so a shard with thousands of images writes
// each once, and a kill can cut only the last line, which the reader drops.
fs::path shard_record_path(const fs::path& root, const Shard& s) {
    return root / kShardDir / fmt::format("{}-of-{}.jsonl", s.index, s.count);
}

struct ShardRecord {
    fs::path path;
    Shard shard;
    json preset;
    bool complete = false;
    std::vector<DatasetImage> images;
};

ShardRecord read_shard_record(const fs::path& path) {
    const std::string text = read_file_text(path);
    ShardRecord rec;
    rec.path = path;
    std::istringstream in(text);
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
        const std::string where = fmt::format("{}:{}:", path.string(), n);
        check_json_text(line, where);
        const json j = json::parse(line, nullptr, false);
        if (j.is_discarded()) {
            if (in.eof() && !text.ends_with('\n')) break;  // the last line, cut short by a kill
            fail(where, "invalid JSON");
        }
        if (n == 1) {
            JsonObject r(j, where, "a JSON object (a dataset shard record's header)");
            read_format(r, kShardFormat, kShardFormatVersion);
            r.integer("shard", rec.shard.index, kRequired);
            r.integer("count", rec.shard.count, kRequired);
            if (rec.shard.count < 1 || rec.shard.index < 0 || rec.shard.index >= rec.shard.count)
                fail(r.field("shard"), "expected 0 <= shard < count, got {}", rec.shard.str());
            rec.preset = r.require("preset");
            preset_from_json(rec.preset, r.field("preset"));  // validates it
            r.finish();
        } else if (j.is_object() && j.contains("complete")) {
            JsonObject r(j, where);
            r.boolean("complete", rec.complete, kRequired);
            r.finish();
        } else {
            JsonObject im(j, where, "a JSON object (an image of the shard)");
            rec.images.push_back(image_from_json(im));
        }
    }
    if (rec.preset.is_null()) fail(path.string(), "empty shard record (no header line)");
    return rec;
}

// Starts the shard's record afresh with the images it already has, so that lines cut short
// by a kill never stand before new ones.
void start_shard_record(const fs::path& root, const Shard& shard, const json& preset,
                        const std::map<size_t, DatasetImage>& done) {
    std::string text = json{{"format", kShardFormat},
                            {"version", kShardFormatVersion},
                            {"shard", shard.index},
                            {"count", shard.count},
                            {"preset", preset}}
                           .dump() +
                       "\n";
    for (const auto& [j, im] : done) text += image_to_json(im).dump() + "\n";
    atomic_write_text(shard_record_path(root, shard), text);
}

// The folder's shard records by name ("K-of-N.jsonl" -> K, N), in name order.
std::vector<std::pair<fs::path, Shard>> shard_record_files(const fs::path& root) {
    std::vector<std::pair<fs::path, Shard>> out;
    const fs::path dir = root / kShardDir;
    if (!fs::is_directory(dir)) return out;
    for (const auto& e : fs::directory_iterator(dir)) {
        Shard s;
        // The name written back must be the file's: no temporary siblings, no "01-of-2".
        if (std::sscanf(e.path().filename().c_str(), "%d-of-%d", &s.index, &s.count) == 2 &&
            e.path().filename() == shard_record_path(root, s).filename())
            out.emplace_back(e.path(), s);
    }
    std::sort(out.begin(), out.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    return out;
}

std::vector<ShardRecord> read_shard_records(const fs::path& root) {
    std::vector<ShardRecord> out;
    for (const auto& [path, shard] : shard_record_files(root))
        out.push_back(read_shard_record(path));
    return out;
}

// The job index of each recorded image whose files are all present (the others are redone).
std::map<size_t, DatasetImage> recorded_images(const Plan& plan, const ShardRecord& rec) {
    std::map<std::string, size_t> index;
    for (size_t j = 0; j < plan.jobs.size(); ++j) index[plan.stem(plan.jobs[j])] = j;
    std::map<size_t, DatasetImage> done;
    for (const DatasetImage& im : rec.images) {
        const auto it = index.find(im.asset + "_" + im.hdri + "_" + im.view);
        if (it == index.end() || plan.shard_of[it->second] != rec.shard.index) continue;
        bool present = true;
        for (const fs::path& f : plan.image_files(plan.jobs[it->second]))
            present = present && fs::exists(plan.d.root / f);
        if (present) done[it->second] = im;
    }
    return done;
}

// The command that renders `shard` of `p` again: the preset and the options that differ.
std::string shard_command(const DatasetPreset& p, const fs::path& root, const Shard& shard) {
    std::string cmd = fmt::format("lsf datagen dataset --preset {}", p.name);
    try {
        const DatasetPreset base = dataset_preset(p.name);
        if (p.seed != base.seed) cmd += fmt::format(" --seed {}", p.seed);
        if (p.width != base.width) cmd += fmt::format(" --size {}", p.width);
        if (p.train_spp != base.train_spp) cmd += fmt::format(" --train-spp {}", p.train_spp);
        if (p.test_spp != base.test_spp) cmd += fmt::format(" --test-spp {}", p.test_spp);
        if (p.train_hdris != base.train_hdris)
            cmd += fmt::format(" --train-hdris {}", p.train_hdris);
        if (p.test_hdris != base.test_hdris) cmd += fmt::format(" --test-hdris {}", p.test_hdris);
    } catch (const Error&) {
        // A preset of the library's callers, not of the CLI: the name alone.
    }
    return cmd + fmt::format(" --out {} --shard {}", root.string(), shard.str());
}

}  // namespace

Dataset generate_dataset(const DatasetPreset& p, const fs::path& root,
                         const DatasetOptions& options) {
    prepare_folder(root, options);
    const auto t_start = std::chrono::steady_clock::now();
    const Plan plan = make_plan(p, root, 1);
    std::map<size_t, DatasetImage> done;
    render_shard(plan, root, Shard{}, done, options.progress, {});
    const Dataset d = assemble(plan, done);
    atomic_write_text(root / kManifest, dataset_to_json(d).dump(2));
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    spdlog::info("dataset {}: {} images in {:.1f} s ({:.1f} s rendering) -> {}", p.name,
                 d.images.size(), wall, d.total_render_seconds, root.string());
    return d;
}

ShardReport generate_dataset_shard(const DatasetPreset& p, const fs::path& root,
                                   const DatasetOptions& options) {
    const Shard shard = options.shard;
    if (shard.count < 1 || shard.index < 0 || shard.index >= shard.count)
        fail("--shard", "expected 0 <= K < N, got {}", shard.str());
    prepare_folder(root, options);
    fs::create_directories(root / kShardDir);
    const auto t_start = std::chrono::steady_clock::now();
    const Plan plan = make_plan(p, root, shard.count);
    const json preset = preset_to_json(p);

    // Records of another dataset, or of another shard count, would make the merge mix two plans.
    // A sibling's record is not opened: a thousand shards starting at once would each read all
    // the others'; the merge checks that they agree.
    std::map<size_t, DatasetImage> done;
    for (const auto& [path, named] : shard_record_files(root)) {
        if (named.count == shard.count && named.index != shard.index) continue;
        const ShardRecord rec = read_shard_record(path);
        const bool same_plan = rec.preset == preset && rec.shard.count == shard.count;
        if (options.overwrite) {
            if (!same_plan || rec.shard.index == shard.index) fs::remove(rec.path);
            continue;
        }
        if (!same_plan)
            fail(rec.path.string(),
                 "holds shard {} of another dataset ({}preset {}, seed {}) than shard {} "
                 "(preset {}, seed {}); use --overwrite to discard it, or another --out folder",
                 rec.shard.str(), rec.shard.count != shard.count ? "another shard count, " : "",
                 rec.preset.value("name", "?"), rec.preset.value("seed", uint64_t(0)), shard.str(),
                 p.name, p.seed);
        done = recorded_images(plan, rec);
    }
    int images = 0;
    for (int k : plan.shard_of) images += k == shard.index;
    if (!done.empty())
        spdlog::info("dataset shard {}: resuming, {} of its {} images already rendered",
                     shard.str(), done.size(), images);
    const size_t before = done.size();
    start_shard_record(root, shard, preset, done);
    const fs::path record = shard_record_path(root, shard);
    render_shard(plan, root, shard, done, options.progress, [&](const DatasetImage& im) {
        append_text(record, image_to_json(im).dump() + "\n");
    });
    append_text(record, json{{"complete", true}}.dump() + "\n");

    ShardReport report;
    report.shard = shard;
    report.images = images;
    report.rendered = int(done.size() - before);
    report.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    spdlog::info("dataset {} shard {}: {} images ({} rendered now) in {:.1f} s -> {}", p.name,
                 shard.str(), report.images, report.rendered, report.seconds, root.string());
    return report;
}

Dataset merge_dataset(const fs::path& root) {
    const std::vector<ShardRecord> records = read_shard_records(root);
    if (records.empty()) {
        if (fs::exists(root / kManifest)) {
            spdlog::info("{}: already merged (manifest.json, no shard records)", root.string());
            return load_dataset(root);
        }
        if (!fs::exists(root)) fail(root.string(), "dataset folder not found");
        fail((root / kShardDir).string(),
             "no shard records: render the shards first (lsf datagen dataset ... --shard K/N)");
    }
    for (const ShardRecord& rec : records)
        if (rec.preset != records[0].preset || rec.shard.count != records[0].shard.count)
            fail(root.string(),
                 "the shard records are of different datasets: {} ({} shards of preset {}) and "
                 "{} ({} shards of preset {}); remove the stale ones",
                 records[0].path.string(), records[0].shard.count,
                 records[0].preset.value("name", "?"), rec.path.string(), rec.shard.count,
                 rec.preset.value("name", "?"));
    const DatasetPreset p =
        preset_from_json(records[0].preset, records[0].path.string() + ":preset");
    const int n = records[0].shard.count;
    const Plan plan = make_plan(p, root, n);

    std::map<size_t, DatasetImage> done;
    std::vector<const ShardRecord*> by_shard(size_t(n), nullptr);
    for (const ShardRecord& rec : records) by_shard[size_t(rec.shard.index)] = &rec;
    std::vector<std::string> problems;
    for (int k = 0; k < n; ++k) {
        const Shard shard{k, n};
        std::vector<size_t> mine;
        for (size_t j = 0; j < plan.jobs.size(); ++j)
            if (plan.shard_of[j] == k) mine.push_back(j);
        const std::map<size_t, DatasetImage> have =
            by_shard[size_t(k)] ? recorded_images(plan, *by_shard[size_t(k)])
                                : std::map<size_t, DatasetImage>();
        std::vector<std::string> missing;
        for (size_t j : mine)
            if (!have.count(j)) missing.push_back(plan.beauty_path(plan.jobs[j]).string());
        // The shared files this shard writes before its first image.
        for (size_t i = 0; i < plan.d.assets.size(); ++i)
            if (plan.asset_owner[i] == k && !fs::exists(root / plan.d.assets[i].path))
                missing.push_back(plan.d.assets[i].path.string());
        for (size_t i = 0; i < plan.d.hdris.size(); ++i)
            if (plan.hdri_owner[i] == k && !fs::exists(root / plan.d.hdris[i].path))
                missing.push_back(plan.d.hdris[i].path.string());
        for (const auto& [av, j] : plan.gbuffer_job)
            if (plan.shard_of[j] == k && have.count(j) &&
                !fs::exists(root / plan.gbuffer(av.first, av.second).path))
                missing.push_back(plan.gbuffer(av.first, av.second).path.string());
        if (!by_shard[size_t(k)] && !mine.empty()) {
            problems.push_back(fmt::format("shard {}: not run ({} missing; its {} images: {})",
                                           shard.str(), shard_record_path(root, shard).string(),
                                           mine.size(), shard_command(p, root, shard)));
        } else if (!missing.empty()) {
            std::string first;
            for (size_t i = 0; i < std::min<size_t>(3, missing.size()); ++i)
                first += (i ? ", " : "") + missing[i];
            problems.push_back(fmt::format(
                "shard {}: {} of its files missing ({}{}): {}", shard.str(), missing.size(), first,
                missing.size() > 3 ? ", ..." : "", shard_command(p, root, shard)));
        }
        done.insert(have.begin(), have.end());
    }
    if (!problems.empty()) {
        std::string msg;
        for (const std::string& s : problems) msg += "\n  " + s;
        fail(root.string(),
             "cannot merge, {} of {} shards unfinished (re-run each with the "
             "command given):{}",
             problems.size(), n, msg);
    }
    const Dataset d = assemble(plan, done);
    atomic_write_text(root / kManifest, dataset_to_json(d).dump(2));
    fs::remove_all(root / kShardDir);
    spdlog::info("dataset {}: merged {} shards, {} images ({:.1f} s rendering) -> {}", p.name, n,
                 d.images.size(), d.total_render_seconds, root.string());
    return d;
}

Dataset load_dataset(const fs::path& root) {
    const fs::path mpath = root / kManifest;
    const std::string where = mpath.string();
    if (!fs::exists(mpath)) {
        if (!fs::exists(root)) fail(root.string(), "dataset folder not found");
        if (fs::is_directory(root / kShardDir))
            fail(where,
                 "not found: a sharded dataset not merged yet (`lsf datagen merge {}` "
                 "once every shard has finished)",
                 root.string());
        fail(where, "not found: not a dataset folder, or its generation did not finish");
    }
    const json j = read_json_file(mpath);
    JsonObject r(j, where + ":", "a JSON object (the dataset manifest)");
    read_format(r, kManifestFormat, kDatasetFormatVersion);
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
        const DatasetImage e = image_from_json(im);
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
