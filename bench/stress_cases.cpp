#include "bench/stress_cases.h"
#include "bench/timing.h"

#include "core/error.h"
#include "core/procedural_mesh.h"
#include "autodiff/serialize.h"
#include "model/weights_file.h"
#include "datasets-synthetic/bsdfs.h"
#include "datasets-synthetic/dataset.h"
#include "datasets-synthetic/path_tracer.h"
#include "datasets-synthetic/sampler.h"
#include "train/checkpoint.h"
#include "train/export.h"
#include "train/trainer.h"

#include <chrono>
#include <cmath>
#include <limits>

namespace lsf::stress {
using bench::Clock;
using bench::seconds_since;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// A plain sky: blue above (brighter towards the horizon), a dim warm ground. Luminance ~0.2 .. 0.8.
Vec3f sky(const Vec3f& d) {
    if (d.y() < 0.0f) return Vec3f(0.3f, 0.25f, 0.2f) * (0.5f - 0.25f * d.y());
    return Vec3f(0.4f, 0.6f, 1.0f) * (1.0f - 0.5f * d.y());
}

template <typename F>
Image image_from(int W, int H, F&& f) {
    Image image = Image::rgb(W, H);
    for (int j = 0; j < H; ++j)
        for (int i = 0; i < W; ++i) image.set_rgb(i, j, f(i, j, (i + 0.5f) / W, (j + 0.5f) / H));
    return image;
}

Image constant_image(int W, int H, const Vec3f& L) {
    return image_from(W, H, [&](int, int, float, float) { return L; });
}

}  // namespace

const char* storage_name(Storage s) {
    switch (s) {
        case Storage::Memory: return "memory";
        case Storage::ExrFloat: return "exr float";
        case Storage::ExrHalf: return "exr half";
        case Storage::Hdr: return "radiance hdr";
    }
    return "?";
}

Image sun_sky_image(int W, int H, float sun_ratio) {
    // 0.53 degree disc at 30 degrees elevation; a pixel near it gets its covered fraction
    // (8 x 8 sub-samples), so the sun exists at any resolution.
    const Vec3f sun_dir = Vec3f(0.5f, std::sin(float(kPi) / 6.0f), -0.6f).normalized();
    const Vec3f sun_L = sun_ratio * Vec3f(1.0f, 0.95f, 0.9f);
    const double radius = 0.5 * 0.53 * kPi / 180.0, cos_r = std::cos(radius);
    const double reach = radius + 2.0 * (kTwoPi / W + kPi / H);
    constexpr int kSub = 8;
    return image_from(W, H, [&](int i, int j, float u, float v) {
        const Vec3f d = equirect_to_direction(u, v);
        Vec3f L = sky(d);
        if (std::acos(std::clamp(double(d.dot(sun_dir)), -1.0, 1.0)) < reach) {
            int inside = 0;
            for (int b = 0; b < kSub; ++b)
                for (int a = 0; a < kSub; ++a)
                    inside += double(equirect_to_direction((i + (a + 0.5f) / kSub) / W,
                                                           (j + (b + 0.5f) / kSub) / H)
                                         .dot(sun_dir)) >= cos_r;
            L += sun_L * (float(inside) / (kSub * kSub));
        }
        return L;
    });
}

