// Reference path tracer: see path_tracer.h for the method and its contracts.
//
// [1] E. Veach, "Robust Monte Carlo Methods for Light Transport Simulation", PhD thesis,
//     Stanford 1997, ch. 9 (multiple importance sampling, power heuristic).
// [2] M. J.-Y. Chiang, P. Kutz, B. Burley, "Practical and Controllable Subsurface Scattering
//     for Production Path Tracing", SIGGRAPH 2016 Talks (random walk, chromatic media sampled
//     by a throughput-weighted channel choice with the MIS density over channels).
#include "datasets-synthetic/path_tracer.h"

#include "core/distribution.h"
#include "core/error.h"
#include "core/log.h"
#include "core/parallel.h"
#include "core/raycast.h"
#include "core/scene.h"
#include "core/shading/ggx.h"
#include "datasets-synthetic/bsdfs.h"
#include "datasets-synthetic/dielectric_albedo.h"
#include "datasets-synthetic/medium.h"
#include "datasets-synthetic/sampler.h"
#include "datasets-synthetic/slab_albedo.h"

#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace lsf::data {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// Medium scattering events before Russian roulette may end a random walk: short walks (thin
// features, near-surface exits) are never cut, long absorbing ones stop early.
constexpr int kWalkRouletteStart = 16;

// Veach's power heuristic (beta = 2) for the strategy with density pa against pb [1], as
// 1 / (1 + (pb / pa)^2): pa^2 + pb^2 would underflow to 0 / 0 below ~1e-23 (a dim pixel next
// to a 1e8 sun) and overflow to inf / inf above ~1e19 (a near-delta lobe at grazing angles).
inline float power_heuristic(float pa, float pb) {
    if (!(pa > 0.0f)) return 0.0f;
    if (std::isinf(pa)) return 1.0f;
    const float r = pb > 0.0f ? pb / pa : 0.0f;  // NaN pb counts as 0; r may be +inf
    return 1.0f / (1.0f + r * r);
}

// Bilinear lookup with repeat wrapping (the glTF default sampler), uv in the glTF convention
// (v = 0 at the top row), texel centres at ((i + 0.5) / W, (j + 0.5) / H).
Vec3f sample_texture(const Image& img, const Vec2f& uv) {
    const float x = uv[0] * float(img.width) - 0.5f;
    const float y = uv[1] * float(img.height) - 0.5f;
    const float fx = std::floor(x), fy = std::floor(y);
    const float tx = x - fx, ty = y - fy;
    auto wrap = [](int64_t i, int n) { return int(((i % n) + n) % n); };
    const int64_t ix = int64_t(fx), iy = int64_t(fy);
    const int x0 = wrap(ix, img.width), x1 = wrap(ix + 1, img.width);
    const int y0 = wrap(iy, img.height), y1 = wrap(iy + 1, img.height);
    const Vec3f c = (1.0f - tx) * (1.0f - ty) * img.rgb_at(x0, y0) +
                    tx * (1.0f - ty) * img.rgb_at(x1, y0) + (1.0f - tx) * ty * img.rgb_at(x0, y1) +
                    tx * ty * img.rgb_at(x1, y1);
    return c.allFinite() ? c : Vec3f::Zero();
}

enum class MaterialKind { Lambert, Plastic, Subsurface };

MaterialKind material_kind(const Material& m, const std::string& where) {
    if (m.type == "lambert") return MaterialKind::Lambert;
    if (m.type == "ggx") return MaterialKind::Plastic;
    if (m.type == "skin" || m.type == "jade") return MaterialKind::Subsurface;
    fail(where, "material.type: expected skin, jade, lambert or ggx, got '{}'", m.type);
}

