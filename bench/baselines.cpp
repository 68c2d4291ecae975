#include "bench/baselines.h"

#include "core/clock.h"
#include "core/error.h"
#include "core/gbuffer.h"
#include "core/metrics.h"
#include "core/parallel.h"
#include "core/raycast.h"
#include "core/shading/fresnel.h"
#include "core/shading/ggx.h"

#include <ceres/ceres.h>
#include <spdlog/spdlog.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <cmath>
#include <map>
#include <random>

namespace lsf::bench {

using json = nlohmann::json;

namespace {

constexpr int kRows = BurleyDiffusionTable::kRows;
constexpr int kCols = BurleyDiffusionTable::kCols;

// Simpson intervals of the table's quadrature over u, a = pi u^2 (nodes crowd towards a = 0,
// where the profile of a nearly flat row lives: its width is ~3 d / r radians).
constexpr int kQuadratureIntervals = 1024;

// Ring average of the clamped cosine: the mean over phi of max(0, a + b cos phi), b >= 0.
double ring_clamped_cosine(double a, double b) {
    if (a >= b) return a;
    if (a <= -b) return 0.0;
    return (a * std::acos(-a / b) + std::sqrt(b * b - a * a)) * kInvPi;
}

// D(cos theta) for rho = r / d (0: the r -> 0 limit), by Simpson over u in [0, 1].
double integrate_rho(double cos_theta, double rho) {
    const double c = std::clamp(cos_theta, -1.0, 1.0);
    const double s = std::sqrt(std::max(0.0, 1.0 - c * c));
    double num = 0.0, den = 0.0;
    for (int i = 0; i <= kQuadratureIntervals; ++i) {
        const double u = double(i) / kQuadratureIntervals;
        const double a = kPi * u * u;
        const double simpson = (i == 0 || i == kQuadratureIntervals) ? 1.0 : (i % 2 ? 4.0 : 2.0);
        // R(s) ring area: (exp(-s/d) + exp(-s/3d)) / s * sin(a), s = 2 r sin(a/2), so the 1/s
        // cancels against sin(a) = 2 sin(a/2) cos(a/2).
        const double sd = 2.0 * rho * std::sin(0.5 * a);
        const double w = (std::exp(-sd) + std::exp(-sd / 3.0)) * std::cos(0.5 * a) * u * simpson;
        num += w * ring_clamped_cosine(std::cos(a) * c, std::sin(a) * s);
        den += w;
    }
    return den > 0.0 ? num / den : std::max(0.0, c);
}

double table_row_x(int row) {
    const double t = double(row) / (kRows - 1);
    return t >= 1.0 ? std::numeric_limits<double>::infinity() : t / (1.0 - t);
}

}  // namespace

// ---- BurleyDiffusionTable ---------------------------------------------------------------------

double BurleyDiffusionTable::integrate(double cos_theta, double x) {
    if (!(x > 0.0)) return std::max(0.0, std::clamp(cos_theta, -1.0, 1.0));
    return integrate_rho(cos_theta, std::isinf(x) ? 0.0 : 1.0 / x);
}

BurleyDiffusionTable::BurleyDiffusionTable()
    : data_(size_t(kRows) * kCols), grid_(data_.data(), 0, kRows, 0, kCols), interpolator_(grid_) {
    parallel_for(0, kRows, 1, [&](int64_t row) {
        const double x = table_row_x(int(row));
        for (int col = 0; col < kCols; ++col) {
            const double c = -1.0 + 2.0 * double(col) / (kCols - 1);
            data_[size_t(row) * kCols + size_t(col)] = integrate(c, x);
        }
    });
}

const BurleyDiffusionTable& BurleyDiffusionTable::get() {
    static const BurleyDiffusionTable table;
    return table;
}

void BurleyDiffusionTable::spline_weights(double u, int n, int idx[4], double w[4]) {
    // ceres::CubicHermiteSpline as weights of p0..p3 (Catmull-Rom on nodes floor(u) - 1 .. + 2).
    const int i0 = int(std::floor(u));
    const double x = u - i0;
    const double x2 = x * x, x3 = x2 * x;
    w[0] = 0.5 * (-x3 + 2.0 * x2 - x);
    w[1] = 0.5 * (3.0 * x3 - 5.0 * x2 + 2.0);
    w[2] = 0.5 * (-3.0 * x3 + 4.0 * x2 + x);
    w[3] = 0.5 * (x3 - x2);
    for (int j = 0; j < 4; ++j) idx[j] = std::clamp(i0 - 1 + j, 0, n - 1);
}

// ---- prepared state -----------------------------------------------------------------------------

BaselineAsset prepare_baseline_asset(std::shared_ptr<const Asset> asset, int candidates) {
    const auto t0 = Clock::now();
    // Only the curvature and the shading inputs are read back; the other columns stay off.
    AssetPrepareSettings settings;
    settings.candidates = candidates;
    settings.features.thickness = false;
    settings.features.visibility = false;
    BaselineAsset out;
    out.prepared = prepare_model_asset(std::move(asset), settings);
    out.prepare_ms = ms_since(t0);
    return out;
}

BaselineEnvironment prepare_baseline_environment(const EnvMap& env, const SkyDomeSettings& s) {
    const auto t0 = Clock::now();
    BaselineEnvironment out;
    out.lights = build_skydome(env, s);
    out.sh = sh_project_double(env);
    out.prepare_ms = ms_since(t0);
    return out;
}

// ---- per-sample shading inputs
// --------------------------------------------------------------------

namespace {

void check_asset(const BaselineAsset& A, const char* who) {
    if (!A.prepared) fail(who, "the asset is not prepared (use prepare_baseline_asset)");
}

struct SampleShading {
    Vec3f n, wo, albedo;
    float roughness = 0, ior = 1.4f;
    float H = 0;  // mean curvature (1/m), interpolated
    float cos_o = 0;
};

// The runtime's shading inputs of a sample (model/features.h), plus the raw curvature.
SampleShading sample_shading(const BaselineAsset& A, const GBufferSample& g,
                             std::vector<float>& row) {
    const AssetFeatures& F = A.prepared->features;
    row.resize(size_t(F.layout.count));
    sample_features(F, *A.prepared->asset, g.tri, g.bary, g.wo, row.data(), g.footprint_m);
    const ShadeGeometry<float> geo = shade_geometry_from_row(F.layout, row.data());
    SampleShading s;
    s.n = geo.n;
    s.wo = geo.wo;
    s.albedo = geo.albedo;
    s.roughness = geo.roughness;
    s.ior = geo.ior;
    s.cos_o = s.n.dot(s.wo);
    const Vec3i& t = A.prepared->asset->mesh.triangles[size_t(g.tri)];
    for (int c = 0; c < 3; ++c) s.H += g.bary[c] * F.curvature[size_t(t[c])];
    return s;
}

// Visibility of a light for the surface term (the interpolated cache bits, as the runtime) and
// for the diffusion term (below a vertex's horizon counts as visible; see the header).
void light_visibility(const VisibilityCache& cache, const Vec3i& tri, const Vec3f& bary, int cand,
                      const Vec3f& w, float* Vs, float* Vd) {
    float vs = 0.0f, vd = 0.0f;
    for (int c = 0; c < 3; ++c) {
        const bool bit = cache.visible(tri[c], cand);
        vs += bit ? bary[c] : 0.0f;
        vd += (bit || cache.normals()[size_t(tri[c])].dot(w) <= 0.0f) ? bary[c] : 0.0f;
    }
    *Vs = vs;
    *Vd = vd;
}

// The parameter-independent part of a sample's analytic shading: the surface-term lights and
// the diffusion lights summed onto the table's columns, h_c[i] = sum_k Vd_k L_kc w_i(n . w_k),
// so that sum_k Vd_k L_kc D(n . w_k, x) = sum_rows w_row(x) sum_i node(row, i) h_c[i] exactly.
struct SampleLights {
    std::vector<int> spec;  // lights with Vs > 0 above the horizon
    std::vector<float> spec_V;
    std::array<double, 3 * kCols> h;
};

void gather_lights(const BaselineAsset& A, const LightSet& lights, const GBufferSample& g,
                   const Vec3f& n, SampleLights* out) {
    const VisibilityCache& cache = A.prepared->cache;
    const Vec3i& tri = A.prepared->asset->mesh.triangles[size_t(g.tri)];
    out->spec.clear();
    out->spec_V.clear();
    out->h.fill(0.0);
    for (size_t k = 0; k < lights.size(); ++k) {
        const Vec3f& w = lights.directions[k];
        float Vs, Vd;
        light_visibility(cache, tri, g.bary, lights.candidate_index[k], w, &Vs, &Vd);
        const float c = n.dot(w);
        if (Vs > 0.0f && c > 0.0f) {
            out->spec.push_back(int(k));
            out->spec_V.push_back(Vs);
        }
        if (!(Vd > 0.0f)) continue;
        int idx[4];
        double wt[4];
        BurleyDiffusionTable::spline_weights(BurleyDiffusionTable::col_coordinate(double(c)), kCols,
                                             idx, wt);
        for (int ch = 0; ch < 3; ++ch) {
            const double VL = double(Vd) * double(lights.L_Omega[k][ch]);
            double* h = out->h.data() + size_t(ch) * kCols;
            for (int j = 0; j < 4; ++j) h[idx[j]] += VL * wt[j];
        }
    }
}

// sum_k Vs_k L_k f_GGX(w_k, wo; alpha) (n . w_k) per channel.
Vec3d specular_sum(const LightSet& lights, const SampleLights& sl, const SampleShading& s,
                   float alpha) {
    Vec3d S = Vec3d::Zero();
    for (size_t q = 0; q < sl.spec.size(); ++q) {
        const size_t k = size_t(sl.spec[q]);
        const Vec3f& w = lights.directions[k];
        const float f = shading::ggx_brdf_dielectric(w, s.wo, s.n, alpha, s.ior) * s.n.dot(w);
        S += double(sl.spec_V[q] * f) * lights.L_Omega[k].cast<double>();
    }
    return S;
}

// sum_rows w_row(x) sum_i node(row, i) h[i]: the diffusion light sum of one channel.
double diffusion_sum(const BurleyDiffusionTable& D, const double* h, double x) {
    int idx[4];
    double w[4];
    BurleyDiffusionTable::spline_weights(BurleyDiffusionTable::row_coordinate(x), kRows, idx, w);
    double sum = 0.0;
    for (int j = 0; j < 4; ++j) {
        double r = 0.0;
        for (int i = 0; i < kCols; ++i) r += D.node(idx[j], i) * h[i];
        sum += w[j] * r;
    }
    return sum;
}

// The table's rows for one channel: G[row] = sum_i node(row, i) h[i] (the fit interpolates G).
void diffusion_rows(const BurleyDiffusionTable& D, const double* h, double* G) {
    for (int row = 0; row < kRows; ++row) {
        double r = 0.0;
        for (int i = 0; i < kCols; ++i) r += D.node(row, i) * h[i];
        G[row] = r;
    }
}

double transmit(const SampleShading& s) {
    return (1.0 - double(shading::fresnel_dielectric(s.cos_o, s.ior))) * kInvPi;
}

// x_c per unit scatter: mfp_c (mm -> m) x H, H clamped >= 0 (flat and concave: no widening).
Vec3d scatter_unit_x(const Asset& asset, const SampleShading& s) {
    const double H = std::max(0.0, double(s.H));
    return asset.material.mfp_mm.cast<double>() * (1e-3 * H);
}

Image blank_rgba(const Camera& camera) {
    Image img(camera.width, camera.height, 4, 0.0f);
    img.channel_names = {"R", "G", "B", "A"};
    return img;
}

void write_pixel(Image& img, int pixel, const Vec3d& Lo) {
    float* p = img.pixels.data() + int64_t(pixel) * 4;
    for (int c = 0; c < 3; ++c) p[c] = std::isfinite(Lo[c]) ? float(Lo[c]) : 0.0f;
    p[3] = 1.0f;
}

void check_candidates(const BaselineAsset& A, const BaselineEnvironment& E, const char* who) {
    if (E.lights.settings.candidates != A.prepared->cache.candidates())
        fail(who, "the environment's SkyDome has {} candidates, the asset's visibility cache {}",
             E.lights.settings.candidates, A.prepared->cache.candidates());
}

}  // namespace

// ---- Lambert + SH
// -----------------------------------------------------------------------------------

BaselineRender render_lambert_sh(const BaselineAsset& A, const BaselineEnvironment& E,
                                 const Camera& camera) {
    const auto t0 = Clock::now();
    validate_camera(camera, "render_lambert_sh", "camera");
    check_asset(A, "render_lambert_sh");
    const std::vector<GBufferSample> px = cast_primary(camera, *A.prepared->scene);
    BaselineRender out;
    out.image = blank_rgba(camera);
    out.samples = int64_t(px.size());
    parallel_chunks(int64_t(px.size()), 256, [&](int64_t, int64_t b, int64_t e) {
        std::vector<float> row;
        for (int64_t i = b; i < e; ++i) {
            const GBufferSample& g = px[size_t(i)];
            const SampleShading s = sample_shading(A, g, row);
            const Vec3d Ei = sh_irradiance_clamped(E.sh, Vec3d(s.n.cast<double>()));
            write_pixel(out.image, g.pixel, s.albedo.cast<double>().cwiseProduct(Ei) * kInvPi);
        }
    });
    out.ms = ms_since(t0);
    return out;
}

// ---- analytic shader
// --------------------------------------------------------------------------------

void AnalyticParams::validate(const std::string& where) const {
    auto check = [&](double v, const char* field, bool zero_ok) {
        if (!std::isfinite(v) || v < 0.0 || (!zero_ok && v == 0.0))
            fail(where, "{}: expected a finite number {} 0, got {}", field, zero_ok ? ">=" : ">",
                 v);
    };
    check(specular, "specular", true);
    check(roughness_scale, "roughness_scale", false);
    for (int c = 0; c < 3; ++c) {
        check(scatter[size_t(c)], "scatter", true);
        check(gain[size_t(c)], "gain", true);
    }
}

json AnalyticParams::to_json() const {
    return {{"specular", specular},
            {"roughness_scale", roughness_scale},
            {"scatter", scatter},
            {"gain", gain}};
}

AnalyticParams AnalyticParams::from_json(const json& j, const std::string& where) {
    if (!j.is_object()) fail(where, "expected a JSON object, got {}", j.dump());
    AnalyticParams p;
    auto positive = [&](const json& v, const std::string& field) {
        if (!v.is_number() || !(v.get<double>() > 0.0) || !std::isfinite(v.get<double>()))
            fail(where + "." + field, "expected a positive number, got {}", v.dump());
        return v.get<double>();
    };
    auto triple = [&](const json& v, const std::string& field) {
        if (!v.is_array() || v.size() != 3)
            fail(where + "." + field, "expected 3 positive numbers, got {}", v.dump());
        return std::array<double, 3>{positive(v[0], field), positive(v[1], field),
                                     positive(v[2], field)};
    };
    for (const auto& [key, value] : j.items()) {
        if (key == "specular")
            p.specular = positive(value, key);
        else if (key == "roughness_scale")
            p.roughness_scale = positive(value, key);
        else if (key == "scatter")
            p.scatter = triple(value, key);
        else if (key == "gain")
            p.gain = triple(value, key);
        else
            fail(where + "." + key,
                 "unknown field (expected specular, roughness_scale, scatter, "
                 "gain)");
    }
    return p;
}

BaselineRender render_analytic(const BaselineAsset& A, const BaselineEnvironment& E,
                               const Camera& camera, const AnalyticParams& P,
                               const AnalyticRenderOptions& options) {
    const BurleyDiffusionTable& D = BurleyDiffusionTable::get();  // outside the parallel loop
    const auto t0 = Clock::now();
    validate_camera(camera, "render_analytic", "camera");
    check_asset(A, "render_analytic");
    check_candidates(A, E, "render_analytic");
    P.validate("render_analytic: params");
    const std::vector<GBufferSample> px = cast_primary(camera, *A.prepared->scene);
    BaselineRender out;
    out.image = blank_rgba(camera);
    out.samples = int64_t(px.size());
    const LightSet& lights = E.lights;
    parallel_chunks(int64_t(px.size()), 64, [&](int64_t, int64_t b, int64_t e) {
        std::vector<float> row;
        SampleLights sl;
        for (int64_t i = b; i < e; ++i) {
            const GBufferSample& g = px[size_t(i)];
            const SampleShading s = sample_shading(A, g, row);
            Vec3d Lo = Vec3d::Zero();
            if (s.cos_o > 0.0f) {  // else Lo = 0, as in the runtime's equation
                const float alpha =
                    shading::roughness_to_alpha(float(double(s.roughness) * P.roughness_scale));
                const Vec3d xu = scatter_unit_x(*A.prepared->asset, s);
                Vec3d Dsum = Vec3d::Zero();
                Vec3d S;
                if (!options.reference) {
                    gather_lights(A, lights, g, s.n, &sl);
                    S = specular_sum(lights, sl, s, alpha);
                    for (int c = 0; c < 3; ++c)
                        Dsum[c] = diffusion_sum(D, sl.h.data() + size_t(c) * kCols,
                                                P.scatter[size_t(c)] * xu[c]);
                } else {
                    // Every light through the bicubic interpolator, term by term.
                    S = Vec3d::Zero();
                    const Vec3i& tri = A.prepared->asset->mesh.triangles[size_t(g.tri)];
                    for (size_t k = 0; k < lights.size(); ++k) {
                        const Vec3f& w = lights.directions[k];
                        float Vs, Vd;
                        light_visibility(A.prepared->cache, tri, g.bary, lights.candidate_index[k],
                                         w, &Vs, &Vd);
                        const double cos_i = double(s.n.dot(w));
                        const Vec3d L = lights.L_Omega[k].cast<double>();
                        if (Vs > 0.0f && cos_i > 0.0)
                            S += double(Vs) * L *
                                 double(shading::ggx_brdf_dielectric(w, s.wo, s.n, alpha, s.ior)) *
                                 cos_i;
                        if (Vd > 0.0f)
                            for (int c = 0; c < 3; ++c)
                                Dsum[c] +=
                                    double(Vd) * L[c] * D.eval(cos_i, P.scatter[size_t(c)] * xu[c]);
                    }
                }
                const Vec3d Eres = sh_irradiance_clamped(sh_cast<double>(lights.residual),
                                                         Vec3d(s.n.cast<double>()));
                const double To = transmit(s);
                for (int c = 0; c < 3; ++c)
                    Lo[c] = std::max(0.0, P.specular * S[c] + To * double(s.albedo[c]) *
                                                                  P.gain[size_t(c)] *
                                                                  (Dsum[c] + Eres[c]));
            }
            write_pixel(out.image, g.pixel, Lo);
        }
    });
    out.ms = ms_since(t0);
    return out;
}

// ---- fit
// ----------------------------------------------------------------------------------------------

json AnalyticFit::to_json() const {
    return {{"params", params.to_json()},     {"initial_cost", initial_cost},
            {"final_cost", final_cost},       {"pixels", pixels},
            {"iterations", iterations},       {"seconds", seconds},
            {"solve_seconds", solve_seconds}, {"report", report}};
}

namespace {

// The surface term is tabulated per pixel over log2(roughness_scale) on these nodes (cubic in
// between, exact on them); the fit's bounds on roughness_scale are the range.
constexpr double kLog2RsMin = -2.0;
constexpr int kSpecPerOctave = 4;
constexpr int kSpecNodes = 4 * kSpecPerOctave + 1;  // log2 in [-2, 2]
static_assert(AnalyticBounds::kRoughnessScale[0] == 0.25 &&
                  AnalyticBounds::kRoughnessScale[1] == 4.0,
              "the tabulated surface term covers roughness_scale in [0.25, 4]");

struct FitPixel {
    std::array<double, 3 * kSpecNodes> spec;  // S_c at the nodes, interleaved RGB
    std::array<double, 3 * kRows> G;          // diffusion rows per channel, stacked
    Vec3d K, E, ref, xu;                      // T_o albedo; E_res; reference; x per unit scatter
    double exposure = 1.0;
    bool valid = false;
};

struct AnalyticResidual {
    const FitPixel* p;
    template <typename T>
    bool operator()(const T* log_s, const T* log_rs, const T* log_scatter, const T* log_gain,
                    T* r) const {
        using std::exp;
        using std::log;
        const ceres::Grid1D<double, 3> sg(p->spec.data(), 0, kSpecNodes);
        const ceres::CubicInterpolator<ceres::Grid1D<double, 3>> si(sg);
        const T u = (log_rs[0] * T(1.0 / std::log(2.0)) - T(kLog2RsMin)) * T(kSpecPerOctave);
        T S[3];
        si.Evaluate(u, S);
        const T s = exp(log_s[0]);
        for (int c = 0; c < 3; ++c) {
            const ceres::Grid1D<double, 1> gg(p->G.data() + size_t(c) * kRows, 0, kRows);
            const ceres::CubicInterpolator<ceres::Grid1D<double, 1>> gi(gg);
            const T x = exp(log_scatter[c]) * T(p->xu[c]);
            T Dsum;
            gi.Evaluate(BurleyDiffusionTable::row_coordinate(x), &Dsum);
            T Lo = s * S[c] + T(p->K[c]) * exp(log_gain[c]) * (Dsum + T(p->E[c]));
            if (Lo < T(0)) Lo = T(0);
            r[c] = log(T(kAnalyticFitLogEps) + T(p->exposure) * Lo) -
                   T(std::log(kAnalyticFitLogEps + p->exposure * p->ref[c]));
        }
        return true;
    }
};

// Sampled, precomputed pixels of the frames.
std::vector<FitPixel> fit_pixels(std::span<const AnalyticFitFrame> frames,
                                 const AnalyticFitOptions& o) {
    const char* who = "fit_analytic";
    if (frames.empty()) fail(who, "no images to fit (the image list is empty)");
    if (o.pixels < 1) fail(who, "pixels: expected >= 1, got {}", o.pixels);
    const BurleyDiffusionTable& D = BurleyDiffusionTable::get();
    struct Candidate {
        int frame;
        int sample;
    };
    std::vector<std::vector<GBufferSample>> samples(frames.size());
    std::vector<double> exposure(frames.size(), 1.0);
    std::vector<Candidate> cand;
    for (size_t f = 0; f < frames.size(); ++f) {
        const AnalyticFitFrame& F = frames[f];
        const std::string name = F.name.empty() ? fmt::format("image {}", f) : F.name;
        if (!F.asset || !F.env || !F.reference)
            fail(who, "{}: missing asset, environment or reference image", name);
        check_asset(*F.asset, who);
        check_candidates(*F.asset, *F.env, who);
        validate_camera(F.camera, name, "camera");
        const Image& ref = *F.reference;
        if (ref.width != F.camera.width || ref.height != F.camera.height)
            fail(who, "{}: the reference is {} x {}, the camera {} x {}", name, ref.width,
                 ref.height, F.camera.width, F.camera.height);
        if (ref.channels < 3)
            fail(who, "{}: the reference has {} channels, expected RGB", name, ref.channels);
        samples[f] = cast_primary(F.camera, *F.asset->prepared->scene);
        const int W = F.camera.width, H = F.camera.height;
        std::vector<uint8_t> hit(size_t(W) * H, 0);
        for (const GBufferSample& g : samples[f]) hit[size_t(g.pixel)] = 1;
        std::vector<uint8_t> use(hit.size(), 0);
        for (size_t i = 0; i < samples[f].size(); ++i) {
            const int p = samples[f][i].pixel, x = p % W, y = p / W;
            if (x == 0 || y == 0 || x == W - 1 || y == H - 1) continue;
            if (!hit[size_t(p - 1)] || !hit[size_t(p + 1)] || !hit[size_t(p - W)] ||
                !hit[size_t(p + W)])
                continue;
            const float* r = ref.at(x, y);
            if (!std::isfinite(r[0]) || !std::isfinite(r[1]) || !std::isfinite(r[2])) continue;
            use[size_t(p)] = 1;
            cand.push_back({int(f), int(i)});
        }
        if (std::count(use.begin(), use.end(), uint8_t(1)) > 0)
            exposure[f] = metrics_exposure(ref, use);
    }
    if (cand.empty())
        fail(who,
             "no usable pixels: no camera sees the object's interior (pixels whose primary "
             "ray and all four neighbours' hit the mesh) in {} image(s)",
             frames.size());
    // Uniform subsample without replacement (partial Fisher-Yates), then back in image order.
    if (cand.size() > size_t(o.pixels)) {
        std::mt19937_64 rng(o.seed);
        for (size_t i = 0; i < size_t(o.pixels); ++i) {
            std::uniform_int_distribution<size_t> pick(i, cand.size() - 1);
            std::swap(cand[i], cand[pick(rng)]);
        }
        cand.resize(size_t(o.pixels));
        std::sort(cand.begin(), cand.end(), [](const Candidate& a, const Candidate& b) {
            return a.frame != b.frame ? a.frame < b.frame : a.sample < b.sample;
        });
    }
    std::vector<FitPixel> px(cand.size());
    parallel_chunks(int64_t(cand.size()), 64, [&](int64_t, int64_t b, int64_t e) {
        std::vector<float> row;
        SampleLights sl;
        for (int64_t i = b; i < e; ++i) {
            const AnalyticFitFrame& F = frames[size_t(cand[size_t(i)].frame)];
            const GBufferSample& g =
                samples[size_t(cand[size_t(i)].frame)][size_t(cand[size_t(i)].sample)];
            const SampleShading s = sample_shading(*F.asset, g, row);
            FitPixel& p = px[size_t(i)];
            const int W = F.camera.width;
            p.ref = F.reference->rgb_at(g.pixel % W, g.pixel / W).cast<double>();
            p.exposure = exposure[size_t(cand[size_t(i)].frame)];
            if (!(s.cos_o > 0.0f)) continue;  // Lo = 0 whatever the parameters
            const LightSet& lights = F.env->lights;
            gather_lights(*F.asset, lights, g, s.n, &sl);
            for (int m = 0; m < kSpecNodes; ++m) {
                const double rs = std::exp2(kLog2RsMin + double(m) / kSpecPerOctave);
                const float alpha = shading::roughness_to_alpha(float(double(s.roughness) * rs));
                const Vec3d S = specular_sum(lights, sl, s, alpha);
                for (int c = 0; c < 3; ++c) p.spec[size_t(m) * 3 + size_t(c)] = S[c];
            }
            for (int c = 0; c < 3; ++c)
                diffusion_rows(D, sl.h.data() + size_t(c) * kCols, p.G.data() + size_t(c) * kRows);
            p.K = transmit(s) * s.albedo.cast<double>();
            p.E =
                sh_irradiance_clamped(sh_cast<double>(lights.residual), Vec3d(s.n.cast<double>()));
            p.xu = scatter_unit_x(*F.asset->prepared->asset, s);
            p.valid = true;
        }
    });
    std::erase_if(px, [](const FitPixel& p) { return !p.valid; });
    if (px.empty()) fail(who, "no usable pixels: every sampled pixel faces away from its camera");
    return px;
}

// Log-parameters of the fit, in the order of the residual's parameter blocks.
struct LogParams {
    double s[1], rs[1], scatter[3], gain[3];
};

LogParams to_log(const AnalyticParams& P) {
    auto clamp_log = [](double v, const double b[2]) {
        return std::log(std::clamp(v, b[0], b[1]));
    };
    LogParams L;
    L.s[0] = clamp_log(P.specular, AnalyticBounds::kSpecular);
    L.rs[0] = clamp_log(P.roughness_scale, AnalyticBounds::kRoughnessScale);
    for (int c = 0; c < 3; ++c) {
        L.scatter[c] = clamp_log(P.scatter[size_t(c)], AnalyticBounds::kScatter);
        L.gain[c] = clamp_log(P.gain[size_t(c)], AnalyticBounds::kGain);
    }
    return L;
}

AnalyticParams from_log(const LogParams& L) {
    AnalyticParams P;
    P.specular = std::exp(L.s[0]);
    P.roughness_scale = std::exp(L.rs[0]);
    for (int c = 0; c < 3; ++c) {
        P.scatter[size_t(c)] = std::exp(L.scatter[c]);
        P.gain[size_t(c)] = std::exp(L.gain[c]);
    }
    return P;
}

void build_problem(ceres::Problem& problem, const std::vector<FitPixel>& px, LogParams& L,
                   ceres::LossFunction* loss) {
    for (const FitPixel& p : px)
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AnalyticResidual, 3, 1, 1, 3, 3>(
                                     new AnalyticResidual{&p}),
                                 loss, L.s, L.rs, L.scatter, L.gain);
    auto bound = [&](double* block, int n, const double b[2]) {
        for (int i = 0; i < n; ++i) {
            problem.SetParameterLowerBound(block, i, std::log(b[0]));
            problem.SetParameterUpperBound(block, i, std::log(b[1]));
        }
    };
    bound(L.s, 1, AnalyticBounds::kSpecular);
    bound(L.rs, 1, AnalyticBounds::kRoughnessScale);
    bound(L.scatter, 3, AnalyticBounds::kScatter);
    bound(L.gain, 3, AnalyticBounds::kGain);
}

ceres::Problem::Options problem_options() {
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // one Huber shared by all pixels
    return po;
}

class ProgressLog : public ceres::IterationCallback {
public:
    ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
        spdlog::info("fit_analytic: iteration {:3d}  cost {:.6e}  |step| {:.3e}  {:.2f} s",
                     s.iteration, s.cost, s.step_norm, s.cumulative_time_in_seconds);
        return ceres::SOLVER_CONTINUE;
    }
};

}  // namespace

