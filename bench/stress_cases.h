// Numerical stress cases (DESIGN.md section 9 "Stability", issue 7): the inputs and the checks
// shared by `lsf bench stress` (every case, full size) and the tests in tests/stress/ (the fast
// cases on small inputs), so both judge a case by the same figures and tolerances.
//
// Inputs:
//   - HDRIs (hdri_cases): a map spanning 1e-8 .. 1e8, a sun 1e6 x the sky, all black, NaN /
//     +-Inf / negative pixels, the sun and the range stored as half (they overflow) and as
//     Radiance .hdr, 1 x 1 and 1-pixel-wide maps, constant 1e-8 and 1e8 maps, float-max pixels,
//     one 1e8 pixel in black, and the unusable all-NaN / all-+Inf maps. Each reaches the
//     renderers the way a user's file does: written to disk in its storage type and read back
//     by EnvMap::load (core/image.h's bad pixel policy applies).
//   - Meshes (mesh_cases): degenerate triangles, a NaN vertex, non-finite normals / UVs /
//     tangents, an open hemisphere, non-manifold fins and doubled triangles, nothing usable.
//   - Cameras (grazing_plane_camera, silhouette_camera, inside_camera) and materials
//     (material_cases: roughness 0, albedo 0 and 1, ior 1 and 3).
//
// Checks (each returns the figures the bench prints and the tests assert):
//   - check_light_set: every light finite with a unit direction and L Omega >= 0, residual
//     finite; explicit + residual + clipped energy = the map's integral (EnvMap::energy);
//   - lambert_probe: the reference path tracer's radiance leaving an albedo-1 Lambert sphere,
//     averaged over uniformly distributed surface normals. For a convex Lambert surface
//     L_o(n) = E(n) / pi and the mean of max(0, n . w) over n is 1/4, so the mean is
//     integral(L) / (4 pi), the map's mean radiance, for ANY environment: a furnace that holds
//     for every stressed map;
//   - runtime_check: finite, no zeroed samples, render(k x HDRI) = k x render(HDRI).
#pragma once

#include "core/asset.h"
#include "core/camera.h"
#include "core/envmap.h"
#include "core/image.h"
#include "core/skydome.h"
#include "lsf/shader.h"

#include <filesystem>
#include <string>
#include <vector>

namespace lsf::data {
struct Dataset;
}