// Everything a path needs, built once per render; const and shared by all threads.
struct SceneData {
    const Asset& asset;
    const Mesh& mesh;
    RayScene rays;
    const EnvMap& env;
    EnvSampler env_sampler;
    bool env_black;
    MaterialKind kind;
    RenderSettings settings;
    // Directional albedo of the rough dielectric for energy compensation (null: none).
    std::shared_ptr<const DielectricAlbedoTable> dielectric_albedo;
    // The diffuse exit's internal reflectance F_dr(ior), a per-material constant (the one the
    // albedo inversion of slab_albedo.h assumes).
    float exit_reflectance = 0.0f;

    SceneData(const Asset& a, const EnvMap& e, const RenderSettings& s)
        : asset(a),
          mesh(a.mesh),
          rays(a.mesh),
          env(e),
          env_sampler(e),
          env_black(!(e.energy().maxCoeff() > 0.0)),
          kind(material_kind(a.material, a.source.string())),
          settings(s),
          exit_reflectance(walk_exit_reflectance(a.material.ior)) {
        const bool index_matched =
            std::abs(a.material.ior - 1.0f) < RoughDielectricBsdf::kIndexMatchedEps;
        if (kind == MaterialKind::Subsurface && s.energy_compensation && !index_matched)
            dielectric_albedo = DielectricAlbedoTable::get(a.material.ior);
    }
};

// The shading quantities at a hit.
struct SurfacePoint {
    Vec3f p;   // position, m
    Vec3f ng;  // unit geometric normal as wound
    Vec3f ns;  // unit shading normal (vertex normals + normal map), not yet side-flipped
    Vec2f uv;
    Vec3f albedo;  // material albedo x albedo map, clamped to [0, 1]
    float alpha;   // GGX alpha
};

SurfacePoint surface_point(const SceneData& sc, const Hit& hit) {
    const Mesh& mesh = sc.mesh;
    const Asset& asset = sc.asset;
    SurfacePoint s;
    s.p = hit_position(mesh, hit);
    s.ng = hit.ng;
    s.uv = hit_uv(mesh, hit);
    Vec3f n = hit_shading_normal(mesh, hit);
    if (asset.normal_map && !mesh.tangents.empty()) {
        // Tangent frame re-orthogonalised against the interpolated normal; b = w (n x t).
        const Vec4f t4 = hit_tangent(mesh, hit);
        Vec3f t = t4.head<3>() - n * n.dot(t4.head<3>());
        const float tl = t.norm();
        if (tl > 1e-6f) {
            t /= tl;
            const Vec3f b = (t4[3] < 0.0f ? -1.0f : 1.0f) * n.cross(t);
            Vec3f c = 2.0f * sample_texture(*asset.normal_map, s.uv) - Vec3f::Ones();
            if (asset.material.normal_map_directx) c[1] = -c[1];
            const Vec3f nm = c[0] * t + c[1] * b + c[2] * n;
            const float len = nm.norm();
            if (len > 1e-6f && nm.allFinite()) n = nm / len;
        }
    }
    s.ns = n;
    Vec3f albedo = asset.material.albedo;
    if (asset.albedo_map) albedo = albedo.cwiseProduct(sample_texture(*asset.albedo_map, s.uv));
    s.albedo = albedo.cwiseMax(0.0f).cwiseMin(1.0f);
    float roughness = asset.material.roughness;
    if (asset.metallic_roughness_map)  // glTF: roughness = factor x G
        roughness *= std::clamp(sample_texture(*asset.metallic_roughness_map, s.uv)[1], 0.0f, 1.0f);
    s.alpha = shading::roughness_to_alpha(roughness);
    return s;
}

// A direction leaves the vertex validly when it is on the same side of the shading and the
// geometric normal: above both for reflection, below both for transmission. Otherwise the
// shading normal would let light through a facet (or reflect it into the surface).
inline bool consistent_side(const Vec3f& wi, const Vec3f& ng, const Vec3f& ns, bool transmission) {
    const float g = ng.dot(wi), s = ns.dot(wi);
    return transmission ? (g < 0.0f && s < 0.0f) : (g > 0.0f && s > 0.0f);
}

