// The reference path tracer (DESIGN.md section 6): the ground truth every error figure in the
// project is measured against.
//
// Method. Unidirectional path tracing of one asset (one closed mesh, one material) lit by an
// environment map, every ray through Embree (core/raycast.h):
//   - environment importance sampling (core/distribution.h, luminance x sin theta) at every
//     non-delta surface vertex, combined with BSDF sampling by MIS with the power heuristic;
//   - materials (core/asset.h Material.type; BSDF math from core/shading via bsdfs.h):
//       lambert  albedo / pi;
//       ggx      GGX specular with the dielectric Fresnel of `ior` over a (1 - F) Lambert base;
//       skin,    a rough dielectric boundary (GGX, alpha = roughness^2, `ior`) over a
//       jade     homogeneous medium filling the closed mesh (random-walk subsurface scattering,
//                see below); the boundary's single-scattering energy loss is compensated
//                (dielectric_albedo.h; RenderSettings::energy_compensation);
//   - Russian roulette after `rr_start_depth` surface bounces (and inside long random walks),
//     survival probability = max throughput channel (capped at 1), so a white furnace is
//     never roulette-killed;
//   - the environment is also seen directly by camera rays that miss the asset (background).
//
// Random walk (skin / jade). Light that the rough dielectric lets in starts a walk in the
// medium of medium.h with a cosine-distributed direction about the inward normal (a diffuse
// entry, as Chiang et al. 2016 and Cycles' random walk; the view direction and the roughness
// then change only how much light gets in, never what the medium does with it): sigma_t =
// 1 / mfp per channel, single-scattering albedo from the albedo by the walk's own inversion
// (slab_albedo.h), isotropic phase. The albedo (map x material albedo) is looked up at the
// entry point and kept for the whole walk, as Cycles does. So a thick slab under a uniform
// white environment shows E_spec(wo) + (1 - E_spec(wo)) A for every view: the albedo map is
// the colour the surface shows (OpenPBR, Blender 4). Free-flight distances are sampled from one
// channel chosen with probability proportional to the path throughput, and weighted by the
// one-sample (balance-heuristic) MIS density over the three channels ("spectral MIS",
// Chiang et al. 2016; Wilkie et al. 2014's hero-wavelength idea for RGB). A flight that
// reaches the boundary meets a diffuse exit (bsdfs.h DiffuseExitBsdf): it reflects back into
// the medium with the internal diffuse Fresnel reflectance F_dr(ior) (0.53 at 1.4, total
// internal reflection included), else it leaves with a cosine-distributed direction. The rough
// dielectric is kept at the entry (where the camera-side direction is fixed and the specular
// reflection lives); seen from inside, the walk's direction is near-isotropic and a glossy
// exit lobe turns a small bright light into rare huge samples (RenderSettings::diffuse_boundary
// = false restores the refracted entry and the glossy exit, for comparison; the albedo
// inversion assumes the diffuse boundary). Exit points do next-event estimation of the
// environment through the boundary (MIS with the exit sampling), which is what makes back-lit
// ears converge. A walk ends by absorption (Russian roulette on its throughput after 16
// scattering events, unbiased), or at the boundary; a non-absorbing walk runs until it leaves,
// so the white furnace is exact at any mean free path. A walk that escapes through a hole of
// an open mesh leaks to the environment (counted).
//
// Vertices. Shading normals come from the vertex normals and the normal map (OpenGL
// convention, green flipped for DirectX maps); a sampled direction must lie on the correct side
// of both the shading and the geometric normal (reflection above, refraction below), otherwise
// the path ends (no light leaks through facets). Inside / outside is path state (toggled by
// refraction), so inverted triangle winding does not matter. The radiance scaling of
// refraction cancels along every contributing path (see bsdfs.h).
//
// Determinism. Sample s of pixel (x, y) uses Pcg32(sample_seed(seed, x, y, s)); pixel sums are
// accumulated per pixel in sample order in double. The image is bit-identical for the same
// (scene, settings, seed) at any thread count. Rendering proceeds in whole passes of one
// sample per pixel; `time_limit_s` stops after the last pass that fits (at least one), so every
// pixel has the same spp and the image is unbiased for that spp.
//
// Noise. A spectral-MIS walk concentrates its throughput in one channel within a few
// scattering events (in skin the red flight lengths are 2-5x the green and blue ones), so one
// path carries mostly one colour at up to ~3x weight: coloured speckle at low spp.
// RenderSettings::channel_split instead traces each camera sample as three paths that start
// with the throughput of a single channel (beta = e_c); the spectral MIS then reduces to an
// exact grey walk per channel, and the three add up to the RGB sample (same expectation).
// It is no better per second than one spectral-MIS path (bench/RESULTS.md, "Reference path
// tracer"), so it is off by default. The diffuse exit is what matters there: with the glossy
// exit the convergence stalls; with it, PSNR rises ~3 dB per doubling of spp, as it must.
//
// Robustness. A sample with a non-finite value is dropped (counted in nonfinite_samples and
// contributes 0); the output never holds NaN or Inf. Open meshes render with a warning that
// counts their boundary edges.
//
// AOVs (RenderSettings::aovs): from the ray through the pixel centre, one hit, no jitter, in
// named channels: position.X/Y/Z (world, m), normal_geo.X/Y/Z (geometric, as wound),
// normal.X/Y/Z (shading, with the normal map, facing the camera), uv.U/V, albedo.R/G/B
// (linear, map x material), mask.Y (1 = the centre ray hits the asset), depth.Z (view depth
// along the camera's forward axis, m). Background pixels hold 0 in every channel.
#pragma once