AnalyticFit fit_analytic(std::span<const AnalyticFitFrame> frames, const AnalyticFitOptions& o) {
    const auto t0 = Clock::now();
    if (o.max_iterations < 0)
        fail("fit_analytic", "max_iterations: expected >= 0, got {}", o.max_iterations);
    const std::vector<FitPixel> px = fit_pixels(frames, o);
    LogParams L = to_log(o.initial);
    ceres::HuberLoss loss(kAnalyticFitHuber);
    ceres::Problem problem(problem_options());
    build_problem(problem, px, L, &loss);

    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;  // 8 parameters
    so.max_num_iterations = o.max_iterations;
    so.num_threads = std::max(1, tbb::this_task_arena::max_concurrency());
    so.function_tolerance = 1e-10;
    so.parameter_tolerance = 1e-10;
    so.gradient_tolerance = 1e-12;
    so.logging_type = ceres::SILENT;
    ProgressLog log;
    if (o.progress) {
        so.callbacks.push_back(&log);
        so.update_state_every_iteration = false;
    }
    ceres::Solver::Summary summary;
    const auto ts = Clock::now();
    ceres::Solve(so, &problem, &summary);
    AnalyticFit fit;
    fit.solve_seconds = ms_since(ts) * 1e-3;
    if (!summary.IsSolutionUsable())
        fail("fit_analytic", "Ceres found no usable solution: {}", summary.message);
    fit.params = from_log(L);
    fit.initial_cost = summary.initial_cost;
    fit.final_cost = summary.final_cost;
    fit.pixels = int(px.size());
    fit.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
    fit.report = summary.BriefReport();
    fit.seconds = ms_since(t0) * 1e-3;
    if (o.progress)
        spdlog::info("fit_analytic: {} pixels, {} -> {}, {}", fit.pixels, fit.initial_cost,
                     fit.final_cost, fit.params.to_json().dump());
    return fit;
}

