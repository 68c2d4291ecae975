#include "bench/generalization.h"

#include "core/asset.h"
#include "core/camera.h"
#include "core/envmap.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/image.h"
#include "core/log.h"
#include "core/metrics.h"
#include "core/scene.h"
#include "datasets-synthetic/path_tracer.h"
#include "datasets-synthetic/procedural_hdri.h"
#include "datasets-synthetic/procedural_head.h"
#include "datasets-synthetic/procedural_jade.h"
#include "datasets-synthetic/sampler.h"
#include "datasets-synthetic/skin_tones.h"
#include "lsf/shader.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>

namespace lsf::bench {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

struct HeldOutAsset {
    std::string id, bin, label;  // bin: "MST 1-3" .. / "jade" / "external"
    std::shared_ptr<const Asset> asset;
    Vec3f centre = Vec3f(0.0f, 0.01f, 0.0f);  // the orbit's
    float distance = 0.62f;
};

struct HeldOutHdri {
    std::string kind;
    EnvMap env;
};

struct Case {
    int asset = 0, hdri = 0;
    float yaw = 0, pitch = 0;
};

// The levels of the three skin bins' heads and their mesh budgets.
constexpr float kHeadTones[3] = {2.0f, 5.0f, 8.5f};
constexpr int64_t kHeadTriangles[3] = {15000, 30000, 60000};
const char* const kKinds[5] = {"studio", "sky", "interior", "overcast", "random"};

std::shared_ptr<const Asset> external_asset(const fs::path& path) {
    Asset a = load_asset(path);
    // A head's size and place: the largest extent 25 cm, centred where the procedural heads are.
    const Eigen::AlignedBox3f b = a.bounds();
    const float scale = 0.25f / std::max(1e-9f, b.sizes().maxCoeff());
    const Vec3f c = b.center();
    for (Vec3f& p : a.mesh.positions) p = (p - c) * scale + Vec3f(0.0f, 0.01f, 0.0f);
    a.material = Material{};
    a.material.type = "skin";
    a.material.albedo = data::monk_albedo(5.0f);
    a.albedo_map.reset();
    a.metallic_roughness_map.reset();
    return std::make_shared<const Asset>(std::move(a));
}

std::vector<HeldOutAsset> held_out_assets(const GeneralizationOptions& o) {
    std::vector<HeldOutAsset> out;
    for (int i = 0; i < 3; ++i) {
        data::HeadOptions ho;
        const int shape = o.same_head_shape ? 0 : i;
        ho.seed = data::mix64(o.seed ^ uint64_t(100 + shape));
        ho.texture_size = o.head_texture;
        ho.cell_mm = 2.0f;
        ho.target_triangles = kHeadTriangles[shape];
        ho.monk_level = kHeadTones[i];
        out.push_back({fmt::format("head_mst{:g}", kHeadTones[i]), data::monk_bin(kHeadTones[i]),
                       fmt::format("procedural head, MST {:g}, {}K triangles", kHeadTones[i],
                                   kHeadTriangles[shape] / 1000),
                       std::make_shared<const Asset>(data::make_procedural_head(ho).asset)});
    }
    data::JadeOptions jo;
    jo.seed = data::mix64(o.seed ^ 200u);
    jo.texture_size = o.head_texture;
    out.push_back({"jade", "jade", "procedural jade",
                   std::make_shared<const Asset>(data::make_procedural_jade(jo).asset)});
    out.push_back({"external", "external",
                   fmt::format("{} (MST 5 skin, 25 cm)", o.external_mesh.filename().string()),
                   external_asset(o.external_mesh)});
    // The heads are seen as the datasets see them (0.62 m away); the others framed alike: the
    // same distance per bounding radius as the first head (the jade is a small carving).
    const float head_radius = 0.5f * out[0].asset->bounds().diagonal().norm();
    for (size_t i = 3; i < out.size(); ++i) {
        const Eigen::AlignedBox3f b = out[i].asset->bounds();
        out[i].centre = b.center();
        out[i].distance = 0.62f * 0.5f * b.diagonal().norm() / head_radius;
    }
    return out;
}

std::vector<HeldOutHdri> held_out_hdris(const GeneralizationOptions& o) {
    std::vector<HeldOutHdri> out;
    for (int k = 0; k < 5; ++k) {
        data::HdriOptions ho;
        ho.kind = data::parse_hdri_kind(kKinds[k]);
        ho.seed = data::mix64(o.seed ^ uint64_t(300 + k));
        ho.width = 512;
        const float rotation = float(data::mix64(ho.seed ^ 7u) % 360);
        out.push_back({kKinds[k], EnvMap(data::make_procedural_hdri(ho).image, rotation, 1.0f)});
    }
    return out;
}

// One separable pass of the blur: along x (stride 1) or y (stride W).
std::vector<float> gaussian_pass(const std::vector<float>& v, int W, int H, bool along_y) {
    constexpr int R = 4;  // sigma 1.5 px
    float w[2 * R + 1];
    for (int k = -R; k <= R; ++k) w[k + R] = std::exp(-0.5f * float(k * k) / (1.5f * 1.5f));
    std::vector<float> out(v.size(), 0.0f);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            float s = 0;
            for (int k = -R; k <= R; ++k) {
                const int xx = along_y ? x : std::clamp(x + k, 0, W - 1);
                const int yy = along_y ? std::clamp(y + k, 0, H - 1) : y;
                s += w[k + R] * v[size_t(yy) * W + xx];
            }
            out[size_t(y) * W + x] = s;
        }
    return out;
}

}  // namespace