// Channel selection probabilities for a free flight: proportional to beta x alpha, or to
// beta alone when every channel's albedo is 0 (only the boundary can then carry light).
inline Vec3f channel_probabilities(const Vec3f& beta, const Vec3f& alpha) {
    const Vec3f w = beta.cwiseProduct(alpha);
    const float sum = w.sum();
    if (sum > 0.0f) return w / sum;
    return beta / beta.sum();
}

// Channel c with probability w[c] (w sums to 1, w >= 0); never a channel with w[c] = 0.
inline int pick_channel(const Vec3f& w, float u) {
    float cdf = 0.0f;
    int last = 0;
    for (int c = 0; c < 3; ++c) {
        if (!(w[c] > 0.0f)) continue;
        cdf += w[c];
        last = c;
        if (u < cdf) return c;
    }
    return last;  // u rounded past the last cdf step
}

// The closed set of BSDFs of one vertex.
struct VertexBsdf {
    MaterialKind kind;
    LambertBsdf lambert;
    PlasticBsdf plastic;
    RoughDielectricBsdf dielectric;
    DiffuseExitBsdf exit;
    bool diffuse_exit = false;  // subsurface, seen from inside: `exit` replaces `dielectric`

    BsdfEval eval(const Vec3f& wo, const Vec3f& wi, const Vec3f& n) const {
        if (diffuse_exit) return exit.eval(wo, wi, n);
        switch (kind) {
            case MaterialKind::Lambert: return lambert.eval(wo, wi, n);
            case MaterialKind::Plastic: return plastic.eval(wo, wi, n);
            case MaterialKind::Subsurface: return dielectric.eval(wo, wi, n);
        }
        return {};
    }
    BsdfSample sample(const Vec3f& wo, const Vec3f& n, const Vec2f& u, float u_lobe) const {
        if (diffuse_exit) return exit.sample(wo, n, u, u_lobe);
        switch (kind) {
            case MaterialKind::Lambert: return lambert.sample(wo, n, u, u_lobe);
            case MaterialKind::Plastic: return plastic.sample(wo, n, u, u_lobe);
            case MaterialKind::Subsurface: return dielectric.sample(wo, n, u, u_lobe);
        }
        return {};
    }
};