double analytic_fit_cost(std::span<const AnalyticFitFrame> frames, const AnalyticParams& params,
                         const AnalyticFitOptions& o) {
    const std::vector<FitPixel> px = fit_pixels(frames, o);
    LogParams L = to_log(params);
    ceres::HuberLoss loss(kAnalyticFitHuber);
    ceres::Problem problem(problem_options());
    build_problem(problem, px, L, &loss);
    double cost = 0.0;
    problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
    return cost;
}

AnalyticFit fit_analytic(const data::Dataset& d,
                         const std::vector<const data::DatasetImage*>& images,
                         const AnalyticFitOptions& o) {
    const auto t0 = Clock::now();
    if (images.empty()) fail("fit_analytic", "no images to fit (the image list is empty)");
    std::map<std::string, BaselineAsset> assets;
    std::map<std::string, BaselineEnvironment> envs;
    std::vector<Image> refs;
    refs.reserve(images.size());  // frames point into it
    std::vector<AnalyticFitFrame> frames;
    for (const data::DatasetImage* im : images) {
        if (!im) fail("fit_analytic", "null image in the image list");
        if (!assets.count(im->asset)) {
            auto a = std::make_shared<const Asset>(load_asset(d.resolve(d.asset(im->asset).path)));
            assets[im->asset] = prepare_baseline_asset(std::move(a), o.skydome.candidates);
        }
        if (!envs.count(im->hdri)) {
            const data::DatasetHdriEntry& h = d.hdri(im->hdri);
            envs[im->hdri] = prepare_baseline_environment(
                EnvMap::load(d.resolve(h.path), h.rotation_deg), o.skydome);
        }
        refs.push_back(load_image(d.resolve(im->path)));
        AnalyticFitFrame f;
        f.asset = &assets.at(im->asset);
        f.env = &envs.at(im->hdri);
        f.camera = d.view(im->view).camera;
        f.reference = &refs.back();
        f.name = d.resolve(im->path).string();
        frames.push_back(f);
    }
    AnalyticFit fit = fit_analytic(std::span<const AnalyticFitFrame>(frames), o);
    fit.seconds = ms_since(t0) * 1e-3;
    return fit;
}

}  // namespace lsf::bench