OutlierPixels outlier_pixels(const Image& test, const Image& ref,
                             const std::vector<uint8_t>& mask) {
    if (test.width != ref.width || test.height != ref.height || test.channels < 3 ||
        ref.channels < 3 || mask.size() != size_t(ref.width) * size_t(ref.height))
        fail("outlier_pixels",
             "test {} x {} x {}, reference {} x {} x {}, mask {}: expected one size", test.width,
             test.height, test.channels, ref.width, ref.height, ref.channels, mask.size());
    const int W = ref.width, H = ref.height;
    const size_t n = size_t(W) * H;
    auto lum = [](const Image& im, size_t i) {
        const float* p = &im.pixels[i * size_t(im.channels)];
        return luminance(Vec3f(p[0], p[1], p[2]));
    };
    std::vector<float> ref_lum(n, 0.0f), m(n, 0.0f);
    for (size_t i = 0; i < n; ++i)
        if (mask[i]) ref_lum[i] = lum(ref, i), m[i] = 1.0f;
    auto blur = [&](const std::vector<float>& v) {
        return gaussian_pass(gaussian_pass(v, W, H, false), W, H, true);
    };
    const std::vector<float> bl = blur(ref_lum), bm = blur(m);
    OutlierPixels out;
    if (std::find(mask.begin(), mask.end(), 1) == mask.end()) return out;
    // The metrics' exposure is 0.18 / the masked median luminance.
    const float floor = float(1e-3 * kMetricsMiddleGrey / metrics_exposure(ref, mask));
    for (int y = 2; y < H - 2; ++y)
        for (int x = 2; x < W - 2; ++x) {
            bool interior = true;
            for (int dy = -2; dy <= 2 && interior; ++dy)
                for (int dx = -2; dx <= 2 && interior; ++dx)
                    interior = mask[size_t(y + dy) * W + x + dx] != 0;
            if (!interior) continue;
            const size_t i = size_t(y) * W + x;
            const float b = bl[i] / std::max(1e-12f, bm[i]);
            if (b <= floor) continue;
            ++out.checked;
            const float t = lum(test, i);
            if (!(t >= 0.35f * b && t <= 3.0f * b)) ++out.outliers;
        }
    return out;
}