// Radiance along `ray` (a camera ray) by one path sample whose throughput starts at beta0.
Vec3f trace_path(const SceneData& sc, Ray ray, Pcg32& rng, PathStats& counters,
                 const Vec3f& beta0) {
    const RenderSettings& settings = sc.settings;
    const Material& material = sc.asset.material;
    Vec3f L = Vec3f::Zero();
    Vec3f beta = beta0;   // path throughput
    bool inside = false;  // in the medium of a subsurface material
    Medium medium;
    // Density of the BSDF sample that produced `ray`, for MIS against environment sampling
    // when it escapes; mis = false for camera rays, Dirac lobes and leaks (weight 1).
    float prev_pdf = 0.0f;
    bool prev_mis = false;
    int depth = 0;
    int walk_steps = 0;
    // How far the ray's origin lies along it from the surface point a walk left: the
    // self-intersection offset (256 float ULPs: 0.03 mm at 1 m from the origin, 0.045 of skin's
    // blue mean free path for a head at standing height). Free flights are measured from the
    // surface point itself, so the walk does not start that deep (which darkened the medium by
    // ~1% of L per 0.03 mean free paths).
    float walk_offset = 0.0f;

    while (true) {
        const Hit hit = sc.rays.intersect(ray);
        ++counters.rays;

        if (inside) {
            if (!hit.valid()) {
                // No boundary ahead: the walk leaves through a hole of an open mesh and reaches
                // the environment unattenuated (no next-event estimate covered it: weight 1).
                ++counters.leaked_walks;
                L += beta.cwiseProduct(sc.env.eval(ray.d));
                break;
            }
            // Free flight in the medium [2]: pick a channel with probability proportional to
            // throughput x single-scattering albedo (the channels that will still carry light
            // after scattering; as Cycles' volume_sample_channel), sample its exponential
            // distance, weight by the mixture density over the channels.
            if (!(beta.maxCoeff() > 0.0f)) break;
            const Vec3f w = channel_probabilities(beta, medium.alpha);
            const int channel = pick_channel(w, rng.uniform());
            const float t = -std::log1p(-rng.uniform()) / medium.sigma_t[channel];
            const float t_surface = hit.t + walk_offset;
            if (t < t_surface) {
                // Scattering: beta *= sigma_s T(t) / sum_c w_c sigma_t,c T_c(t).
                const Vec3f Tr = (-medium.sigma_t * t).array().exp().matrix();
                const Vec3f sigma_t_Tr = medium.sigma_t.cwiseProduct(Tr);
                const float pdf = w.dot(sigma_t_Tr);
                if (!(pdf > 0.0f)) break;
                beta = beta.cwiseProduct(medium.alpha).cwiseProduct(sigma_t_Tr) / pdf;
                // A runaway guard, not a cap a physical scene meets (see max_walk_steps).
                if (++walk_steps > settings.max_walk_steps) {
                    ++counters.truncated_walks;
                    break;
                }
                if (walk_steps > kWalkRouletteStart) {
                    const float q = std::min(1.0f, beta.maxCoeff());
                    if (!(q > 0.0f) || rng.uniform() >= q) break;
                    beta /= q;
                }
                // A scatter closer to the surface than the offset happens at the offset
                // origin: a point within a few ULPs of the surface may round to outside it.
                ray = Ray{ray.at(std::max(0.0f, t - walk_offset)),
                          sample_uniform_sphere(rng.uniform2()), 0.0f, kInf};
                walk_offset = 0.0f;
                continue;
            }
            // Reaching the boundary: beta *= T(t_s) / sum_c w_c T_c(t_s).
            const Vec3f Tr = (-medium.sigma_t * t_surface).array().exp().matrix();
            const float p_reach = w.dot(Tr);
            if (!(p_reach > 0.0f)) break;
            beta = beta.cwiseProduct(Tr) / p_reach;
        } else if (!hit.valid()) {
            const Vec3f Le = sc.env.eval(ray.d);
            const float mis =
                prev_mis ? power_heuristic(prev_pdf, sc.env_sampler.pdf(ray.d)) : 1.0f;
            L += mis * beta.cwiseProduct(Le);
            break;
        } else if (depth >= 1 && !settings.interreflection) {
            break;  // outside, hitting the asset again after a surface vertex: a bounce
        }

        // ---- Surface vertex ----
        if (++depth > settings.max_depth) break;
        const SurfacePoint sp = surface_point(sc, hit);
        const Vec3f wo = -ray.d.normalized();
        const Vec3f ng = sp.ng.dot(wo) >= 0.0f ? sp.ng : Vec3f(-sp.ng);  // wo's side
        Vec3f ns = sp.ns.dot(ng) >= 0.0f ? sp.ns : Vec3f(-sp.ns);
        if (!(ns.dot(wo) > 0.0f)) ns = ng;  // shading normal facing away from the viewer

        VertexBsdf bsdf{sc.kind, LambertBsdf{sp.albedo},
                        PlasticBsdf{sp.albedo, sp.alpha, material.ior},
                        RoughDielectricBsdf{sp.alpha, inside ? 1.0f / material.ior : material.ior},
                        DiffuseExitBsdf{}};
        const bool subsurface = sc.kind == MaterialKind::Subsurface;
        const bool delta = subsurface && bsdf.dielectric.index_matched();
        const bool diffuse_boundary = subsurface && !delta && settings.diffuse_boundary;
        if (diffuse_boundary && inside) {
            bsdf.diffuse_exit = true;
            bsdf.exit.reflectance = sc.exit_reflectance;
        } else if (subsurface && sc.dielectric_albedo) {  // energy compensation, 1 / E(wo)
            bsdf.dielectric.scale =
                1.0f / sc.dielectric_albedo->albedo(ns.dot(wo), sp.alpha, inside);
        }

        // Next-event estimation of the environment, MIS against BSDF sampling. Light reaches
        // an outside vertex by reflection and an inside (exit) vertex by refraction.
        if (!sc.env_black && !delta) {
            const EnvSampler::Sample ls = sc.env_sampler.sample(rng.uniform2());
            const bool through = subsurface && inside;
            if (ls.pdf > 0.0f && ls.radiance.maxCoeff() > 0.0f &&
                consistent_side(ls.wi, ng, ns, through)) {
                const BsdfEval e = bsdf.eval(wo, ls.wi, ns);
                if (e.f_cos.maxCoeff() > 0.0f) {
                    const Ray shadow{offset_ray_origin(sp.p, through ? Vec3f(-ng) : ng), ls.wi,
                                     0.0f, kInf};
                    ++counters.rays;
                    if (!sc.rays.occluded(shadow)) {
                        const float mis = power_heuristic(ls.pdf, e.pdf);
                        L += (mis / ls.pdf) * beta.cwiseProduct(e.f_cos).cwiseProduct(ls.radiance);
                    }
                }
            }
        }

        // BSDF sampling continues the path.
        const Vec2f u = rng.uniform2();
        const float u_lobe = rng.uniform();
        BsdfSample bs = bsdf.sample(wo, ns, u, u_lobe);
        // Entering through the diffuse boundary: the light the dielectric lets in starts the
        // walk cosine-distributed about the inward normal, whatever wo was, so the medium's
        // share of it is the same for every view (slab_albedo.h; as Chiang et al. and Cycles).
        if (diffuse_boundary && !inside && bs.valid() && bs.transmission)
            bs.wi = shading::frame_from_normal<float>(Vec3f(-ns))
                        .to_world(sample_cosine_hemisphere(rng.uniform2()));
        if (!bs.valid() || !consistent_side(bs.wi, ng, ns, bs.transmission)) break;
        beta = beta.cwiseProduct(bs.weight);
        prev_pdf = bs.pdf;
        prev_mis = !bs.delta;
        Vec3f origin;
        if (bs.transmission) {
            // Entering: the medium takes the albedo of the entry point (as Cycles does).
            if (!inside) medium = medium_from_albedo(sp.albedo, material.mfp_mm, material.ior);
            inside = !inside;
            origin = offset_ray_origin(sp.p, Vec3f(-ng));
        } else {
            origin = offset_ray_origin(sp.p, ng);
        }
        ray = Ray{origin, bs.wi, 0.0f, kInf};
        walk_offset = std::max(0.0f, (origin - sp.p).dot(bs.wi));

        if (depth >= settings.rr_start_depth) {
            const float q = std::min(1.0f, beta.maxCoeff());
            if (!(q > 0.0f) || rng.uniform() >= q) break;
            beta /= q;
        }
        if (!(beta.maxCoeff() > 0.0f)) break;
    }
    return L;
}