std::vector<HdriCase> hdri_cases(int W, int H) {
    if (W < 8 || H < 4) fail("stress", "HDRI size {} x {}; expected at least 8 x 4", W, H);
    std::vector<HdriCase> cases;
    auto add = [&](std::string name, std::string description, Image image,
                   Storage storage = Storage::ExrFloat, bool unusable = false) {
        cases.push_back(
            {std::move(name), std::move(description), std::move(image), storage, unusable});
    };
    // Every channel spans 1e-8 .. 1e8 across the map, in different directions.
    const Image range = image_from(W, H, [](int, int, float u, float v) {
        return Vec3f(std::pow(10.0f, -8.0f + 16.0f * v), std::pow(10.0f, 8.0f - 16.0f * v),
                     std::pow(10.0f, -8.0f + 16.0f * u));
    });
    add("range_1e-8_1e8", "each channel spans 1e-8 .. 1e8 (float EXR)", range);
    add("range_half", "the 1e-8 .. 1e8 map stored as half: 1e-8 underflows, 1e8 overflows to +Inf",
        range, Storage::ExrHalf);
    add("sun_1e6", "sky + 0.53 degree sun 1e6 x the sky (float EXR)", sun_sky_image(W, H, 1e6f));
    add("sun_1e6_half", "the 1e6 sun stored as half: the sun overflows to +Inf",
        sun_sky_image(W, H, 1e6f), Storage::ExrHalf);
    add("sun_1e6_hdr", "the 1e6 sun as Radiance RGBE (.hdr)", sun_sky_image(W, H, 1e6f),
        Storage::Hdr);
    add("black", "all pixels 0", constant_image(W, H, Vec3f::Zero()));
    Image bad = image_from(
        W, H, [](int, int, float u, float v) { return sky(equirect_to_direction(u, v)); });
    for (int64_t p = 0; p < bad.pixel_count(); ++p) {
        float* px = bad.pixels.data() + p * 3;
        if (p % 37 == 5)
            px[p % 3] = kNaN;
        else if (p % 41 == 7)
            px[p % 3] = kInf;
        else if (p % 43 == 11)
            px[p % 3] = -kInf;
        else if (p % 47 == 13)
            px[p % 3] = -0.5f;
        else if (p % 53 == 17)
            px[0] = px[1] = px[2] = -1.0f;
    }
    add("bad_pixels", "sky with NaN, +Inf, -Inf and negative pixels (float EXR)", std::move(bad));
    Image huge = image_from(
        W, H, [](int, int, float u, float v) { return sky(equirect_to_direction(u, v)); });
    for (int64_t p = 0; p < huge.pixel_count(); p += 10)
        for (int k = 0; k < 3; ++k)
            huge.pixels[size_t(p * 3 + k)] = std::numeric_limits<float>::max();
    add("float_max", "sky with every 10th pixel at the largest float, 3.4e38", std::move(huge));
    Image one = constant_image(W, H, Vec3f::Zero());
    one.set_rgb(W / 3, H / 3, Vec3f::Constant(1e8f));
    add("single_pixel_1e8", "black with one pixel of 1e8 (a near-delta light)", std::move(one));
    add("dim_1e-8", "constant 1e-8", constant_image(W, H, Vec3f::Constant(1e-8f)));
    add("bright_1e8", "constant 1e8", constant_image(W, H, Vec3f::Constant(1e8f)));
    add("one_pixel", "a 1 x 1 map", constant_image(1, 1, Vec3f(1.0f, 0.5f, 0.25f)));
    add("column_1x16", "a 1 x 16 map (one pixel per row)",
        image_from(1, 16, [](int, int, float, float v) { return Vec3f(1.0f - v, v, 0.5f); }));
    add("all_nan", "every pixel NaN: nothing usable", constant_image(W, H, Vec3f::Constant(kNaN)),
        Storage::ExrFloat, true);
    add("all_inf", "every pixel +Inf in a float EXR: nothing usable",
        constant_image(W, H, Vec3f::Constant(kInf)), Storage::ExrFloat, true);
    return cases;
}

HdriCase hdri_case(const std::string& name, int W, int H) {
    for (HdriCase& c : hdri_cases(W, H))
        if (c.name == name) return std::move(c);
    fail("stress", "unknown HDRI case '{}'", name);
}

EnvMap load_hdri_case(const HdriCase& c, const std::filesystem::path& dir,
                      ImageLoadReport* report) {
    if (c.storage == Storage::Memory) {
        Image image = c.image;
        ImageLoadReport r = sanitize_pixels(image);
        if (report) *report = r;
        return EnvMap(std::move(image));
    }
    std::filesystem::create_directories(dir);
    const auto path = dir / (c.name + (c.storage == Storage::Hdr ? ".hdr" : ".exr"));
    if (c.storage == Storage::Hdr)
        write_hdr(path, c.image);
    else
        write_exr(path, c.image, c.storage == Storage::ExrHalf);
    return EnvMap::load(path, 0.0f, 1.0f, {}, report);
}