#include "core/asset.h"
#include "core/camera.h"
#include "core/envmap.h"
#include "core/image.h"

#include <cstdint>
#include <memory>
#include <string>

namespace lsf {
struct SceneDesc;
}

namespace lsf::data {

struct RenderSettings {
    int spp = 64;             // samples per pixel (the target; >= 1)
    uint64_t seed = 0;        // image seed (same seed -> same image)
    double time_limit_s = 0;  // > 0: stop after the last whole pass that fits (>= 1 pass)
    int max_depth = 64;       // surface vertices per path (medium scattering not counted)
    int rr_start_depth = 4;   // Russian roulette from this surface vertex on
    // Runaway guard: medium scattering events per path before it is dropped (counted in
    // truncated_walks, warned). No physical scene reaches it: a non-absorbing walk in a 0.1 m
    // sphere of skin's 0.68 mm blue mean free path needs ~(100 / 0.68)^2 ~ 2e4 events to cross.
    // An asset in the wrong units (a head 250 m tall) would otherwise never finish.
    int max_walk_steps = 1 << 24;
    bool energy_compensation = true;  // rough dielectric scaled by 1 / E(wo) (dielectric_albedo.h)
    // Subsurface materials: trace each camera sample as three single-channel paths (see
    // "Noise" above) instead of one spectral-MIS path. Same expectation, less colour noise.
    bool channel_split = false;
    // Subsurface: the walk enters with a cosine-distributed direction and the boundary seen from
    // inside is a diffuse exit (bsdfs.h DiffuseExitBsdf); false: the rough dielectric refracts
    // both ways (a diagnostic: the albedo inversion assumes the diffuse boundary). See "Random
    // walk" above.
    bool diffuse_boundary = true;
    // false: a path ends when a ray leaving a surface vertex (a reflection, or light leaving the
    // medium) hits the asset again, so the image holds no light bounced between surfaces: what
    // interreflection adds is the default image minus this one (a diagnostic; the light inside
    // the medium, its internal reflections included, is unchanged).
    bool interreflection = true;
    bool aovs = false;     // also produce PathTraceResult::aovs
    bool progress = true;  // progress bar on stderr (lsf::Progress rules)
};

// Throws lsf::Error("render settings", ...) naming the bad field.
void validate_settings(const RenderSettings& settings);

struct PathTraceResult {
    Image beauty;  // RGB linear radiance, mean over spp_done samples per pixel
    Image aovs;    // named channels (see the header comment); empty unless settings.aovs
    int spp_done = 0;
    double seconds = 0.0;           // wall time of the sample passes
    int64_t paths = 0;              // camera paths traced (= pixels x spp_done)
    int64_t rays = 0;               // Embree queries (closest hit + occlusion)
    int64_t nonfinite_samples = 0;  // dropped samples
    int64_t truncated_walks = 0;    // paths dropped by the max_walk_steps runaway guard
    int64_t leaked_walks = 0;       // random walks that escaped through a hole
    double paths_per_second() const { return seconds > 0 ? double(paths) / seconds : 0.0; }
    double rays_per_second() const { return seconds > 0 ? double(rays) / seconds : 0.0; }
};

// Per-path event counts (summed over a render in PathTraceResult).
struct PathStats {
    int64_t rays = 0;
    int64_t truncated_walks = 0;
    int64_t leaked_walks = 0;
};

// The prepared scene: Embree BVH over the mesh, environment sampler, material. Build once,
// then render any number of cameras or trace single paths; const methods are thread-safe.
// `asset` and `env` must outlive the PathTracer. Throws lsf::Error for bad settings, an empty
// mesh or environment, or a material that fails validate_material (core/scene.h).
class PathTracer {
public:
    PathTracer(const Asset& asset, const EnvMap& env, const RenderSettings& settings);
    ~PathTracer();
    PathTracer(const PathTracer&) = delete;
    PathTracer& operator=(const PathTracer&) = delete;

    // One path sample of the radiance arriving at ray.o from direction -ray.d (ray.d unit),
    // with all random numbers from Pcg32(seed); event counts are added to *stats. May be
    // non-finite only if the scene is broken; render() drops such samples.
    Vec3f radiance(const Ray& ray, uint64_t seed, PathStats* stats = nullptr) const;

    // The image through `camera` with the settings given at construction.
    PathTraceResult render(const Camera& camera) const;

    const RenderSettings& settings() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Renders `asset` lit by `env` through `camera` (a PathTracer built and used once).
PathTraceResult render_reference(const Asset& asset, const EnvMap& env, const Camera& camera,
                                 const RenderSettings& settings);

// Loads the scene's asset and environment (core/scene.h) and renders through its camera.
PathTraceResult render_reference(const SceneDesc& scene, const RenderSettings& settings);

}  // namespace lsf::data
