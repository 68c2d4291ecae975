// Non-neural baseline shaders for `lsf bench time-vs-error` (DESIGN.md section 9): Lambert +
// order-2 SH irradiance, and an analytic skin shader (GGX + pre-integrated Burley diffusion)
// whose few parameters Ceres fits to the training renders.
//
// Both render like the runtime (runtime/shader.cpp), so their PSNRs against the same references
// are comparable: one centre ray per pixel (core/gbuffer.h cast_primary), the shading normal,
// albedo and roughness of model/features.h sample_features (normal map applied, bent towards wo),
// the SkyDome LightSet of the same settings and the per-vertex visibility cache interpolated
// barycentrically. Images are linear RGBA float, A = 1 on pixels whose primary ray hits (the
// mask), every other pixel (0, 0, 0, 0). BaselineRender::ms is the wall time of the frame
// (primary rays + shading, multithreaded on the TBB pool, core/parallel.h); preparation is not
// part of it.
//
// Lambert + SH [1]: Lo = albedo / pi * max(0, E_sh9(n)), E_sh9 the order-2 SH irradiance of the
// whole map; no visibility, no specular.
//
// Analytic skin shader, per channel c:
//   Lo = sum_k V_k (L_k Omega_k) s f_GGX(w_k, wo; alpha) (n . w_k)+                  surface
//      + T_o albedo gain_c [ sum_k Vd_k (L_k Omega_k)_c D(n . w_k, d_c H) + E_res(n)_c ]
//   T_o = (1 - F(n . wo)) / pi, alpha = (roughness x roughness_scale)^2 (core/shading/ggx.h),
//   d_c = scatter_c x mfp_c (the asset's mean free path, mm), H the interpolated per-vertex
//   mean curvature (model/features.h; 1 / radius on a sphere), clamped >= 0 (flat or concave:
//   no pre-integration), and the sum clamped at 0 per channel.
// Diffusion visibility Vd: the cache bit, except that a light below a vertex's horizon counts
// as visible. The cache zeroes those bits (model/visibility.h), but light arriving behind the
// terminator is exactly what pre-integration models: it lands on the neighbours, which D
// integrates over; self-occlusion by the tangent plane is inside D, not in V.
//
// D(cos theta, x) (BurleyDiffusionTable) is Penner's pre-integrated skin [2] with the Burley
// normalized-diffusion profile [3] R(s) ~ (exp(-s/d) + exp(-s/(3d))) / s in place of Penner's
// sum of Gaussians, on a sphere of radius r = 1 / H: the clamped cosine convolved with the
// profile over the rings of points at angle a around the shading point, at chord distance
// s = 2 r sin(a / 2) (the distance the light travels inside), weighted by the ring's area
// 2 pi r^2 sin(a) da. Penner's one-dimensional ring diverges logarithmically with Burley's 1/s
// profile; the sphere's ring area removes the singularity and makes D a normalised zonal
// convolution, so it keeps energy exactly: integral of D over the sphere = pi for every x.
// The profile is scale-invariant, so D depends only on cos theta and x = d H = d / r.
//
// The fit (fit_analytic): residuals log(eps + k Lo) - log(eps + k ref) per channel, k the
// reference's exposure (core/metrics.h metrics_exposure: masked median luminance -> 0.18),
// eps = kAnalyticFitLogEps, under a Huber loss. Log space is robust to HDR (a 1e5 sun and a
// dark cheek weigh alike) and matches the tone-mapped metrics better than linear L2; the Huber
// loss caps the pull of path-tracer fireflies and silhouette mismatches. The parameters are
// fitted as logarithms (positive by construction, scale-free steps) inside the bounds below.
//
// References
//  [1] R. Ramamoorthi, P. Hanrahan, "An Efficient Representation for Irradiance Environment
//      Maps", SIGGRAPH 2001.
//  [2] E. Penner, G. Borshukov, "Pre-Integrated Skin Shading", GPU Pro 2, 2011.
//  [3] P. Christensen, B. Burley, "Approximate Reflectance Profiles for Efficient Subsurface
//      Scattering", Pixar Technical Memo 15-04, 2015.
#pragma once

#include "core/asset.h"
#include "core/camera.h"
#include "core/envmap.h"
#include "model/features.h"
#include "model/prepare.h"
#include "core/image.h"
#include "core/sh.h"
#include "core/skydome.h"
#include "model/visibility.h"
#include "datasets-synthetic/dataset.h"