namespace lsf::stress {

// Explicit + residual + clipped energy vs the map's double integral: each light's L Omega and
// each residual coefficient is stored as float (6e-8 relative), summed in double.
inline constexpr double kSkyDomeEnergyRelTol = 1e-6;
// |unit direction| - 1 after the float cast of a normalised double direction.
inline constexpr double kUnitTol = 1e-5;
// Lambert probe: the mean must lie within this many standard errors of the expected value...
inline constexpr double kProbeSigmas = 5.0;
// ... plus this relative floor: float arithmetic along a path, and the tessellated sphere's
// interpolated normals (the smooth normal at the hit differs from the exact one by ~1e-3 rad).
inline constexpr double kProbeRelFloor = 2e-3;

enum class Storage { Memory, ExrFloat, ExrHalf, Hdr };
const char* storage_name(Storage s);

struct HdriCase {
    std::string name;
    std::string description;
    Image image;  // the pixels as stored (NaN / Inf / negative values kept)
    Storage storage = Storage::ExrFloat;
    bool unusable = false;  // the loader must reject it with a clear error
};

// Every HDRI case with its main maps at width x height (>= 8 x 4); the size cases (1 x 1,
// 1 x 16) keep their own size.
std::vector<HdriCase> hdri_cases(int width, int height);
HdriCase hdri_case(const std::string& name, int width, int height);  // throws for unknown names
// The sky with a 0.53 degree sun of sun_ratio x its radiance at 30 degrees elevation.
Image sun_sky_image(int width, int height, float sun_ratio);

// Writes the case into `dir` in its storage (Memory: no file) and loads it as every renderer
// does. Throws what EnvMap::load throws.
EnvMap load_hdri_case(const HdriCase& c, const std::filesystem::path& dir,
                      ImageLoadReport* report = nullptr);

struct LightSetCheck {
    bool finite = true;   // directions unit, L Omega finite >= 0, solid angles > 0, SH finite
    std::string problem;  // the first violation, for messages
    Vec3d map_energy = Vec3d::Zero();  // EnvMap::energy()
    Vec3d light_energy = Vec3d::Zero();
    Vec3d residual_energy = Vec3d::Zero();
    double clipped_fraction = 0.0;
    // |lum(lights + residual) + clipped - lum(map)| / lum(map) (0 for a black map, whose
    // lights and residual must then be exactly 0).
    double energy_rel_error = 0.0;
    bool energy_ok() const { return energy_rel_error <= kSkyDomeEnergyRelTol; }
    bool ok() const { return finite && energy_ok(); }
};
LightSetCheck check_light_set(const EnvMap& env, const LightSet& lights);

// Runtime scale equivariance render(k x HDRI) = k x render(HDRI): per pixel within
// kScaleRelTol of the pixel plus kScaleRelTol x kScaleFloor of the brightest pixel (a pixel
// that is a near-cancellation, e.g. the residual SH near its clamp, carries the rounding of
// the image's largest terms).
inline constexpr double kScaleRelTol = 1e-5;
inline constexpr double kScaleFloor = 1e-2;

struct ProbeResult {
    Vec3d mean = Vec3d::Zero();
    Vec3d standard_error = Vec3d::Zero();
    Vec3d expected = Vec3d::Zero();  // env.energy() / (4 pi)
    int64_t samples = 0;
    int64_t nonfinite = 0;
    // max over channels of |mean - expected| / (kProbeSigmas SE + kProbeRelFloor expected);
    // <= 1 passes.
    double worst_ratio = 0.0;
    bool ok() const { return nonfinite == 0 && worst_ratio <= 1.0; }
};
// Against eval_energy(env) / (4 pi): the path tracer sees EnvMap::eval, bilinear between pixel
// centres, whose integral differs from the pixel sum EnvMap::energy() where the map varies
// fast (the reconstruction gap the bench reports).
ProbeResult lambert_probe(const EnvMap& env, int samples, uint64_t seed = 1);
// Integral over the sphere of EnvMap::eval (RGB), by the midpoint rule on an s x s sub-grid of
// every pixel with s even, so the sub-cells never straddle a pixel centre (where the bilinear
// interpolant has its kinks) and the rule is exact for it up to the sin(theta) weight (< 1e-4).
Vec3d eval_energy(const EnvMap& env);
// The same probe over any material on the probe sphere (radius 0.1 m), against `expected`.
ProbeResult surface_probe(const Material& material, const EnvMap& env, const Vec3d& expected,
                          int samples, uint64_t seed = 1);

// One render's robustness figures.
struct RenderCheck {
    bool finite = true;             // every output value finite
    int64_t nonfinite_samples = 0;  // samples the renderer dropped or zeroed: a silent loss
    int64_t shaded = 0;             // pixels that saw the asset
    Vec3d mean = Vec3d::Zero();     // of the RGB image over all pixels
    double max_value = 0.0;
    double seconds = 0.0;
    // Runtime only: max over pixels of |render(k env) / k - render(env)| / tolerance (<= 1
    // passes), and the k used (0: not measured).
    double scale_error_ratio = 0.0;
    float scale_k = 0.0f;
    bool ok() const { return finite && nonfinite_samples == 0 && scale_error_ratio <= 1.0; }
};
RenderCheck path_tracer_check(const Asset& asset, const EnvMap& env, const Camera& camera, int spp,
                              uint64_t seed = 1);
// With `scale_check`, also renders env x k (k = 1e4, or 1e-4 when that would exceed
// kMaxImageValue) and measures the equivariance.
RenderCheck runtime_check(const Shader& shader, const PreparedAsset& asset, const EnvMap& env,
                          const Camera& camera, bool scale_check = true);
RenderCheck runtime_check(const Shader& shader, const Asset& asset, const EnvMap& env,
                          const Camera& camera, bool scale_check = true);
// The asset a mesh case renders with: finalized, skin material (unless given).
Asset mesh_asset(const Mesh& mesh, const std::string& name, const Material& material = {});
// A sphere asset of `material` (the probe sphere, finalized).
Asset sphere_asset(const Material& material = {});
// The front camera on the sphere (0.5 m away, 30 degrees).
Camera front_camera(int size);

// ---- meshes, cameras, materials -----------------------------------------------------------

struct MeshCase {
    std::string name;
    std::string description;
    Mesh mesh;              // raw, not finalized (finalize_mesh is part of the case)
    bool unusable = false;  // no triangle survives: renderers must refuse with a clear error
};
std::vector<MeshCase> mesh_cases();
// The clean icosphere (radius 0.1 m, 3 subdivisions) the degenerate case is built from.
Mesh stress_sphere();

// The plane y = 0, 4 m x 4 m (open), finalized, for the grazing camera.
Asset stress_plane(const Material& material = {});
// A camera 1 mm above the plane y = 0 looking along it at `angle_deg` below the horizon.
Camera grazing_plane_camera(int size, float angle_deg = 0.05f);
// A camera whose image is a narrow strip across the sphere's silhouette (radius r at the
// origin): most pixels see it at grazing incidence.
Camera silhouette_camera(int size, float radius = 0.1f);
// A camera inside the sphere: every primary ray hits its back side.
Camera inside_camera(int size);

struct MaterialCase {
    std::string name;
    Material material;
};
std::vector<MaterialCase> material_cases();

// The white furnace (a uniform unit environment) of a material case, by surface_probe: a
// non-absorbing surface or medium (albedo-1 lambert, skin, jade) returns exactly 1, an albedo-0
// lambert exactly 0, any other at most 1. The probe uses the case's own mean free paths: a
// non-absorbing walk at skin's 0.68 mm in the 0.1 m probe sphere runs until it leaves.
enum class FurnaceExpectation { One, Zero, AtMostOne };
FurnaceExpectation furnace_expectation(const Material& m);
// Whether `p` meets `e` (the bound uses the same sigmas and floor as the exact values).
bool furnace_ok(const ProbeResult& p, FurnaceExpectation e);

// ---- training -----------------------------------------------------------------------------

// `steps` trainer steps on `dataset` at lr_factor x the default learning rate (constant
// schedule, no warmup, so every step is at the full rate), then: every model parameter, every
// tensor of the written checkpoint (parameters and optimizer moments) and every tensor of the
// exported .lsfw must be finite. Files go to run_dir (checkpoint) and run_dir/model.lsfw.
struct TrainingCheck {
    bool weights_finite = true, checkpoint_finite = true, export_finite = true;
    std::string problem;                   // the first non-finite tensor
    int64_t steps = 0, skipped_steps = 0;  // skipped by the optimizer's non-finite guard
    double lr = 0.0;
    double max_abs_weight = 0.0;
    double last_loss = 0.0;  // mean training loss of the last metrics row
    bool ok() const { return weights_finite && checkpoint_finite && export_finite; }
};
TrainingCheck huge_lr_training(const data::Dataset& dataset, int steps,
                               const std::filesystem::path& run_dir, double lr_factor = 1000.0);

bool all_finite(const Image& image);

}  // namespace lsf::stress