// ---- checks -------------------------------------------------------------------------------

LightSetCheck check_light_set(const EnvMap& env, const LightSet& lights) {
    LightSetCheck c;
    auto bad = [&](std::string what) {
        if (c.finite) c.problem = std::move(what);
        c.finite = false;
    };
    for (size_t k = 0; k < lights.size(); ++k) {
        const Vec3f& d = lights.directions[k];
        if (!d.allFinite() || std::abs(d.norm() - 1.0f) > kUnitTol)
            bad(fmt::format("light {} direction ({}, {}, {}) is not a unit vector", k, d.x(), d.y(),
                            d.z()));
        const Vec3f& e = lights.L_Omega[k];
        if (!e.allFinite() || e.minCoeff() < 0.0f)
            bad(fmt::format("light {} L_Omega ({}, {}, {}) is not finite and >= 0", k, e.x(), e.y(),
                            e.z()));
        if (!(lights.solid_angle[k] > 0.0f) || !std::isfinite(lights.solid_angle[k]))
            bad(fmt::format("light {} solid angle {}", k, lights.solid_angle[k]));
    }
    for (const Vec3f& coeff : lights.residual)
        if (!coeff.allFinite()) bad("residual SH coefficient not finite");
    c.map_energy = env.energy();
    c.light_energy = lights.light_energy();
    c.residual_energy = lights.residual_energy();
    c.clipped_fraction = lights.stats.clipped_fraction;
    const double map = luminance(c.map_energy);
    const double kept = luminance(c.light_energy) + luminance(c.residual_energy);
    if (map > 0.0)
        c.energy_rel_error = std::abs(kept + c.clipped_fraction * map - map) / map;
    else
        c.energy_rel_error = (kept == 0.0 && lights.size() == 0) ? 0.0 : 1.0;
    if (!std::isfinite(c.energy_rel_error)) c.energy_rel_error = 1.0;
    return c;
}

ProbeResult surface_probe(const Material& material, const EnvMap& env, const Vec3d& expected,
                          int samples, uint64_t seed) {
    const Asset sphere = sphere_asset(material);
    data::RenderSettings settings;
    settings.progress = false;
    const data::PathTracer tracer(sphere, env, settings);
    ProbeResult r;
    r.expected = expected;
    Vec3d sum = Vec3d::Zero(), sum2 = Vec3d::Zero();
    data::Pcg32 rng(seed);
    for (int s = 0; s < samples; ++s) {
        // A uniformly distributed normal, seen straight on.
        const Vec3f n = data::sample_uniform_sphere(rng.uniform2());
        const Ray ray{0.15f * n, -n, 0.0f, kInf};
        const Vec3f L = tracer.radiance(ray, data::sample_seed(seed, uint32_t(s), 0, 0));
        if (!L.allFinite()) {
            ++r.nonfinite;
            continue;
        }
        sum += L.cast<double>();
        sum2 += L.cast<double>().cwiseAbs2();
        ++r.samples;
    }
    const double n = double(std::max<int64_t>(r.samples, 1));
    r.mean = sum / n;
    for (int k = 0; k < 3; ++k) {
        const double var = std::max(0.0, sum2[k] / n - r.mean[k] * r.mean[k]);
        r.standard_error[k] = std::sqrt(var / std::max(n - 1.0, 1.0));
        const double allowed =
            kProbeSigmas * r.standard_error[k] + kProbeRelFloor * std::abs(r.expected[k]);
        const double dev = std::abs(r.mean[k] - r.expected[k]);
        r.worst_ratio =
            std::max(r.worst_ratio, allowed > 0.0 ? dev / allowed : (dev > 0.0 ? 1e30 : 0.0));
    }
    if (!std::isfinite(r.worst_ratio)) r.worst_ratio = 1e30;
    return r;
}