// One camera sample: one RGB path, or with channel_split one single-channel path per channel
// (see the header's "Noise"), which sum to the same expectation.
Vec3f trace_sample(const SceneData& sc, const Ray& ray, Pcg32& rng, PathStats& counters) {
    if (!(sc.settings.channel_split && sc.kind == MaterialKind::Subsurface))
        return trace_path(sc, ray, rng, counters, Vec3f::Ones());
    Vec3f L = Vec3f::Zero();
    for (int c = 0; c < 3; ++c) L += trace_path(sc, ray, rng, counters, Vec3f::Unit(c));
    return L;
}

// Geometry buffers from the pixel-centre rays (see the header for the channels).
Image render_aovs(const SceneData& sc, const Camera& camera, int64_t* rays) {
    static const std::vector<std::string> kNames = {
        "position.X", "position.Y", "position.Z", "normal_geo.X", "normal_geo.Y", "normal_geo.Z",
        "normal.X",   "normal.Y",   "normal.Z",   "uv.U",         "uv.V",         "albedo.R",
        "albedo.G",   "albedo.B",   "mask.Y",     "depth.Z"};
    Image aov(camera.width, camera.height, int(kNames.size()), 0.0f);
    aov.channel_names = kNames;
    const CameraBasis basis = camera.basis();
    parallel_chunks(camera.height, 1, [&](int64_t, int64_t y0, int64_t y1) {
        for (int64_t y = y0; y < y1; ++y)
            for (int x = 0; x < camera.width; ++x) {
                const Ray ray = camera.generate_ray(basis, float(x) + 0.5f, float(y) + 0.5f);
                const Hit hit = sc.rays.intersect(ray);
                if (!hit.valid()) continue;
                const SurfacePoint sp = surface_point(sc, hit);
                Vec3f ns = sp.ns.dot(ray.d) <= 0.0f ? sp.ns : Vec3f(-sp.ns);
                float* px = aov.at(x, int(y));
                for (int k = 0; k < 3; ++k) {
                    px[0 + k] = sp.p[k];
                    px[3 + k] = sp.ng[k];
                    px[6 + k] = ns[k];
                    px[11 + k] = sp.albedo[k];
                }
                px[9] = sp.uv[0];
                px[10] = sp.uv[1];
                px[14] = 1.0f;
                px[15] = (sp.p - camera.position).dot(basis.forward);
            }
    });
    *rays += int64_t(camera.width) * camera.height;
    return aov;
}

}  // namespace