#include <ceres/cubic_interpolation.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace lsf {
class RayScene;
}

namespace lsf::bench {

// ---- pre-integrated Burley diffusion ------------------------------------------------------

// D(c, x), c = n . w in [-1, 1], x = d H >= 0, tabulated once on kRows x kCols nodes and read
// with ceres::BiCubicInterpolator (Catmull-Rom), so eval runs on double and on ceres::Jet.
// Rows: t = x / (1 + x) in [0, 1] (t = 0 flat: D = max(0, c) exactly; t = 1 the r -> 0
// limit); columns: c in [-1, 1], c = 0 a node (the flat row's kink). Known values:
// D(c, 0) = max(0, c); integral_{-1}^{1} D(c, x) dc = 1/2 for every x (the clamped cosine's).
// The interpolant can dip ~1e-3 below 0 next to the kink; callers clamp their sums, not D.
class BurleyDiffusionTable {
public:
    static constexpr int kRows = 65;
    static constexpr int kCols = 129;

    static const BurleyDiffusionTable& get();  // built on first use (~0.1 s), thread-safe

    template <typename T>
    T eval(const T& cos_theta, const T& x) const {
        T f;
        interpolator_.Evaluate(row_coordinate(x), col_coordinate(cos_theta), &f);
        return f;
    }
    // Grid coordinates of the interpolator (row in [0, kRows - 1], column in [0, kCols - 1]).
    template <typename T>
    static T row_coordinate(const T& x) {
        const T xp = x > T(0) ? x : T(0);
        return xp / (T(1) + xp) * T(kRows - 1);
    }
    template <typename T>
    static T col_coordinate(const T& cos_theta) {
        const T c = cos_theta < T(-1) ? T(-1) : (cos_theta > T(1) ? T(1) : cos_theta);
        return (c + T(1)) * T(0.5 * (kCols - 1));
    }
    // The interpolator's Catmull-Rom weights along one axis at grid coordinate u: nodes idx[j]
    // (clamped to [0, n - 1] as ceres::Grid2D does) with weights w[j]. eval = sum over the 4 x 4
    // row and column nodes of w_row w_col node(row, col); the fast paths use it to sum over the
    // lights before interpolating (exact: the interpolant is linear in the node values).
    static void spline_weights(double u, int n, int idx[4], double w[4]);
    double node(int row, int col) const { return data_[size_t(row) * kCols + size_t(col)]; }
    // The slow reference of a node: the quadrature behind the table, at any x.
    static double integrate(double cos_theta, double x);

    BurleyDiffusionTable(const BurleyDiffusionTable&) = delete;
    BurleyDiffusionTable& operator=(const BurleyDiffusionTable&) = delete;

private:
    BurleyDiffusionTable();
    std::vector<double> data_;  // row-major kRows x kCols
    ceres::Grid2D<double, 1> grid_;
    ceres::BiCubicInterpolator<ceres::Grid2D<double, 1>> interpolator_;
};

// ---- prepared state -------------------------------------------------------------------------

// Per asset, not part of the timed frame. Copies share the prepared state.
struct BaselineAsset {
    // model/prepare.h's preparation with the baselines' settings: the scene, the visibility
    // cache (N = the SkyDome's candidates) and the per-vertex curvature and shading inputs.
    std::shared_ptr<const ModelAsset> prepared;
    double prepare_ms = 0;
};
// Throws lsf::Error for a null asset or one without triangles.
BaselineAsset prepare_baseline_asset(std::shared_ptr<const Asset> asset, int candidates = 800);

// Per HDRI, not part of the timed frame.
struct BaselineEnvironment {
    LightSet lights;  // SkyDome lights + residual SH (core/skydome.h), as the runtime builds them
    SH9d sh;          // order-2 SH projection of the whole map (rotation and scale applied)
    double prepare_ms = 0;
};
BaselineEnvironment prepare_baseline_environment(const EnvMap& env, const SkyDomeSettings& s = {});

struct BaselineRender {
    Image image;  // linear RGBA float, A = mask
    double ms = 0;
    int64_t samples = 0;  // masked pixels shaded
};

// Lambert + order-2 SH irradiance. Throws lsf::Error for an invalid camera.
BaselineRender render_lambert_sh(const BaselineAsset& asset, const BaselineEnvironment& env,
                                 const Camera& camera);

// ---- analytic shader ------------------------------------------------------------------------

struct AnalyticParams {
    double specular = 1;         // s, multiplies the GGX lobe
    double roughness_scale = 1;  // multiplies the asset's roughness (before squaring)
    std::array<double, 3> scatter = {1, 1, 1};  // d_c = scatter_c x mfp_mm_c (dimensionless)
    std::array<double, 3> gain = {1, 1, 1};     // multiplies the diffusion term per channel