Vec3d eval_energy(const EnvMap& env) {
    if (env.empty()) return Vec3d::Zero();
    const int W = env.width(), H = env.height();
    // s even, and >= 256 sub-rows: the sin(theta) weight then varies by < 1e-4 relative
    // across a sub-row, the rule's only error.
    const int s = 2 * std::max(1, (128 + H - 1) / H);
    const int Ws = W * s, Hs = H * s;
    Vec3d total = Vec3d::Zero();
    for (int J = 0; J < Hs; ++J) {
        Vec3d row = Vec3d::Zero();
        const float v = (J + 0.5f) / float(Hs);
        for (int I = 0; I < Ws; ++I)
            row += env.eval(env.to_world(equirect_to_direction((I + 0.5f) / float(Ws), v)))
                       .cast<double>();
        total += row * EnvMap::pixel_solid_angle(J, Ws, Hs);
    }
    return total;
}

ProbeResult lambert_probe(const EnvMap& env, int samples, uint64_t seed) {
    Material lambert;
    lambert.type = "lambert";
    lambert.albedo = Vec3f::Ones();
    return surface_probe(lambert, env, eval_energy(env) / (4.0 * kPi), samples, seed);
}

namespace {

// Finiteness, mean and maximum of the first three channels of every pixel.
void measure(const Image& image, RenderCheck& c) {
    Vec3d sum = Vec3d::Zero();
    for (int64_t p = 0; p < image.pixel_count(); ++p) {
        const float* px = image.pixels.data() + p * image.channels;
        for (int k = 0; k < image.channels; ++k)
            if (!std::isfinite(px[k])) c.finite = false;
        for (int k = 0; k < 3; ++k) {
            sum[k] += double(px[k]);
            c.max_value = std::max(c.max_value, double(px[k]));
        }
    }
    c.mean = sum / double(std::max<int64_t>(image.pixel_count(), 1));
}

}  // namespace

RenderCheck path_tracer_check(const Asset& asset, const EnvMap& env, const Camera& camera, int spp,
                              uint64_t seed) {
    data::RenderSettings settings;
    settings.spp = spp;
    settings.seed = seed;
    settings.progress = false;
    settings.aovs = true;
    const auto t0 = Clock::now();
    const data::PathTraceResult r = data::render_reference(asset, env, camera, settings);
    RenderCheck c;
    c.seconds = seconds_since(t0);
    measure(r.beauty, c);
    if (!all_finite(r.aovs)) c.finite = false;
    c.nonfinite_samples = r.nonfinite_samples;
    const int mask = r.aovs.channel_index("mask.Y");
    for (int64_t p = 0; p < r.aovs.pixel_count(); ++p)
        c.shaded += r.aovs.pixels[size_t(p * r.aovs.channels + mask)] > 0.5f;
    return c;
}

RenderCheck runtime_check(const Shader& shader, const Asset& asset, const EnvMap& env,
                          const Camera& camera, bool scale_check) {
    return runtime_check(shader, shader.prepare(asset), env, camera, scale_check);
}

RenderCheck runtime_check(const Shader& shader, const PreparedAsset& pa, const EnvMap& env,
                          const Camera& camera, bool scale_check) {
    const auto t0 = Clock::now();
    const RenderResult a = shader.render(pa, shader.prepare(env), camera);
    RenderCheck c;
    c.seconds = seconds_since(t0);
    measure(a.image, c);
    c.nonfinite_samples = a.stats.nonfinite_samples;
    c.shaded = a.stats.samples_shaded;
    if (!scale_check || env.empty()) return c;
    float max_pixel = 0.0f;
    for (float v : env.image().pixels) max_pixel = std::max(max_pixel, v);
    const float k = double(max_pixel) * env.scale() * 1e4 <= double(kMaxImageValue) ? 1e4f : 1e-4f;
    EnvMap scaled = env;
    scaled.set_scale(env.scale() * k);
    const RenderResult b = shader.render(pa, shader.prepare(scaled), camera);
    c.scale_k = k;
    c.nonfinite_samples += b.stats.nonfinite_samples;
    double amax = 0.0;
    for (float v : a.image.pixels) amax = std::max(amax, double(std::abs(v)));
    for (size_t i = 0; i < a.image.pixels.size(); ++i) {
        if (i % 4 == 3) continue;  // alpha
        const double x = a.image.pixels[i], y = double(b.image.pixels[i]) / k;
        const double allowed = kScaleRelTol * (std::abs(x) + kScaleFloor * amax);
        const double dev = std::abs(y - x);
        c.scale_error_ratio =
            std::max(c.scale_error_ratio, allowed > 0.0 ? dev / allowed : (dev > 0.0 ? 1e30 : 0.0));
    }
    if (!std::isfinite(c.scale_error_ratio)) c.scale_error_ratio = 1e30;
    return c;
}