void validate_settings(const RenderSettings& s) {
    const std::string where = "render settings";
    if (s.spp < 1) fail(where, "spp: expected an integer >= 1, got {}", s.spp);
    if (!(std::isfinite(s.time_limit_s) && s.time_limit_s >= 0.0))
        fail(where, "time_limit_s: expected a finite number >= 0 (0 = none), got {}",
             s.time_limit_s);
    if (s.max_depth < 1) fail(where, "max_depth: expected an integer >= 1, got {}", s.max_depth);
    if (s.rr_start_depth < 1)
        fail(where, "rr_start_depth: expected an integer >= 1, got {}", s.rr_start_depth);
    if (s.max_walk_steps < 1)
        fail(where, "max_walk_steps: expected an integer >= 1, got {}", s.max_walk_steps);
}

struct PathTracer::Impl {
    std::string where;
    SceneData scene;
    Impl(std::string w, const Asset& asset, const EnvMap& env, const RenderSettings& settings)
        : where(std::move(w)), scene(asset, env, settings) {}
};

namespace {
std::string asset_name(const Asset& asset) {
    return asset.source.empty() ? std::string("asset") : asset.source.string();
}
const Asset& checked_asset(const Asset& asset, const EnvMap& env, const RenderSettings& settings) {
    validate_settings(settings);
    const std::string where = asset_name(asset);
    validate_material(asset.material, where + ":material");
    if (asset.mesh.triangles.empty()) fail(where, "mesh: expected at least one triangle, got 0");
    if (env.empty()) fail("environment", "expected a non-empty environment map");
    return asset;
}
}  // namespace

PathTracer::PathTracer(const Asset& asset, const EnvMap& env, const RenderSettings& settings)
    : impl_(std::make_unique<Impl>(asset_name(asset), checked_asset(asset, env, settings), env,
                                   settings)) {
    if (!asset.is_closed()) {
        if (impl_->scene.kind == MaterialKind::Subsurface)
            spdlog::warn("{}: open mesh ({} boundary edges): random walks leak through the holes",
                         impl_->where, asset.report.open_boundary_edges);
        else
            spdlog::info("{}: open mesh ({} boundary edges)", impl_->where,
                         asset.report.open_boundary_edges);
    }
}

PathTracer::~PathTracer() = default;

const RenderSettings& PathTracer::settings() const { return impl_->scene.settings; }