namespace {

struct Reference {
    Image beauty;
    std::vector<uint8_t> mask;
    double seconds = 0;
    bool cached = false;
};

// The path tracer's image of a case, from <dir> when its sidecar matches (spp, seed, size).
Reference reference(const fs::path& dir, const std::string& name, const Asset& asset,
                    const EnvMap& env, const Camera& camera, int spp, uint64_t seed) {
    const fs::path exr = dir / (name + ".exr"), aov = dir / (name + "_aovs.exr"),
                   side = dir / (name + ".json");
    const json key = {{"spp", spp},
                      {"seed", seed},
                      {"camera", camera_to_json(camera)},
                      {"triangles", asset.mesh.triangle_count()},
                      {"environment_energy", env.energy()}};
    Reference r;
    Image aovs;
    std::error_code ec;
    if (fs::exists(side, ec) && fs::exists(exr, ec) && fs::exists(aov, ec)) {
        const json j = json::parse(read_file_text(side), nullptr, false);
        if (j.is_object() && j.value("key", json()) == key) {
            r.beauty = load_image(exr);
            aovs = load_image_channels(aov);
            r.seconds = j.value("seconds", 0.0);
            r.cached = true;
        }
    }
    if (!r.cached) {
        data::RenderSettings rs;
        rs.spp = spp;
        rs.seed = seed;
        rs.aovs = true;
        rs.progress = false;
        data::PathTraceResult pt = data::render_reference(asset, env, camera, rs);
        write_exr(exr, pt.beauty);
        write_exr(aov, pt.aovs);
        atomic_write_text(side,
                          json{{"image", name}, {"key", key}, {"seconds", pt.seconds}}.dump(2));
        r.beauty = std::move(pt.beauty);
        aovs = std::move(pt.aovs);
        r.seconds = pt.seconds;
    }
    const int mc = aovs.channel_index("mask.Y");
    if (mc < 0) fail(aov.string(), "no mask.Y channel");
    r.mask.resize(size_t(aovs.pixel_count()));
    for (size_t i = 0; i < r.mask.size(); ++i)
        r.mask[i] = aovs.pixels[i * size_t(aovs.channels) + size_t(mc)] > 0.5f;
    return r;
}

json vec_json(const Vec3d& v) { return json::array({v[0], v[1], v[2]}); }

struct Bin {
    std::string name, group;
    std::vector<const json*> images;
};

json bin_json(const Bin& b) {
    double sum = 0, worst = 1e9;
    Vec3d st = Vec3d::Zero();
    int64_t outliers = 0, max_out = 0;
    for (const json* im : b.images) {
        const double p = (*im)["psnr_db"];
        sum += p;
        worst = std::min(worst, p);
        for (int c = 0; c < 3; ++c) st[c] += (*im)["mean_ratio"][c].get<double>();
        const int64_t o = (*im)["outliers"];
        outliers += o;
        max_out = std::max(max_out, o);
    }
    const double n = double(b.images.size());
    return {{"bin", b.name},
            {"group", b.group},
            {"images", b.images.size()},
            {"psnr_db", sum / n},
            {"worst_psnr_db", worst},
            {"mean_ratio", vec_json(st / n)},
            {"outliers", outliers},
            {"max_outliers_per_image", max_out}};
}

}  // namespace