Asset mesh_asset(const Mesh& mesh, const std::string& name, const Material& material) {
    Asset a;
    a.source = name;
    a.mesh = mesh;
    a.material = material;
    finalize_mesh(a.mesh, a.report, name);
    return a;
}

Asset sphere_asset(const Material& material) {
    Asset a = make_procedural_asset("icosphere", 0.1f, Vec3f::Zero(), "stress sphere");
    a.material = material;
    return a;
}

Camera front_camera(int size) {
    Camera c;
    c.position = Vec3f(0.0f, 0.0f, 0.5f);
    c.look_at = Vec3f::Zero();
    c.fov_y_deg = 30.0f;
    c.width = c.height = size;
    return c;
}

// ---- meshes, cameras, materials -----------------------------------------------------------

Mesh stress_sphere() { return make_icosphere(0.1f, 3); }

std::vector<MeshCase> mesh_cases() {
    std::vector<MeshCase> cases;
    {
        Mesh m = stress_sphere();
        const Vec3i t0 = m.triangles[0];
        const int dup = int(m.positions.size());
        m.positions.push_back(m.positions[size_t(t0[0])]);  // coincident with corner 0
        m.normals.push_back(m.normals[size_t(t0[0])]);
        m.uvs.push_back(m.uvs[size_t(t0[0])]);
        m.tangents.push_back(m.tangents[size_t(t0[0])]);
        // Three exactly collinear points inside the sphere (on the x axis: a float midpoint of
        // an arbitrary edge would be a 1e-7 rad sliver, not a zero-area triangle).
        const int line = int(m.positions.size());
        for (const float x : {-0.05f, 0.0f, 0.05f}) {
            m.positions.push_back(Vec3f(x, 0.0f, 0.0f));
            m.normals.push_back(Vec3f(0.0f, 1.0f, 0.0f));
            m.uvs.push_back(Vec2f(0.5f, 0.5f));
            m.tangents.push_back(Vec4f(1.0f, 0.0f, 0.0f, 1.0f));
        }
        m.triangles.push_back({t0[0], dup, t0[1]});         // zero area through a coincident vertex
        m.triangles.push_back({line, line + 1, line + 2});  // zero area, collinear
        m.triangles.push_back({t0[2], t0[2], t0[1]});       // repeated index
        cases.push_back({"degenerate_triangles",
                         "sphere + a coincident-vertex, a collinear and a repeated-index triangle",
                         m});
    }
    {
        Mesh m = stress_sphere();
        m.positions[5].x() = kNaN;
        m.positions[9].z() = kInf;
        cases.push_back({"nan_vertex", "sphere with a NaN and an Inf vertex position", m});
    }
    {
        Mesh m = stress_sphere();
        m.normals[0] = Vec3f(kInf, 0.0f, 0.0f);
        m.uvs[1] = Vec2f(kNaN, 0.5f);
        m.tangents[2] = Vec4f(kNaN, kNaN, 0.0f, 1.0f);
        cases.push_back(
            {"nonfinite_attributes", "sphere with an Inf normal, NaN UV, NaN tangent", m});
    }
    {
        Mesh m = stress_sphere();
        std::erase_if(m.triangles, [&](const Vec3i& t) {
            return m.positions[size_t(t[0])].y() + m.positions[size_t(t[1])].y() +
                       m.positions[size_t(t[2])].y() <
                   0.0f;
        });
        cases.push_back(
            {"open_hemisphere", "the upper half of the sphere: open (a hole below)", m});
    }
    {
        Mesh m = stress_sphere();
        const Vec3i t0 = m.triangles[0];
        const int tip = int(m.positions.size());
        const Vec3f out = 1.3f * m.positions[size_t(t0[2])];
        m.positions.push_back(out);
        m.normals.push_back(out.normalized());
        m.uvs.push_back(Vec2f(0.5f, 0.5f));
        m.tangents.push_back(m.tangents[size_t(t0[2])]);
        m.triangles.push_back({t0[0], t0[1], tip});  // a fin on edge 0-1: three faces
        m.triangles.push_back(m.triangles[1]);       // a doubled triangle
        cases.push_back({"non_manifold", "sphere + a fin on an edge + a doubled triangle", m});
    }
    {
        Mesh m;
        m.positions = {{-0.1f, -0.1f, 0.0f}, {0.1f, -0.1f, 0.0f}, {0.0f, 0.1f, 0.0f}};
        m.triangles = {{0, 1, 2}};
        cases.push_back(
            {"single_triangle", "one triangle facing +Z (no normals, UVs, tangents)", m});
    }
    {
        Mesh m;
        m.positions = {{0, 0, 0}, {0.1f, 0, 0}, {0.2f, 0, 0}, {0.2f, 0, 0}};
        m.triangles = {{0, 1, 2}, {1, 2, 3}, {0, 0, 1}};
        cases.push_back(
            {"all_degenerate", "every triangle has zero area: nothing usable", m, true});
    }
    return cases;
}

