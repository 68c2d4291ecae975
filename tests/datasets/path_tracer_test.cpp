// Truth tests of the reference path tracer (DESIGN.md section 6): white furnaces, an analytic
// Lambert sphere, 1/sqrt(spp) convergence, determinism across thread counts, subsurface
// physics (albedo inversion, monotonic reflectance, thin vs thick transmission), and the
// sampling / evaluation consistency of the rough dielectric boundary the ground truth rests on.
#include "datasets-synthetic/path_tracer.h"
#include "core/envmap.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/procedural_mesh.h"
#include "core/shading/ggx.h"
#include "datasets-synthetic/bsdfs.h"
#include "datasets-synthetic/dielectric_albedo.h"
#include "datasets-synthetic/medium.h"
#include "datasets-synthetic/sampler.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numeric>
#include <vector>

namespace lsf::data {
namespace {

// ---- fixtures -----------------------------------------------------------------------------

Asset sphere_asset(const std::string& type, const Vec3f& albedo, float radius = 0.1f) {
    Asset a = make_procedural_asset("sphere", radius, Vec3f::Zero(), "test sphere");
    a.material.type = type;
    a.material.albedo = albedo;
    return a;
}

Asset slab_asset(const Vec3f& size) {
    return make_procedural_asset("slab", 0.0f, size, "test slab");
}

Camera front_camera(int size, float fov_deg = 30.0f, float distance = 0.5f) {
    Camera c;
    c.position = Vec3f(0.0f, 0.0f, distance);
    c.look_at = Vec3f::Zero();
    c.fov_y_deg = fov_deg;
    c.width = c.height = size;
    return c;
}

RenderSettings quiet_settings(int spp, uint64_t seed = 1) {
    RenderSettings s;
    s.spp = spp;
    s.seed = seed;
    s.progress = false;
    return s;
}

// A W x H environment whose pixel (i, j) is f(map direction of the pixel centre).
template <typename F>
EnvMap env_from_function(int W, int H, F&& f) {
    Image image = Image::rgb(W, H);
    for (int j = 0; j < H; ++j)
        for (int i = 0; i < W; ++i)
            image.set_rgb(i, j, f(equirect_to_direction((i + 0.5f) / W, (j + 0.5f) / H)));
    return EnvMap(std::move(image));
}

// Mean of the beauty over pixels whose AOV mask is set.
Vec3d masked_mean(const PathTraceResult& r) {
    const int mask = r.aovs.channel_index("mask.Y");
    EXPECT_GE(mask, 0);
    Vec3d sum = Vec3d::Zero();
    int64_t n = 0;
    for (int y = 0; y < r.beauty.height; ++y)
        for (int x = 0; x < r.beauty.width; ++x)
            if (r.aovs.at(x, y)[mask] > 0.5f) {
                sum += r.beauty.rgb_at(x, y).cast<double>();
                ++n;
            }
    EXPECT_GT(n, 0);
    return sum / double(std::max<int64_t>(n, 1));
}

// ---- medium ---------------------------------------------------------------------------------

// ---- rough dielectric boundary --------------------------------------------------------------

// What sampling a BSDF for one wo looks like against its eval() (see check_sampling).
struct SamplingCheck {
    int valid = 0;                      // samples with pdf > 0
    int mismatches = 0;                 // samples whose pdf / weight disagree with eval()
    int side_errors = 0;                // `transmission` flag disagreeing with the side of wi
    Vec3d mean_weight = Vec3d::Zero();  // over all samples (invalid ones count 0)
    double pdf_integral = 0.0;          // of eval().pdf over the sphere
    double chi2 = 0.0;
    int dof = 0;
};

// Draws kSamples directions, checks each against eval(), histograms them over (cos theta,
// phi) bins of the frame around n and compares with the pdf integrated over each bin
// (kSub x kSub midpoint rule; d omega = d cos d phi, so the bins are equal-area).
template <typename Bsdf>
SamplingCheck check_sampling(const Bsdf& bsdf, const Vec3f& wo, const Vec3f& n) {
    constexpr int kSamples = 200000;
    constexpr int kThetaBins = 24, kPhiBins = 48, kSub = 8;
    // sample() and eval() compute the same density along different float paths.
    constexpr float kConsistencyTol = 2e-3f;
    const auto frame = shading::frame_from_normal<float>(n);
    std::vector<double> hist(kThetaBins * kPhiBins, 0.0);
    auto bin_of = [&](const Vec3f& w) {
        const Vec3f l = frame.to_local(w);
        const int tb = std::clamp(int((l[2] + 1.0f) * 0.5f * kThetaBins), 0, kThetaBins - 1);
        float phi = std::atan2(l[1], l[0]);
        if (phi < 0.0f) phi += float(kTwoPi);
        const int pb = std::clamp(int(phi / float(kTwoPi) * kPhiBins), 0, kPhiBins - 1);
        return tb * kPhiBins + pb;
    };
    SamplingCheck c;
    Pcg32 rng(42);
    for (int i = 0; i < kSamples; ++i) {
        const Vec2f u = rng.uniform2();
        const BsdfSample s = bsdf.sample(wo, n, u, rng.uniform());
        if (!s.valid()) continue;
        ++c.valid;
        c.mean_weight += s.weight.template cast<double>();
        if (s.transmission != (s.wi.dot(n) < 0.0f)) ++c.side_errors;
        const BsdfEval e = bsdf.eval(wo, s.wi, n);
        const bool pdf_ok = std::abs(e.pdf - s.pdf) <= kConsistencyTol * s.pdf;
        const bool w_ok = e.pdf > 0.0f && ((e.f_cos / e.pdf - s.weight).cwiseAbs().maxCoeff() <=
                                           kConsistencyTol * std::max(1.0f, s.weight.maxCoeff()));
        if (!pdf_ok || !w_ok) ++c.mismatches;
        hist[bin_of(s.wi)] += 1.0;
    }
    c.mean_weight /= kSamples;
    double pooled_obs = 0.0, pooled_exp = 0.0;
    const double dc = 2.0 / (kThetaBins * kSub), dp = kTwoPi / (kPhiBins * kSub);
    for (int tb = 0; tb < kThetaBins; ++tb)
        for (int pb = 0; pb < kPhiBins; ++pb) {
            double p = 0.0;
            for (int a = 0; a < kSub; ++a)
                for (int b = 0; b < kSub; ++b) {
                    const double ct = -1.0 + (tb * kSub + a + 0.5) * dc;
                    const double phi = (pb * kSub + b + 0.5) * dp;
                    const double st = std::sqrt(std::max(0.0, 1.0 - ct * ct));
                    const Vec3f wl(float(st * std::cos(phi)), float(st * std::sin(phi)), float(ct));
                    p += bsdf.eval(wo, frame.to_world(wl), n).pdf * dc * dp;
                }
            c.pdf_integral += p;
            const double expected = p * kSamples, observed = hist[tb * kPhiBins + pb];
            if (expected < 20.0) {  // pool sparse bins so chi-square statistics hold
                pooled_obs += observed;
                pooled_exp += expected;
                continue;
            }
            c.chi2 += (observed - expected) * (observed - expected) / expected;
            ++c.dof;
        }
    if (pooled_exp >= 20.0) {
        c.chi2 += (pooled_obs - pooled_exp) * (pooled_obs - pooled_exp) / pooled_exp;
        ++c.dof;
    }
    const double frac = double(c.valid) / kSamples;
    // Valid fraction vs the pdf's integral: 3 sigma of the binomial plus 0.5% quadrature.
    EXPECT_NEAR(c.pdf_integral, frac, 3.0 * std::sqrt(frac * (1 - frac) / kSamples) + 5e-3);
    // chi2 ~ dof +- sqrt(2 dof); 6 sigma keeps false alarms negligible while a wrong
    // Jacobian or lobe choice gives chi2 in the thousands.
    EXPECT_LT(c.chi2, c.dof + 6.0 * std::sqrt(2.0 * c.dof)) << "dof " << c.dof;
    EXPECT_EQ(c.mismatches, 0);
    EXPECT_EQ(c.side_errors, 0);
    return c;
}

// A tilted normal (not +z) exercises the frames; wo at the given cosine to it.
const Vec3f kTestNormal = Vec3f(0.3f, 0.8f, 0.5f).normalized();
Vec3f wo_at(float cos_o) {
    return shading::frame_from_normal<float>(kTestNormal)
        .to_world(Vec3f(std::sqrt(1.0f - cos_o * cos_o), 0.0f, cos_o));
}

// Standard error bound of a mean of kSamples weights in [0, 1], plus quadrature slack.
constexpr double kMeanWeightTol = 3.0 * 0.5 / 447.0 + 1e-3;  // sqrt(200000) = 447

TEST(RoughDielectric, SamplingMatchesEvalAndPdf) {
    struct Case {
        float alpha, eta, cos_o;
    };
    const Case cases[] = {
        {0.3f, 1.4f, 0.8f},         // entering skin
        {0.3f, 1.0f / 1.4f, 0.9f},  // leaving, below the critical angle
        {0.3f, 1.0f / 1.4f, 0.5f},  // leaving beyond the critical angle: mostly TIR
        {0.1f, 1.4f, 0.3f},         // grazing, sharper lobe
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(::testing::Message()
                     << "alpha " << c.alpha << " eta " << c.eta << " cos_o " << c.cos_o);
        const SamplingCheck r =
            check_sampling(RoughDielectricBsdf{c.alpha, c.eta}, wo_at(c.cos_o), kTestNormal);
        // The expected weight is the directional albedo E = R + T (<= 1: the single-scattering
        // model only loses energy).
        const double E = dielectric_directional_albedo(c.cos_o, c.alpha, c.eta, 128);
        EXPECT_LE(E, 1.0 + 1e-6);
        EXPECT_NEAR(r.mean_weight[0], E, kMeanWeightTol);
    }
}

TEST(LambertBsdf, SamplingMatchesEvalAndPdf) {
    const Vec3f albedo(0.9f, 0.5f, 0.1f);
    const SamplingCheck r = check_sampling(LambertBsdf{albedo}, wo_at(0.6f), kTestNormal);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(r.mean_weight[k], albedo[k], 1e-5);  // exact
    EXPECT_NEAR(r.pdf_integral, 1.0, 5e-3);
}

TEST(PlasticBsdf, SamplingMatchesEvalAndPdf) {
    for (float cos_o : {0.9f, 0.3f}) {
        SCOPED_TRACE(::testing::Message() << "cos_o " << cos_o);
        const PlasticBsdf bsdf{Vec3f(0.5f, 0.3f, 0.2f), 0.09f, 1.5f};
        const SamplingCheck r = check_sampling(bsdf, wo_at(cos_o), kTestNormal);
        // Specular (<= F) plus a (1 - F) x albedo base: below 1 per channel.
        EXPECT_LT(r.mean_weight.maxCoeff(), 1.0);
        EXPECT_GT(r.mean_weight.minCoeff(), 0.0);
    }
}

// ---- white furnaces -------------------------------------------------------------------------

// The issue's figure: both furnaces render L within 1% (mean over the mask).
constexpr double kFurnaceTol = 0.01;

TEST(PathTracer, WhiteFurnaceLambertSphere) {
    const Asset sphere = sphere_asset("lambert", Vec3f::Ones());
    const Vec3f L(0.5f, 1.0f, 2.0f);
    const EnvMap env = EnvMap::constant(L);
    RenderSettings s = quiet_settings(16);
    s.aovs = true;
    const PathTraceResult r = render_reference(sphere, env, front_camera(32), s);
    const Vec3d mean = masked_mean(r);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(mean[k] / L[k], 1.0, kFurnaceTol) << "channel " << k;
    EXPECT_EQ(r.nonfinite_samples, 0);
}

// Mean over the mask of a sphere of a non-absorbing medium (albedo 1: single-scattering
// albedo exactly 1) inside a rough dielectric, in a uniform environment.
Vec3d medium_furnace(float roughness, const Vec3f& mfp_mm, bool compensation, int spp,
                     bool diffuse_boundary = true, bool channel_split = false) {
    Asset sphere = sphere_asset("skin", Vec3f::Ones());
    sphere.material.roughness = roughness;
    sphere.material.ior = 1.4f;
    sphere.material.mfp_mm = mfp_mm;
    RenderSettings s = quiet_settings(spp);
    s.aovs = true;
    s.max_depth = 1000;  // internal reflections must not be cut off
    s.energy_compensation = compensation;
    s.diffuse_boundary = diffuse_boundary;
    s.channel_split = channel_split;
    const PathTraceResult r =
        render_reference(sphere, EnvMap::constant(Vec3f::Ones()), front_camera(24), s);
    EXPECT_EQ(r.truncated_walks, 0);
    EXPECT_EQ(r.leaked_walks, 0);
    return masked_mean(r);
}

TEST(PathTracer, WhiteFurnaceNonAbsorbingMediumInDielectric) {
    // Skin's roughness 0.4 and ior 1.4: refraction in through the energy-compensated rough
    // dielectric, internal reflection and exit through the diffuse exit (the default).
    const Vec3d mean = medium_furnace(0.4f, Vec3f::Constant(20.0f), true, 16);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(mean[k], 1.0, kFurnaceTol) << "channel " << k;
}

TEST(PathTracer, WhiteFurnaceNonAbsorbingMediumGlossyExit) {
    // The same with the rough dielectric on both sides: refraction in and out, internal and
    // total internal reflection, all energy-compensated.
    const Vec3d mean = medium_furnace(0.4f, Vec3f::Constant(20.0f), true, 16, false);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(mean[k], 1.0, kFurnaceTol) << "channel " << k;
}

TEST(PathTracer, WhiteFurnaceNearSmoothDielectricNeedsNoCompensation) {
    // At roughness 0.1 (alpha 0.01) the microfacet model itself loses < 0.1%: this furnace
    // checks the transport alone (sampling, Jacobians, TIR), without the compensation table.
    const Vec3d mean = medium_furnace(0.1f, Vec3f::Constant(20.0f), false, 16, false);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(mean[k], 1.0, kFurnaceTol) << "channel " << k;
}

TEST(PathTracer, WhiteFurnaceChromaticMediumChannelSplitIsUnbiased) {
    // One single-channel path per channel per sample: each is a grey walk, so far fewer spp
    // reach the same standard error as the spectral MIS below.
    const Vec3d mean = medium_furnace(0.1f, Vec3f(40.0f, 25.0f, 15.0f), true, 64, true, true);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(mean[k], 1.0, kFurnaceTol) << "channel " << k;
}

TEST(PathTracer, WhiteFurnaceChromaticMediumSpectralMisIsUnbiased) {
    // Per-channel mean free paths 40 / 25 / 15 mm: the throughput of each channel fluctuates
    // under the channel-sampled free flights; its mean must stay exactly L. The spectral MIS
    // weights are noisy (measured: ~0.6% standard error per channel at 96 spp), so 320 spp
    // puts the 1% tolerance at 3 standard errors.
    const Vec3d mean = medium_furnace(0.1f, Vec3f(40.0f, 25.0f, 15.0f), true, 320);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(mean[k], 1.0, kFurnaceTol) << "channel " << k;
}

TEST(PathTracer, RoughDielectricLosesEnergyWithoutCompensation) {
    // Why the compensation exists: the single-scattering model at skin roughness loses
    // > 5% in this furnace (measured 0.86).
    const Vec3d mean = medium_furnace(0.4f, Vec3f::Constant(20.0f), false, 8, false);
    EXPECT_LT(mean.mean(), 0.95);
}

TEST(DiffuseExit, EnergyConservingAndConsistentWithItsSampling) {
    // Weight 1 per sample, eval's pdf equal to sample's, and the density over the whole
    // sphere integrates to 1 (R reflected + 1 - R transmitted): the boundary neither creates
    // nor loses energy, which the furnaces above rely on.
    const float R = walk_exit_reflectance(1.4f);
    EXPECT_NEAR(R, 0.53, 0.01);  // Jensen et al. 2001 quote F_dr ~ 0.44 at 1.3, 0.53 at 1.4
    EXPECT_EQ(walk_exit_reflectance(1.0f), 0.0f);  // index-matched: no boundary
    const DiffuseExitBsdf exit{R};
    const Vec3f n = Vec3f(0.2f, 0.9f, -0.3f).normalized();
    const Vec3f wo = Vec3f(0.5f, 0.6f, 0.2f).normalized();
    Pcg32 rng(7);
    int transmitted = 0;
    constexpr int kSamples = 20000;
    for (int i = 0; i < kSamples; ++i) {
        const BsdfSample bs = exit.sample(wo, n, rng.uniform2(), rng.uniform());
        ASSERT_TRUE(bs.valid());
        EXPECT_FLOAT_EQ(bs.weight[0], 1.0f);
        EXPECT_EQ(bs.transmission, bs.wi.dot(n) < 0.0f);
        transmitted += bs.transmission ? 1 : 0;
        const BsdfEval e = exit.eval(wo, bs.wi, n);
        EXPECT_NEAR(e.pdf, bs.pdf, 1e-5f * bs.pdf);
        EXPECT_NEAR(e.f_cos[0], bs.pdf, 1e-5f * bs.pdf);
    }
    // Binomial: 4 standard errors of the transmitted fraction.
    EXPECT_NEAR(double(transmitted) / kSamples, 1.0 - R, 4.0 * std::sqrt(R * (1 - R) / kSamples));
    double integral = 0.0;  // midpoint rule in (cos theta, phi) about n
    const auto frame = shading::frame_from_normal<float>(n);
    constexpr int kN = 256;
    for (int i = 0; i < kN; ++i)
        for (int j = 0; j < kN; ++j) {
            const float z = -1.0f + 2.0f * (i + 0.5f) / kN,
                        phi = 2.0f * float(kPi) * (j + 0.5f) / kN;
            const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
            const Vec3f wi = frame.to_world(Vec3f(r * std::cos(phi), r * std::sin(phi), z));
            integral += exit.eval(wo, wi, n).pdf * (2.0 / kN) * (2.0 * kPi / kN);
        }
    EXPECT_NEAR(integral, 1.0, 1e-3);
}

TEST(DielectricAlbedo, TableMatchesFineQuadrature) {
    const auto table = DielectricAlbedoTable::get(1.4f);
    // Off-node points; bilinear interpolation of a smooth function + the 32^2 quadrature.
    constexpr double kTableTol = 0.005;
    for (bool inside : {false, true})
        for (float mu : {0.13f, 0.37f, 0.61f, 0.93f})
            for (float r : {0.05f, 0.23f, 0.41f, 0.77f}) {
                const float alpha = r * r;
                const double fine =
                    dielectric_directional_albedo(mu, alpha, inside ? 1 / 1.4f : 1.4f, 128);
                EXPECT_NEAR(table->albedo(mu, alpha, inside), fine, kTableTol)
                    << "mu " << mu << " r " << r << " inside " << inside;
                EXPECT_LE(fine, 1.0 + 1e-6);
            }
    // A smooth interface loses nothing.
    EXPECT_NEAR(dielectric_directional_albedo(0.7f, 1e-3f, 1.4f, 64), 1.0, 1e-3);
}

// ---- analytic Lambert sphere ----------------------------------------------------------------

// A Lambert sphere lit only by a small bright disk. Wherever the whole disk is above the
// horizon, Lo(n) = rho / pi * integral L(w) (n.w) dw = rho / pi * n . V with the vector
// irradiance V = integral L(w) w dw (exact: the cosine is linear in w over the disk).
TEST(PathTracer, LambertSphereUnderSmallDiskMatchesClosedForm) {
    const Vec3f light_dir = Vec3f(0.9f, 0.3f, 0.5f).normalized();
    const double disk_radius = 6.0 * kPi / 180.0;
    const float disk_L = 40.0f;
    const int W = 256, H = 128;
    const EnvMap env = env_from_function(W, H, [&](const Vec3f& d) -> Vec3f {
        return d.dot(light_dir) > std::cos(disk_radius) ? Vec3f::Constant(disk_L) : Vec3f::Zero();
    });
    // V from the pixels (piecewise constant); EnvMap::eval's bilinear tent preserves these
    // moments up to O(pixel^2) ~ 1e-3.
    Vec3d V = Vec3d::Zero();
    for (int j = 0; j < H; ++j)
        for (int i = 0; i < W; ++i)
            V += double(env.pixel(i, j)[0]) * env.pixel_solid_angle(j) *
                 env.pixel_direction(i, j).cast<double>();
    const float rho = 0.7f;
    const Asset sphere = sphere_asset("lambert", Vec3f::Constant(rho));
    RenderSettings s = quiet_settings(32);
    s.aovs = true;
    const Camera cam = front_camera(40);
    const PathTraceResult r = render_reference(sphere, env, cam, s);

    // Eligible pixels: the disk (plus half a pixel of bilinear fringe) fully above the
    // horizon, and not near the silhouette (where a pixel's footprint spans very different
    // normals and Lo is no longer linear over it).
    const double horizon_margin = std::sin(disk_radius + 2.0 * kPi / H);
    const int mask = r.aovs.channel_index("mask.Y"), normal = r.aovs.channel_index("normal.X");
    // Ratios rendered / closed form, binned by n.l so a wrong cosine falloff cannot hide in
    // the mean.
    constexpr int kBins = 4;
    double bin_sum[kBins] = {}, sum_ratio = 0.0;
    int bin_n[kBins] = {}, n = 0, dark = 0, dark_bad = 0;
    for (int y = 0; y < cam.height; ++y)
        for (int x = 0; x < cam.width; ++x) {
            const float* a = r.aovs.at(x, y);
            if (a[mask] < 0.5f) continue;
            const Vec3f nrm(a[normal], a[normal + 1], a[normal + 2]);
            const Vec3f to_cam = (cam.position - Vec3f(a[0], a[1], a[2])).normalized();
            if (nrm.dot(to_cam) < 0.4f) continue;
            const double nl = nrm.dot(light_dir);
            const double lum = r.beauty.rgb_at(x, y).mean();
            if (nl < -horizon_margin) {  // no light at all reaches these points
                ++dark;
                if (lum != 0.0) ++dark_bad;
                continue;
            }
            if (nl < horizon_margin) continue;
            const double ratio = lum / (rho * kInvPi * nrm.cast<double>().dot(V));
            const int b = std::min(kBins - 1, int(nl * kBins));
            bin_sum[b] += ratio;
            ++bin_n[b];
            sum_ratio += ratio;
            ++n;
        }
    ASSERT_GT(n, 200);
    ASSERT_GT(dark, 20);
    EXPECT_EQ(dark_bad, 0);
    // Mean: tessellation of the 128 x 64 sphere (~1e-3), the moment quadrature (~1e-3) and
    // noise (~0.3% over the pixels) -> 1%.
    EXPECT_NEAR(sum_ratio / n, 1.0, 0.01);
    // Per n.l bin (>= 30 pixels of ~6% noise each at 32 spp): 3%.
    for (int b = 0; b < kBins; ++b) {
        if (bin_n[b] < 30) continue;
        EXPECT_NEAR(bin_sum[b] / bin_n[b], 1.0, 0.03)
            << "n.l in [" << double(b) / kBins << ", " << double(b + 1) / kBins << "), " << bin_n[b]
            << " pixels";
    }
}

// ---- convergence ----------------------------------------------------------------------------

TEST(PathTracer, RmseFallsAsInverseSqrtSpp) {
    // A Lambert sphere under a disk plus a dim coloured sky: both strategies contribute.
    const Vec3f light_dir = Vec3f(-0.5f, 0.7f, 0.6f).normalized();
    const EnvMap env = env_from_function(64, 32, [&](const Vec3f& d) -> Vec3f {
        Vec3f L = Vec3f(0.2f, 0.3f, 0.5f) * (0.5f + 0.5f * d.y());
        if (d.dot(light_dir) > std::cos(0.25f)) L += Vec3f::Constant(10.0f);
        return L;
    });
    const Asset sphere = sphere_asset("lambert", Vec3f(0.8f, 0.6f, 0.4f));
    const Camera cam = front_camera(16, 28.0f);
    RenderSettings ref_s = quiet_settings(2048, 999);
    const PathTraceResult ref = PathTracer(sphere, env, ref_s).render(cam);
    const int spps[] = {4, 8, 16, 32, 64};
    std::vector<double> xs, ys;
    for (int spp : spps) {
        const PathTraceResult r = PathTracer(sphere, env, quiet_settings(spp, 7 + spp)).render(cam);
        double se = 0.0;
        for (size_t i = 0; i < r.beauty.pixels.size(); ++i) {
            const double d = double(r.beauty.pixels[i]) - ref.beauty.pixels[i];
            se += d * d;
        }
        xs.push_back(std::log(double(spp)));
        ys.push_back(0.5 * std::log(se / double(r.beauty.pixels.size())));
    }
    const double mx = std::accumulate(xs.begin(), xs.end(), 0.0) / xs.size();
    const double my = std::accumulate(ys.begin(), ys.end(), 0.0) / ys.size();
    double sxy = 0.0, sxx = 0.0;
    for (size_t i = 0; i < xs.size(); ++i) {
        sxy += (xs[i] - mx) * (ys[i] - my);
        sxx += (xs[i] - mx) * (xs[i] - mx);
    }
    EXPECT_NEAR(sxy / sxx, -0.5, 0.1);  // the issue's tolerance
}

// ---- determinism ----------------------------------------------------------------------------

TEST(PathTracer, SameSeedSameImageAtAnyThreadCount) {
    // Skin: the random walk, spectral channel choice and Russian roulette all draw numbers.
    const Asset sphere = sphere_asset("skin", Vec3f(0.8f, 0.6f, 0.5f), 0.05f);
    const Vec3f light_dir = Vec3f(0.6f, 0.5f, -0.6f).normalized();
    const EnvMap env = env_from_function(32, 16, [&](const Vec3f& d) -> Vec3f {
        return Vec3f::Constant(0.2f) +
               (d.dot(light_dir) > 0.9f ? Vec3f(20.0f, 18.0f, 15.0f) : Vec3f::Zero());
    });
    const Camera cam = front_camera(20, 20.0f, 0.3f);
    const RenderSettings s = quiet_settings(3, 1234);
    PathTraceResult one, two;
    {
        ThreadLimit limit(1);
        one = render_reference(sphere, env, cam, s);
    }
    {
        ThreadLimit limit(2);
        two = render_reference(sphere, env, cam, s);
    }
    ASSERT_EQ(one.beauty.pixels.size(), two.beauty.pixels.size());
    EXPECT_EQ(0, std::memcmp(one.beauty.pixels.data(), two.beauty.pixels.data(),
                             one.beauty.pixels.size() * sizeof(float)));
    EXPECT_EQ(one.rays, two.rays);
    // And the seed matters.
    const PathTraceResult other = render_reference(sphere, env, cam, quiet_settings(3, 4321));
    EXPECT_NE(0, std::memcmp(one.beauty.pixels.data(), other.beauty.pixels.data(),
                             one.beauty.pixels.size() * sizeof(float)));
}

TEST(PathTracer, TimeLimitStopsAtAWholePass) {
    const Asset sphere = sphere_asset("lambert", Vec3f::Constant(0.5f));
    const EnvMap env = EnvMap::constant(Vec3f::Ones());
    RenderSettings s = quiet_settings(1000000, 5);
    s.time_limit_s = 0.05;
    const Camera cam = front_camera(8);
    const PathTraceResult r = render_reference(sphere, env, cam, s);
    EXPECT_GE(r.spp_done, 1);
    EXPECT_LT(r.spp_done, s.spp);
    EXPECT_EQ(r.paths, int64_t(64) * r.spp_done);
    // Unbiased for the spp reached: identical to a render asked for exactly that many.
    const PathTraceResult exact = render_reference(sphere, env, cam, quiet_settings(r.spp_done, 5));
    EXPECT_EQ(0, std::memcmp(r.beauty.pixels.data(), exact.beauty.pixels.data(),
                             r.beauty.pixels.size() * sizeof(float)));
}

// ---- subsurface ---------------------------------------------------------------------------

// Estimates the bi-hemispherical (total) reflectance of the centre of a slab's top face under a
// uniform white environment: E over cosine-distributed view directions of Lo / L.
Vec3d slab_total_reflectance(const Asset& slab, int paths, uint64_t seed) {
    const EnvMap env = EnvMap::constant(Vec3f::Ones());
    RenderSettings s = quiet_settings(1, seed);
    PathTracer tracer(slab, env, s);
    const float top = slab.bounds().max().y();
    Pcg32 rng(seed);
    Vec3d sum = Vec3d::Zero();
    for (int i = 0; i < paths; ++i) {
        const Vec3f target(0.02f * (rng.uniform() - 0.5f), top, 0.02f * (rng.uniform() - 0.5f));
        const Vec3f l = sample_cosine_hemisphere(rng.uniform2());
        const Vec3f wo(l[0], l[2], l[1]);  // +z local -> +Y world
        const Ray ray{target + 0.5f * wo, -wo, 0.0f, std::numeric_limits<float>::infinity()};
        sum += tracer.radiance(ray, mix64(seed + i)).cast<double>();
    }
    return sum / double(paths);
}

TEST(Subsurface, IndexMatchedSlabReflectsTheTargetAlbedo) {
    // With an index-matched boundary (ior 1) the walk is crossed straight in and out (no diffuse
    // entry, no internal reflection), so the slab under cosine-distributed views is the table's
    // half-space under a cosine entry (reciprocity), and the inversion must give back the albedo
    // asked for. Slab 0.4 x 0.2 x 0.4 m with a 1 mm mean free path: hundreds of diffusion
    // lengths from the sides and bottom.
    Asset slab = slab_asset(Vec3f(0.4f, 0.2f, 0.4f));
    slab.material.type = "skin";
    slab.material.ior = 1.0f;
    slab.material.mfp_mm = Vec3f::Ones();
    for (float A : {0.3f, 0.6f, 0.85f}) {
        slab.material.albedo = Vec3f::Constant(A);
        const Vec3d R = slab_total_reflectance(slab, 20000, 11);
        // Each path returns ~1 (escaped) or ~0 (absorbed): standard error <= 0.5 / sqrt(20000)
        // = 0.0035; 3 of them plus the table's interpolation and noise (< 0.001).
        EXPECT_NEAR(R.mean(), A, 0.0135) << "A = " << A;
    }
}

TEST(Subsurface, SlabReflectanceRisesWithSingleScatteringAlbedo) {
    Asset slab = slab_asset(Vec3f(0.2f, 0.1f, 0.2f));
    slab.material.type = "skin";
    slab.material.ior = 1.4f;
    slab.material.roughness = 0.4f;
    slab.material.mfp_mm = Vec3f::Constant(1.0f);
    double prev = 0.0;
    for (float A : {0.1f, 0.3f, 0.5f, 0.7f, 0.9f}) {
        slab.material.albedo = Vec3f::Constant(A);
        const double R = slab_total_reflectance(slab, 4000, 3).mean();
        // Adjacent steps differ by > 0.05 in reflectance; the noise is ~0.01.
        EXPECT_GT(R, prev + 0.02) << "A = " << A
                                  << " (alpha = " << single_scattering_albedo(A, 1.4f) << ")";
        EXPECT_LT(R, 1.0);
        prev = R;
    }
}

// ---- the albedo convention (slab_albedo.h) ------------------------------------------------

// E_spec(wo): the share of the light the energy-compensated rough dielectric reflects, by a fine
// quadrature independent of the path tracer's compensation table.
double specular_albedo(float cos_o, float roughness, float ior) {
    return dielectric_directional_lobes(cos_o, shading::roughness_to_alpha(roughness), ior, 128)
        .reflected_share();
}

// What a thick slab shows under a uniform white environment: E_spec + (1 - E_spec) A.
double slab_law(double A, float cos_o, float roughness, float ior) {
    const double e = specular_albedo(cos_o, roughness, ior);
    return e + (1.0 - e) * A;
}

struct Estimate {
    Vec3d mean = Vec3d::Zero();
    Vec3d standard_error = Vec3d::Zero();
    PathStats stats;
};

// Mean radiance of `paths` samples along rays parallel to -wo that pass within `jitter` metres
// (a square across wo) of `target`, in parallel with a fixed chunking (deterministic). The
// jitter keeps every sample off one mesh vertex or edge, where a faceted sphere is a cone.
Estimate radiance_toward(const PathTracer& tracer, const Vec3f& target, const Vec3f& wo,
                         float jitter, int64_t paths, uint64_t seed) {
    const auto frame = shading::frame_from_normal<float>(wo);
    constexpr int64_t kChunk = 1024;
    const int64_t chunks = (paths + kChunk - 1) / kChunk;
    std::vector<Vec3d> sum(size_t(chunks), Vec3d::Zero()), sum2(size_t(chunks), Vec3d::Zero());
    std::vector<PathStats> stats(static_cast<size_t>(chunks), PathStats{});
    parallel_chunks(paths, kChunk, [&](int64_t c, int64_t p0, int64_t p1) {
        for (int64_t p = p0; p < p1; ++p) {
            const uint64_t path_seed = mix64(seed ^ mix64(uint64_t(p)));
            Pcg32 rng(~path_seed);
            const Vec2f j = rng.uniform2();
            const Vec3f o = target + 0.5f * wo +
                            jitter * (j[0] - 0.5f) * frame.to_world(Vec3f(1, 0, 0)) +
                            jitter * (j[1] - 0.5f) * frame.to_world(Vec3f(0, 1, 0));
            const Ray ray{o, -wo, 0.0f, std::numeric_limits<float>::infinity()};
            const Vec3d L = tracer.radiance(ray, path_seed, &stats[size_t(c)]).cast<double>();
            sum[size_t(c)] += L;
            sum2[size_t(c)] += L.cwiseProduct(L);
        }
    });
    Estimate e;
    Vec3d s2 = Vec3d::Zero();
    for (int64_t c = 0; c < chunks; ++c) {
        e.mean += sum[size_t(c)];
        s2 += sum2[size_t(c)];
        e.stats.rays += stats[size_t(c)].rays;
        e.stats.truncated_walks += stats[size_t(c)].truncated_walks;
        e.stats.leaked_walks += stats[size_t(c)].leaked_walks;
    }
    const double n = double(paths);
    e.mean /= n;
    for (int k = 0; k < 3; ++k)
        e.standard_error[k] = std::sqrt(std::max(0.0, s2[k] / n - e.mean[k] * e.mean[k]) / n);
    return e;
}

// The issue's bound on the slab law: 2% relative, and 0.005 absolute where 2% is smaller.
double slab_law_tolerance(double expected) { return std::max(0.02 * expected, 0.005); }

// Samples that put `tol` at 4.2 standard errors, from a pilot run's per-path variance (the
// next-event estimates at the exit make it larger than a 0 / 1 estimate's).
int64_t paths_for(const Estimate& pilot, int64_t pilot_paths, double tol) {
    const double var = pilot.standard_error[1] * pilot.standard_error[1] * double(pilot_paths);
    return std::max<int64_t>(pilot_paths, int64_t(std::ceil(17.64 * var / (tol * tol))));
}

TEST(SubsurfaceSlow, SlabShowsItsAlbedoUnderTheSpecularLayer) {
    // A slab lit by a uniform white environment returns E_spec(wo) + (1 - E_spec(wo)) A
    // whatever the view, the IOR and the roughness. 1000 mean free paths thick and 2000 wide:
    // semi-infinite for every albedo here (the diffusion length at A = 0.98 is ~150).
    Asset slab = slab_asset(Vec3f(2.0f, 1.0f, 2.0f));
    slab.material.type = "skin";
    slab.material.mfp_mm = Vec3f::Constant(1.0f);
    const EnvMap env = EnvMap::constant(Vec3f::Ones());
    const Vec3f top(0.0f, slab.bounds().max().y(), 0.0f);
    double worst = 0.0;
    std::vector<double> albedos = {0.02, 0.1, 0.3, 0.5, 0.7, 0.9, 0.98};
    std::vector<double> rel_sum(albedos.size(), 0.0);
    uint64_t seed = 100;
    for (float ior : {1.33f, 1.4f, 1.55f})
        for (float roughness : {0.2f, 0.5f, 0.8f})
            for (size_t a = 0; a < albedos.size(); ++a) {
                const double A = albedos[a];
                slab.material.ior = ior;
                slab.material.roughness = roughness;
                slab.material.albedo = Vec3f::Constant(float(A));
                const PathTracer tracer(slab, env, quiet_settings(1));
                for (float theta_deg : {0.0f, 45.0f, 70.0f}) {
                    const float theta = theta_deg * float(kPi / 180.0);
                    const Vec3f wo(std::sin(theta), std::cos(theta), 0.0f);
                    const double expected = slab_law(A, wo[1], roughness, ior);
                    const double tol = slab_law_tolerance(expected);
                    constexpr int64_t kPilot = 2000;
                    const Estimate pilot = radiance_toward(tracer, top, wo, 0.02f, kPilot, ++seed);
                    const Estimate e = radiance_toward(tracer, top, wo, 0.02f,
                                                       paths_for(pilot, kPilot, tol), ++seed);
                    const double L = e.mean[1];  // a grey medium: the channels are equal
                    ASSERT_LT(3.5 * e.standard_error[1], tol);  // the test resolves the law
                    EXPECT_NEAR(L, expected, tol) << "ior " << ior << " roughness " << roughness
                                                  << " A " << A << " view " << theta_deg << " deg";
                    worst = std::max(worst, std::abs(L - expected) / tol);
                    rel_sum[a] += (L - expected) / expected / 27.0;
                }
            }
    // The figures bench/RESULTS.md quotes: the worst case, and the mean relative deviation per
    // albedo over the 27 (IOR, roughness, view) cases.
    std::printf("slab law: worst deviation %.2f of the tolerance; mean relative deviation by A:",
                worst);
    for (size_t a = 0; a < albedos.size(); ++a) std::printf(" %.2f: %+.4f", albedos[a], rel_sum[a]);
    std::printf("\n");
}

TEST(SubsurfaceSlow, SphereCentreApproachesTheSlabAsItGrows) {
    // A sphere's surface curves away from the walk, which meets the boundary sooner than in a
    // slab and loses less light: the centre of a sphere of radius R shows the slab's figure
    // plus a curvature term of first order in mfp / R (measured +3.5% at R = 50 mean free
    // paths, and the same in an independent analytic-sphere walk). So R = 50 is above the slab
    // and within 5%, and the first-order extrapolation 2 L(100) - L(50) is the slab's figure.
    const double A = 0.5;
    const float ior = 1.4f, roughness = 0.4f;
    auto centre = [&](float mfp_mm, uint64_t seed) {
        Asset sphere = sphere_asset("skin", Vec3f::Constant(float(A)));
        sphere.material.ior = ior;
        sphere.material.roughness = roughness;
        sphere.material.mfp_mm = Vec3f::Constant(mfp_mm);
        const EnvMap env = EnvMap::constant(Vec3f::Ones());
        const PathTracer tracer(sphere, env, quiet_settings(1));
        // Over a 1 cm square at the centre (views within 3 degrees of the normal).
        return radiance_toward(tracer, Vec3f(0.0f, 0.0f, 0.1f), Vec3f(0.0f, 0.0f, 1.0f), 0.01f,
                               600000, seed)
            .mean[1];
    };
    const double slab = slab_law(A, 1.0f, roughness, ior);
    const double r50 = centre(2.0f, 1), r100 = centre(1.0f, 2);
    // The figures bench/RESULTS.md quotes; standard errors ~0.0006.
    std::printf("slab %.4f, sphere of 50 mfp %.4f, of 100 mfp %.4f\n", slab, r50, r100);
    EXPECT_GT(r50, slab);
    EXPECT_LT(r50, 1.05 * slab);
    EXPECT_GT(r50 - slab, 1.4 * (r100 - slab)) << "not first order in mfp / R";
    // Noise of the extrapolation ~0.0014 (4 standard errors 0.0058) and its second-order
    // residue ~0.002 (measured with the analytic sphere): 1.5%.
    EXPECT_NEAR(2.0 * r100 - r50, slab, 0.015 * slab);
}

TEST(PathTracerSlow, WhiteFurnaceAtSkinMeanFreePathsIsExact) {
    // A non-absorbing sphere with skin's own mean free paths (0.68 mm in blue: a walk needs
    // ~(100 / 0.68)^2 scattering events to cross it) returns the environment exactly, in the
    // default spectral-MIS walk: walks end by leaving, never at a cap. Channel-split samples
    // (grey walks) have the smaller variance: ~0.47 per path, from the next-event estimate at
    // the exit, so 1e5 of them put the tolerance at 3.5 standard errors.
    Asset sphere = sphere_asset("skin", Vec3f::Ones());
    sphere.material.ior = 1.4f;
    sphere.material.roughness = 0.4f;
    sphere.material.mfp_mm = Vec3f(3.67f, 1.37f, 0.68f);
    const EnvMap env = EnvMap::constant(Vec3f::Ones());
    RenderSettings settings = quiet_settings(1);
    settings.channel_split = true;
    const PathTracer tracer(sphere, env, settings);
    const Estimate e =
        radiance_toward(tracer, Vec3f(0.0f, 0.0f, 0.1f), Vec3f(0.0f, 0.0f, 1.0f), 0.02f, 100000, 5);
    EXPECT_EQ(e.stats.truncated_walks, 0);
    // A closed mesh leaks only where a scatter point lands within float rounding (~1e-8 m at
    // 0.1 m from the origin) of the boundary and so outside it: measured 1 in 3e5 paths here.
    // Such a walk is at the surface anyway and its light leaves; more would mean a real hole.
    EXPECT_LE(e.stats.leaked_walks, 3);
    constexpr double kTol = 0.005;  // the issue's bound
    for (int k = 0; k < 3; ++k) {
        ASSERT_LT(3.0 * e.standard_error[k], kTol) << "channel " << k;
        EXPECT_NEAR(e.mean[k], 1.0, kTol) << "channel " << k;
    }
}

TEST(Subsurface, ThinEarTransmitsMoreBackLightThanThickCheek) {
    // Light from below only (the lower hemisphere), viewed from straight above: all the light
    // reaching the camera went through the slab. Skin of Jensen 2001 (red travels furthest).
    const EnvMap back_light = env_from_function(8, 64, [](const Vec3f& d) -> Vec3f {
        return d.y() < 0.0f ? Vec3f::Ones() : Vec3f::Zero();
    });
    auto transmitted = [&](float thickness) {
        Asset slab = slab_asset(Vec3f(0.1f, thickness, 0.1f));
        slab.material.type = "skin";
        slab.material.albedo = Vec3f(0.8f, 0.6f, 0.5f);
        slab.material.mfp_mm = Vec3f(3.67f, 1.37f, 0.68f);
        PathTracer tracer(slab, back_light, quiet_settings(1));
        Pcg32 rng(9);
        Vec3d sum = Vec3d::Zero();
        constexpr int kPaths = 4000;
        for (int i = 0; i < kPaths; ++i) {
            const Vec3f o(0.01f * (rng.uniform() - 0.5f), 0.5f, 0.01f * (rng.uniform() - 0.5f));
            const Ray ray{o, Vec3f(0.0f, -1.0f, 0.0f), 0.0f,
                          std::numeric_limits<float>::infinity()};
            sum += tracer.radiance(ray, mix64(1000 + i)).cast<double>();
        }
        return Vec3d(sum / kPaths);
    };
    const Vec3d ear = transmitted(0.003f), cheek = transmitted(0.03f);
    EXPECT_GT(ear.mean(), 3.0 * cheek.mean())
        << "ear " << ear.transpose() << " cheek " << cheek.transpose();
    EXPECT_GT(ear[0], ear[2]);  // red glows through, blue is absorbed
}

TEST(PathTracer, WithoutInterreflectionConvexIsUnchangedAndACornerIsDarker) {
    const EnvMap env = EnvMap::constant(Vec3f::Ones());
    RenderSettings s = quiet_settings(16, 3);
    s.aovs = true;
    RenderSettings off = s;
    off.interreflection = false;
    // A convex body cannot see itself: the same image, sample for sample, for every material.
    for (const char* type : {"lambert", "skin"}) {
        const Asset sphere = sphere_asset(type, Vec3f(0.8f, 0.6f, 0.5f));
        const PathTraceResult a = render_reference(sphere, env, front_camera(12), s);
        const PathTraceResult b = render_reference(sphere, env, front_camera(12), off);
        EXPECT_EQ(0, std::memcmp(a.beauty.pixels.data(), b.beauty.pixels.data(),
                                 a.beauty.pixels.size() * sizeof(float)))
            << type;
    }
    // A white Lambert floor with a wall along one edge (an L in cross-section): in a uniform
    // environment with albedo 0.8, the floor next to the wall sees the wall where it would see
    // the sky, and the bounce makes up most of that light; without it the floor by the wall
    // gets only the sky's share, half of it at the wall's foot. Measured: 0.737 with the bounce,
    // 0.564 without (x 1.31) over the visible pixels.
    Asset corner = slab_asset(Vec3f(0.2f, 0.02f, 0.2f));
    Mesh wall = make_slab(Vec3f(0.02f, 0.2f, 0.2f));
    const int base = int(corner.mesh.positions.size());
    for (size_t i = 0; i < wall.positions.size(); ++i) {
        corner.mesh.positions.push_back(wall.positions[i] + Vec3f(-0.09f, 0.11f, 0.0f));
        corner.mesh.normals.push_back(wall.normals[i]);
        corner.mesh.uvs.push_back(wall.uvs[i]);
    }
    for (const Vec3i& t : wall.triangles)
        corner.mesh.triangles.push_back(t + Vec3i::Constant(base));
    corner.mesh.tangents.clear();
    finalize_mesh(corner.mesh, corner.report, "corner");
    corner.material.type = "lambert";
    corner.material.albedo = Vec3f::Constant(0.8f);
    Camera cam;
    cam.position = Vec3f(0.15f, 0.25f, 0.0f);
    cam.look_at = Vec3f(-0.05f, 0.01f, 0.0f);
    cam.width = cam.height = 16;
    s.spp = off.spp = 64;
    const Vec3d with = masked_mean(render_reference(corner, env, cam, s));
    const Vec3d without = masked_mean(render_reference(corner, env, cam, off));
    std::printf("corner: %.3f with the bounce, %.3f without\n", with.mean(), without.mean());
    EXPECT_GT(with.mean(), 1.1 * without.mean())
        << with.transpose() << " / " << without.transpose();
    EXPECT_LT(with.mean(), 1.0) << "a white furnace bound: albedo 0.8 reflects less than L";
}

// ---- AOVs, inputs, open meshes ------------------------------------------------------------

TEST(PathTracer, AovsDescribeTheVisibleSurface) {
    const Asset sphere = sphere_asset("lambert", Vec3f(0.2f, 0.4f, 0.6f));
    RenderSettings s = quiet_settings(1);
    s.aovs = true;
    const Camera cam = front_camera(16);
    const PathTraceResult r = render_reference(sphere, EnvMap::constant(Vec3f::Ones()), cam, s);
    ASSERT_EQ(r.aovs.width, 16);
    const int pos = r.aovs.channel_index("position.X"), ng = r.aovs.channel_index("normal_geo.X");
    const int alb = r.aovs.channel_index("albedo.R"), mask = r.aovs.channel_index("mask.Y");
    const int depth = r.aovs.channel_index("depth.Z"), uv = r.aovs.channel_index("uv.U");
    ASSERT_TRUE(pos >= 0 && ng >= 0 && alb >= 0 && mask >= 0 && depth >= 0 && uv >= 0);
    EXPECT_EQ(r.aovs.at(8, 8)[mask], 1.0f);
    EXPECT_EQ(r.aovs.at(0, 0)[mask], 0.0f);
    EXPECT_EQ(r.aovs.at(0, 0)[depth], 0.0f);
    const float* c = r.aovs.at(8, 8);
    const Vec3f p(c[pos], c[pos + 1], c[pos + 2]);
    EXPECT_NEAR(p.norm(), 0.1f, 1e-3f);                                        // on the sphere
    EXPECT_GT(Vec3f(c[ng], c[ng + 1], c[ng + 2]).dot(p.normalized()), 0.99f);  // outward
    EXPECT_NEAR(c[depth], 0.5f - p.z(), 1e-5f);  // along the view axis (-Z)
    EXPECT_NEAR(c[alb + 2], 0.6f, 1e-6f);
    EXPECT_TRUE(c[uv] >= 0.0f && c[uv] <= 1.0f);
}

TEST(PathTracer, RejectsBadSettingsAndInputs) {
    const Asset sphere = sphere_asset("lambert", Vec3f::Ones());
    const EnvMap env = EnvMap::constant(Vec3f::Ones());
    const Camera cam = front_camera(4);
    RenderSettings s = quiet_settings(0);
    EXPECT_THROW(render_reference(sphere, env, cam, s), Error);
    s = quiet_settings(1);
    s.max_depth = 0;
    EXPECT_THROW(render_reference(sphere, env, cam, s), Error);
    s = quiet_settings(1);
    s.time_limit_s = -1.0;
    EXPECT_THROW(render_reference(sphere, env, cam, s), Error);
    Asset empty = sphere;
    empty.mesh.triangles.clear();
    EXPECT_THROW(render_reference(empty, env, cam, quiet_settings(1)), Error);
    Asset bad_material = sphere;
    bad_material.material.type = "velvet";
    EXPECT_THROW(render_reference(bad_material, env, cam, quiet_settings(1)), Error);
}

TEST(PathTracer, OpenMeshWalksLeakAndStayFinite) {
    Asset plane = make_procedural_asset("plane", 0.0f, Vec3f(0.2f, 0.0f, 0.2f), "test plane");
    plane.material.type = "skin";
    ASSERT_FALSE(plane.is_closed());
    Camera cam;
    cam.position = Vec3f(0.0f, 0.4f, 0.2f);
    cam.look_at = Vec3f::Zero();
    cam.width = cam.height = 8;
    const PathTraceResult r =
        render_reference(plane, EnvMap::constant(Vec3f::Ones()), cam, quiet_settings(4));
    EXPECT_GT(r.leaked_walks, 0);
    for (float v : r.beauty.pixels) ASSERT_TRUE(std::isfinite(v));
}

}  // namespace
}  // namespace lsf::data