GeneralizationResult run_generalization(const GeneralizationOptions& o) {
    if (o.sizes.empty()) fail("--sizes", "is empty; expected at least one image size");
    for (int s : o.sizes)
        if (s < 8 || s > 4096) fail("--sizes", "{} is out of range (8..4096)", s);
    if (o.spp < 1) fail("--spp", "is {}; expected at least 1", o.spp);
    if (o.out.empty()) fail("--out", "is empty; expected a folder");
    if (!fs::exists(o.external_mesh))
        fail(o.external_mesh.string(),
             "not found: the held-out mesh from outside the generator (Debian package "
             "assimp-testmodels, which scripts/setup.sh installs; or give --external-mesh)");
    fs::create_directories(o.out / "references");
    fs::create_directories(o.out / "renders");
    fs::create_directories(o.out / "scenes");

    const Shader shader = o.model.empty() ? Shader::general() : Shader::load(o.model);
    spdlog::info("generalization: model {} (checksum {:016x})",
                 o.model.empty() ? std::string("built-in general") : o.model.string(),
                 shader.checksum());
    const std::vector<HeldOutAsset> assets = held_out_assets(o);
    const std::vector<HeldOutHdri> hdris = held_out_hdris(o);
    // Every case as a scene file beside its asset and HDRI, so that any image of the report can
    // be rendered again, by any renderer, with other settings or materials (`lsf render
    // --scene`, `lsf render-reference --scene`), and its error taken apart.
    for (const auto& a : assets) write_gltf(o.out / "scenes" / (a.id + ".glb"), *a.asset);
    for (const auto& h : hdris) write_exr(o.out / "scenes" / (h.kind + ".exr"), h.env.image());
    std::vector<PreparedAsset> pa;
    for (const auto& a : assets) pa.push_back(shader.prepare(a.asset));
    std::vector<PreparedEnvironment> pe;
    for (const auto& h : hdris) pe.push_back(shader.prepare(h.env));

    // Every asset under every HDRI, each from its own seeded view (front half of the orbit).
    std::vector<Case> cases;
    for (int a = 0; a < int(assets.size()); ++a)
        for (int h = 0; h < int(hdris.size()); ++h) {
            const uint64_t s = data::mix64(o.seed ^ uint64_t(1000 + 16 * a + h));
            cases.push_back({a, h, -70.0f + 140.0f * float(s % 1000) / 999.0f,
                             -10.0f + 30.0f * float((s >> 20) % 1000) / 999.0f});
        }
    // The larger sizes and the sheet: the diagonal (asset i under HDRI kind i), dark skin first.
    const int order[5] = {2, 0, 3, 4, 1};
    auto diagonal = [&](int n) {
        std::vector<int> idx;
        for (int k = 0; k < std::min(n, 5); ++k) idx.push_back(order[k] * 5 + order[k]);
        return idx;
    };
    struct Job {
        int c, size, spp;
        bool sheet;
    };
    std::vector<Job> jobs;
    for (int c = 0; c < int(cases.size()); ++c) jobs.push_back({c, o.sizes[0], o.spp, false});
    for (size_t s = 1; s < o.sizes.size(); ++s)
        for (int c : diagonal(o.large_images)) jobs.push_back({c, o.sizes[s], o.spp, false});
    if (o.sheet_size > 0)
        for (int c : diagonal(o.sheet_images)) jobs.push_back({c, o.sheet_size, o.sheet_spp, true});
    int64_t total = 0;
    for (const Job& j : jobs) total += int64_t(j.size) * j.size * j.spp;
    Progress progress(fmt::format("generalization ({} images)", jobs.size()), total);
    if (!o.progress) progress.finish();

    json images = json::array();
    Image sheet;
    int sheet_row = 0;
    const int sheet_rows =
        int(std::count_if(jobs.begin(), jobs.end(), [](const Job& j) { return j.sheet; }));
    for (const Job& j : jobs) {
        const Case& c = cases[size_t(j.c)];
        const HeldOutAsset& a = assets[size_t(c.asset)];
        const Camera cam =
            orbit_camera(a.centre, a.distance, c.yaw, c.pitch, 30.0f, j.size, j.size);
        const std::string name = fmt::format("{}_{}_{}", a.id, hdris[size_t(c.hdri)].kind, j.size);
        const uint64_t seed = data::mix64(o.seed ^ uint64_t(5000 + j.c));
        const Reference ref = reference(o.out / "references", name, *a.asset,
                                        hdris[size_t(c.hdri)].env, cam, j.spp, seed);
        const auto t0 = std::chrono::steady_clock::now();
        RenderOptions ro;
        ro.background = &hdris[size_t(c.hdri)].env;  // as the reference shows it (metrics: masked)
        const RenderResult rr = shader.render(pa[size_t(c.asset)], pe[size_t(c.hdri)], cam, ro);
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        const ImageMetrics m = compare_images(rr.image, ref.beauty, ref.mask);
        const OutlierPixels pc = outlier_pixels(rr.image, ref.beauty, ref.mask);
        {
            SceneDesc scene;
            scene.asset.path = a.id + ".glb";
            scene.hdri.path = hdris[size_t(c.hdri)].kind + ".exr";
            scene.hdri.rotation_deg = hdris[size_t(c.hdri)].env.rotation_deg();
            scene.camera = cam;
            atomic_write_text(o.out / "scenes" / (name + ".json"), scene_to_json(scene).dump(2));
        }
        write_exr(o.out / "renders" / (name + ".exr"), rr.image);
        write_png(o.out / "renders" / (name + ".png"), rr.image, float(std::log2(m.exposure)));
        write_png(o.out / "references" / (name + ".png"), ref.beauty, float(std::log2(m.exposure)));
        images.push_back({{"image", name},
                          {"asset", a.id},
                          {"asset_bin", a.bin},
                          {"asset_label", a.label},
                          {"hdri", hdris[size_t(c.hdri)].kind},
                          {"size", j.size},
                          {"reference_spp", j.spp},
                          {"sheet", j.sheet},
                          {"psnr_db", m.psnr},
                          {"ssim", m.ssim},
                          {"mean_ratio", vec_json(m.mean_ratio)},
                          {"outliers", pc.outliers},
                          {"checked_pixels", pc.checked},
                          {"runtime_ms", ms},
                          {"reference_seconds", ref.seconds},
                          {"reference_cached", ref.cached}});
        spdlog::info("{}: {:.2f} dB, ratio {:.3f} {:.3f} {:.3f}, {} outliers", name, m.psnr,
                     m.mean_ratio[0], m.mean_ratio[1], m.mean_ratio[2], pc.outliers);
        if (j.sheet) {
            if (sheet.empty()) sheet = Image::rgb(3 * j.size, j.size * sheet_rows);
            const Image strip = comparison_strip(rr.image, ref.beauty, ref.mask, m.exposure);
            for (int y = 0; y < strip.height; ++y)
                for (int x = 0; x < strip.width; ++x)
                    sheet.set_rgb(x, sheet_row * j.size + y, strip.rgb_at(x, y));
            ++sheet_row;
        }
        progress.add(int64_t(j.size) * j.size * j.spp);
    }
    progress.finish();

    // Bins over the first size's images unless the bin is a size or the sheet.
    std::vector<Bin> bins;
    auto add = [&](const std::string& name, const std::string& group, auto pred) {
        Bin b{name, group, {}};
        for (const json& im : images)
            if (pred(im)) b.images.push_back(&im);
        if (!b.images.empty()) bins.push_back(std::move(b));
    };
    const int base = o.sizes[0];
    auto at_base = [&](const json& im) { return im["size"] == base && !im["sheet"].get<bool>(); };
    for (const char* s : {"MST 1-3", "MST 4-6", "MST 7-10"})
        add(s, "skin tone", [&](const json& im) { return at_base(im) && im["asset_bin"] == s; });
    add("jade", "material", [&](const json& im) { return at_base(im) && im["asset"] == "jade"; });
    add("held-out procedural heads", "head shape", [&](const json& im) {
        return at_base(im) && im["asset"].get<std::string>().rfind("head", 0) == 0;
    });
    add("external mesh", "head shape",
        [&](const json& im) { return at_base(im) && im["asset"] == "external"; });
    for (const char* k : kKinds)
        add(k, "HDRI kind", [&](const json& im) { return at_base(im) && im["hdri"] == k; });
    for (int s : o.sizes)
        add(fmt::format("{}^2", s), "size",
            [&](const json& im) { return im["size"] == s && !im["sheet"].get<bool>(); });
    add(fmt::format("{}^2 sheet ({} spp)", o.sheet_size, o.sheet_spp), "sheet",
        [&](const json& im) { return im["sheet"].get<bool>(); });

    json report;
    report["model"] = o.model.empty() ? "built-in general" : o.model.string();
    report["model_checksum"] = fmt::format("{:016x}", shader.checksum());
    report["settings"] = {{"sizes", o.sizes},
                          {"spp", o.spp},
                          {"sheet_size", o.sheet_size},
                          {"sheet_spp", o.sheet_spp},
                          {"seed", o.seed},
                          {"same_head_shape", o.same_head_shape},
                          {"external_mesh", o.external_mesh.string()}};
    json assets_json = json::array();
    for (const auto& a : assets)
        assets_json.push_back({{"id", a.id},
                               {"bin", a.bin},
                               {"label", a.label},
                               {"triangles", a.asset->mesh.triangle_count()}});
    report["assets"] = assets_json;
    report["images"] = images;
    json bj = json::array();
    std::string worst;
    double worst_psnr = 1e9;
    for (const Bin& b : bins) {
        bj.push_back(bin_json(b));
        if (b.group != "sheet" && bj.back()["psnr_db"].get<double>() < worst_psnr)
            worst_psnr = bj.back()["psnr_db"], worst = b.name;
    }
    report["bins"] = bj;
    report["worst_bin"] = {{"bin", worst}, {"psnr_db", worst_psnr}};

    // The targets.
    auto bin_psnr = [&](const std::string& name) {
        for (const json& b : bj)
            if (b["bin"] == name) return b["psnr_db"].get<double>();
        return std::nan("");
    };
    json targets = json::array();
    auto target = [&](const std::string& what, double value, double goal, bool at_least) {
        const bool met = std::isfinite(value) && (at_least ? value >= goal : value <= goal);
        targets.push_back({{"target", what}, {"value", value}, {"goal", goal}, {"met", met}});
    };
    for (const char* s : {"MST 1-3", "MST 4-6", "MST 7-10"})
        target(fmt::format("{} PSNR >= 33 dB", s), bin_psnr(s), 33.0, true);
    target("MST 1-3 minus MST 7-10 <= 1 dB", bin_psnr("MST 1-3") - bin_psnr("MST 7-10"), 1.0,
           false);
    target("jade PSNR >= 32 dB", bin_psnr("jade"), 32.0, true);
    target("held-out procedural heads >= 32 dB", bin_psnr("held-out procedural heads"), 32.0, true);
    target("external mesh >= 32 dB", bin_psnr("external mesh"), 32.0, true);
    for (const char* k : kKinds)
        target(fmt::format("{} HDRI >= 31 dB", k), bin_psnr(k), 31.0, true);
    double worst_ratio = 0;
    for (const json& b : bj)
        for (int c = 0; c < 3; ++c)
            worst_ratio = std::max(worst_ratio, std::abs(b["mean_ratio"][c].get<double>() - 1.0));
    target("every bin's channel means within 3%", worst_ratio, 0.03, false);
    if (o.sheet_size > 0) {
        int64_t out = 0;
        for (const json& im : images)
            if (im["sheet"].get<bool>()) out += im["outliers"].get<int64_t>();
        target(fmt::format("outlier pixels at {}^2 = 0", o.sheet_size), double(out), 0.0, false);
    }
    report["targets"] = targets;

    atomic_write_text(o.out / "generalization.json", report.dump(2));
    atomic_write_text(o.out / "generalization.md", generalization_markdown(report));
    if (!sheet.empty()) write_png(o.out / "generalization_sheet.png", sheet);
    spdlog::info("generalization: worst bin {} at {:.2f} dB -> {}", worst, worst_psnr,
                 o.out.string());
    return {report};
}