Asset stress_plane(const Material& material) {
    return mesh_asset(make_plane(4.0f, 4.0f, 8), "stress plane", material);
}

Camera grazing_plane_camera(int size, float angle_deg) {
    Camera c;
    c.position = Vec3f(0.0f, 1e-3f, 1.9f);
    const float t = std::tan(angle_deg * float(kPi) / 180.0f);
    c.look_at = c.position + Vec3f(0.0f, -t, -1.0f);
    c.fov_y_deg = 2.0f * angle_deg;  // rows from the horizon down to 2 x angle below it
    c.width = c.height = size;
    return c;
}

Camera silhouette_camera(int size, float radius) {
    Camera c;
    c.position = Vec3f(0.0f, 0.0f, 0.5f);
    c.look_at = Vec3f(radius, 0.0f, 0.0f);
    c.fov_y_deg = 0.5f;
    c.width = c.height = size;
    return c;
}

Camera inside_camera(int size) {
    Camera c;
    c.position = Vec3f(0.0f, 0.01f, 0.0f);
    c.look_at = Vec3f(0.0f, 0.0f, -1.0f);
    c.fov_y_deg = 60.0f;
    c.width = c.height = size;
    return c;
}

std::vector<MaterialCase> material_cases() {
    std::vector<MaterialCase> cases;
    auto add = [&](std::string name, std::string type, Vec3f albedo, float roughness,
                   float ior = 1.4f) {
        Material m;
        m.type = std::move(type);
        m.albedo = albedo;
        m.roughness = roughness;
        m.ior = ior;
        cases.push_back({std::move(name), m});
    };
    add("lambert_albedo_0", "lambert", Vec3f::Zero(), 0.5f);
    add("lambert_albedo_1", "lambert", Vec3f::Ones(), 0.5f);
    add("ggx_roughness_0", "ggx", Vec3f::Constant(0.5f), 0.0f);
    add("ggx_roughness_0_albedo_1", "ggx", Vec3f::Ones(), 0.0f);
    add("ggx_albedo_0", "ggx", Vec3f::Zero(), 0.4f);
    add("skin_roughness_0", "skin", Vec3f(0.8f, 0.6f, 0.5f), 0.0f);
    add("skin_albedo_0", "skin", Vec3f::Zero(), 0.4f);
    add("skin_albedo_1", "skin", Vec3f::Ones(), 0.4f);
    add("jade_ior_1", "jade", Vec3f(0.6f, 0.9f, 0.7f), 0.2f, 1.0f);
    add("skin_ior_3_roughness_0", "skin", Vec3f(0.8f, 0.6f, 0.5f), 0.0f, 3.0f);
    return cases;
}