    // Throws lsf::Error(where, "<field> ...") unless every value is finite, roughness_scale > 0
    // and the others >= 0.
    void validate(const std::string& where = "AnalyticParams") const;
    nlohmann::json to_json() const;  // {"specular", "roughness_scale", "scatter", "gain"}
    // Missing fields keep the defaults; unknown fields or non-positive values throw lsf::Error.
    static AnalyticParams from_json(const nlohmann::json& j,
                                    const std::string& where = "AnalyticParams");
};

// Parameter bounds of the fit (inclusive), each [lo, hi] with lo > 0.
struct AnalyticBounds {
    static constexpr double kSpecular[2] = {1e-3, 20.0};
    static constexpr double kRoughnessScale[2] = {0.25, 4.0};  // the fit's tabulated range
    static constexpr double kScatter[2] = {1e-3, 30.0};
    static constexpr double kGain[2] = {1e-2, 20.0};
};

struct AnalyticRenderOptions {
    // Evaluate D per light with the bicubic interpolator instead of summing the lights onto the
    // table's nodes first (the slow, obviously correct reference; same image to rounding).
    bool reference = false;
};

// Throws lsf::Error for an invalid camera, or prepared state of another candidate count.
BaselineRender render_analytic(const BaselineAsset& asset, const BaselineEnvironment& env,
                               const Camera& camera, const AnalyticParams& params,
                               const AnalyticRenderOptions& options);
inline BaselineRender render_analytic(const BaselineAsset& asset, const BaselineEnvironment& env,
                                      const Camera& camera, const AnalyticParams& params) {
    return render_analytic(asset, env, camera, params, {});
}

// ---- fit ------------------------------------------------------------------------------------

inline constexpr double kAnalyticFitLogEps = 0.01;  // in exposed units (mid-grey = 0.18)
inline constexpr double kAnalyticFitHuber = 0.3;    // Huber delta on a pixel's 3 log residuals

struct AnalyticFitOptions {
    int pixels = 20000;  // masked pixels sampled (uniformly, without replacement) over all images
    int max_iterations = 50;
    uint64_t seed = 1;
    bool progress = false;  // log every iteration (spdlog info)
    AnalyticParams initial;
    SkyDomeSettings skydome;  // as the neural runtime's (its candidates build the caches)
};

struct AnalyticFit {
    AnalyticParams params;
    double initial_cost = 0, final_cost = 0;  // Ceres cost: 1/2 sum of Huber(|r|^2) over pixels
    int pixels = 0, iterations = 0;
    double seconds = 0;        // whole call (loading, preparing, sampling, solving)
    double solve_seconds = 0;  // Ceres alone
    std::string report;        // ceres::Solver::Summary::BriefReport()
    nlohmann::json to_json() const;
};

// Fits to dataset images (reference EXRs; assets, HDRIs with their rotation, and cameras from
// the dataset). Pixels: primary hit, all four neighbours hit too (no silhouette pixels, whose
// path-traced values mix the background), finite reference. Throws lsf::Error naming the
// problem for no images, no usable pixels, or unreadable files.
AnalyticFit fit_analytic(const data::Dataset& d,
                         const std::vector<const data::DatasetImage*>& images,
                         const AnalyticFitOptions& o = {});

// The same on prepared frames (what the dataset overload delegates to; tests call it).
struct AnalyticFitFrame {
    const BaselineAsset* asset = nullptr;
    const BaselineEnvironment* env = nullptr;
    Camera camera;
    const Image* reference = nullptr;  // linear RGB(A), camera.width x camera.height
    std::string name;                  // for error messages
};
AnalyticFit fit_analytic(std::span<const AnalyticFitFrame> frames,
                         const AnalyticFitOptions& o = {});

// The fit's cost at `params` without solving (same pixels as fit_analytic with the same
// options), so a test can check the fit's model against render_analytic.
double analytic_fit_cost(std::span<const AnalyticFitFrame> frames, const AnalyticParams& params,
                         const AnalyticFitOptions& o = {});

}  // namespace lsf::bench