std::string generalization_markdown(const json& r) {
    std::string s = fmt::format("Model: {} (checksum {})\n\n", r["model"].get<std::string>(),
                                r["model_checksum"].get<std::string>());
    s += "| group | bin | images | PSNR (dB) | worst image | mean ratio R / G / B | outliers "
         "(total, worst image) |\n|---|---|---|---|---|---|---|\n";
    for (const json& b : r["bins"])
        s += fmt::format("| {} | {} | {} | {:.2f} | {:.2f} | {:.3f} / {:.3f} / {:.3f} | {}, {} |\n",
                         b["group"].get<std::string>(), b["bin"].get<std::string>(),
                         b["images"].get<int>(), b["psnr_db"].get<double>(),
                         b["worst_psnr_db"].get<double>(), b["mean_ratio"][0].get<double>(),
                         b["mean_ratio"][1].get<double>(), b["mean_ratio"][2].get<double>(),
                         b["outliers"].get<int64_t>(), b["max_outliers_per_image"].get<int64_t>());
    s += fmt::format("\nWorst bin: {} at {:.2f} dB.\n\n| target | value | met |\n|---|---|---|\n",
                     r["worst_bin"]["bin"].get<std::string>(),
                     r["worst_bin"]["psnr_db"].get<double>());
    for (const json& t : r["targets"])
        s += fmt::format("| {} | {:.3f} | {} |\n", t["target"].get<std::string>(),
                         t["value"].get<double>(), t["met"].get<bool>() ? "yes" : "**no**");
    return s;
}

}  // namespace lsf::bench