Vec3f PathTracer::radiance(const Ray& ray, uint64_t seed, PathStats* stats) const {
    Pcg32 rng(seed);
    PathStats local;
    const Vec3f L = trace_sample(impl_->scene, ray, rng, stats ? *stats : local);
    return L;
}

PathTraceResult PathTracer::render(const Camera& camera) const {
    const SceneData& sc = impl_->scene;
    const RenderSettings& settings = sc.settings;
    const std::string& where = impl_->where;
    validate_camera(camera, where + " (render camera)");

    const int W = camera.width, H = camera.height;
    PathTraceResult result;
    std::vector<double> sum(size_t(W) * H * 3, 0.0);
    std::atomic<int64_t> rays{0}, nonfinite{0}, truncated{0}, leaked{0};
    const CameraBasis basis = camera.basis();

    std::unique_ptr<Progress> progress;
    if (settings.progress) progress = std::make_unique<Progress>("render", settings.spp);
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };
    int passes = 0;
    for (int s = 0; s < settings.spp; ++s) {
        // One whole pass: sample s of every pixel. Rows are independent chunks; each pixel's
        // sum is touched only by its row's chunk, in sample order.
        parallel_chunks(H, 1, [&](int64_t, int64_t y0, int64_t y1) {
            PathStats counters;
            int64_t bad = 0;
            for (int64_t y = y0; y < y1; ++y)
                for (int x = 0; x < W; ++x) {
                    Pcg32 rng(sample_seed(settings.seed, uint32_t(x), uint32_t(y), uint32_t(s)));
                    const Vec2f j = rng.uniform2();
                    const Ray ray = camera.generate_ray(basis, float(x) + j[0], float(y) + j[1]);
                    const Vec3f L = trace_sample(sc, ray, rng, counters);
                    if (!L.allFinite()) {
                        ++bad;
                        continue;
                    }
                    double* px = sum.data() + (size_t(y) * W + x) * 3;
                    for (int k = 0; k < 3; ++k) px[k] += double(L[k]);
                }
            rays += counters.rays;
            truncated += counters.truncated_walks;
            leaked += counters.leaked_walks;
            nonfinite += bad;
        });
        ++passes;
        if (progress) progress->add(1);
        if (settings.time_limit_s > 0.0) {
            const double t = elapsed();
            if (t + t / passes > settings.time_limit_s) break;  // the next pass would not fit
        }
    }
    result.seconds = elapsed();
    if (progress) progress->finish();

    result.spp_done = passes;
    result.beauty = Image::rgb(W, H);
    const double inv = 1.0 / passes;
    for (size_t i = 0; i < sum.size(); ++i) result.beauty.pixels[i] = float(sum[i] * inv);
    result.paths = int64_t(W) * H * passes;
    result.rays = rays.load();
    result.nonfinite_samples = nonfinite.load();
    result.truncated_walks = truncated.load();
    result.leaked_walks = leaked.load();
    if (settings.aovs) {
        int64_t aov_rays = 0;
        result.aovs = render_aovs(sc, camera, &aov_rays);
        result.rays += aov_rays;
    }
    if (result.nonfinite_samples > 0)
        spdlog::warn("{}: dropped {} non-finite samples", where, result.nonfinite_samples);
    if (result.truncated_walks > 0)
        spdlog::warn(
            "{}: {} random walks ran past the runaway guard of {} scattering events and lost "
            "their light: the medium is far more mean free paths across than a head (check the "
            "asset's units and material.mfp_mm)",
            where, result.truncated_walks, settings.max_walk_steps);
    return result;
}

PathTraceResult render_reference(const Asset& asset, const EnvMap& env, const Camera& camera,
                                 const RenderSettings& settings) {
    return PathTracer(asset, env, settings).render(camera);
}

PathTraceResult render_reference(const SceneDesc& scene, const RenderSettings& settings) {
    const Asset asset = load_scene_asset(scene);
    const EnvMap env = load_scene_environment(scene);
    return render_reference(asset, env, scene.camera, settings);
}

}  // namespace lsf::data