// ---- training -----------------------------------------------------------------------------

namespace {

// Records the first non-finite tensor of `table` under `what`; returns false if there is one.
bool tensors_finite(const ad::TensorTable& table, const std::string& what, TrainingCheck& c,
                    double* max_abs = nullptr) {
    bool ok = true;
    for (const auto& [name, t] : table) {
        for (double v : t.to_vector()) {
            if (!std::isfinite(v)) {
                if (ok && c.problem.empty())
                    c.problem = fmt::format("{}: tensor {} holds {}", what, name, v);
                ok = false;
                break;
            }
            if (max_abs) *max_abs = std::max(*max_abs, std::abs(v));
        }
    }
    return ok;
}

}  // namespace

TrainingCheck huge_lr_training(const data::Dataset& dataset, int steps,
                               const std::filesystem::path& run_dir, double lr_factor) {
    train::TrainConfig cfg;
    cfg.steps = steps;
    cfg.batch_rows = 1024;
    cfg.val_interval = 0;
    cfg.checkpoint_interval = 0;  // the end of the run still writes one
    cfg.val_images = 1;
    cfg.warmup_steps = 0;
    cfg.schedule = "constant";
    cfg.optimizer.lr *= lr_factor;
    cfg.model.lighting.token_height = 25;
    cfg.model.lighting.token_width = 50;
    cfg.model.field.hidden = {32, 32};
    std::filesystem::remove_all(run_dir);
    train::TrainOptions options;
    options.run_dir = run_dir;
    options.progress = false;
    options.write_previews = false;
    train::Trainer trainer(dataset, cfg);
    trainer.train(options);

    TrainingCheck c;
    c.steps = trainer.step();
    c.lr = cfg.optimizer.lr;
    if (!trainer.metrics().empty()) {
        c.skipped_steps = trainer.metrics().back().skipped_steps;
        c.last_loss = trainer.metrics().back().loss;
    }
    ad::TensorTable weights;
    for (const ad::Parameter& p : trainer.model().parameters())
        weights.emplace_back(p.name, p.value);
    c.weights_finite = tensors_finite(weights, "model", c, &c.max_abs_weight);

    const train::TrainCheckpoint ckpt = train::load_latest_checkpoint(run_dir);
    const ad::Checkpoint state = ad::decode_checkpoint(ckpt.state, run_dir.string());
    c.checkpoint_finite = tensors_finite(state.parameters, "checkpoint parameters", c) &&
                          tensors_finite(state.optimizer.tensors, "checkpoint optimizer", c);

    const auto lsfw = run_dir / "model.lsfw";
    train::export_run(run_dir, lsfw);
    const WeightsFile file = read_weights_file(lsfw);
    for (const WeightsTensor& t : file.tensors)
        for (float v : t.data)
            if (!std::isfinite(v)) {
                if (c.problem.empty())
                    c.problem = fmt::format("{}: tensor {} holds {}", lsfw.string(), t.name, v);
                c.export_finite = false;
                break;
            }
    return c;
}

FurnaceExpectation furnace_expectation(const Material& m) {
    if (m.albedo.minCoeff() == 1.0f && m.type != "ggx") return FurnaceExpectation::One;
    if (m.albedo.maxCoeff() == 0.0f && m.type == "lambert") return FurnaceExpectation::Zero;
    return FurnaceExpectation::AtMostOne;
}

bool furnace_ok(const ProbeResult& p, FurnaceExpectation e) {
    if (e != FurnaceExpectation::AtMostOne) return p.ok();
    if (p.nonfinite > 0) return false;
    for (int k = 0; k < 3; ++k)
        if (p.mean[k] > 1.0 + kProbeSigmas * p.standard_error[k] + kProbeRelFloor) return false;
    return true;
}

bool all_finite(const Image& image) {
    for (float v : image.pixels)
        if (!std::isfinite(v)) return false;
    return true;
}

}  // namespace lsf::stress
