// The SIMD light sums (model/shading_light_sums.h) against the templated scalar shade_light_sums
// of model/shading_model.h (the reference), for every instruction set the machine runs, on random
// inputs and on the edge cases: n . wo <= 0, grazing lights, roughness 0 (the alpha clamp), a
// lobe peak, sigma 0 / large, visibility 0 / partial / null, TIR (eta < 1), terms off, K = 0 and
// K not a multiple of the lane count. Also: culling and the visibility-cache bits change no bit,
// and the AVX-512 kernel (sixteen lights a step) gives the AVX2 kernel's results bit for bit.
#include "model/shading_light_sums.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace lsf {
namespace {

// The kernel regroups GGX D x Smith x Fresnel into one quotient and sums in eight lanes: a few
// float roundings per light (~1e-7 each) and another summation order. Against the double
// reference fed the same float inputs, the sums agree to this, relative...
constexpr double kRelTol = 1e-5;
// ... plus what the problem's own conditioning allows: how much the double reference moves when
// n and wo move by this many float ulps (their rounding as float inputs). At grazing incidence,
// near the critical angle of eta < 1 or on a near-delta lobe (alpha = 1e-3) a float unit vector
// carries a relative uncertainty of the result far above 1e-5, for any float kernel: there the
// scalar template in float is off by up to 200% (its 1 - (n.h)^2 cancels), this kernel by
// < 1e-4, and both are measured against that allowance.
constexpr double kInputUlps = 2.0;
constexpr int kPerturbations = 4;
// A floor for results that are 0 only by cancellation (eta = 1: F = 0 from c - eta ct): float
// leaves rounding squared, ~1e-14 of the lights' scale sum_k V_k L_k (s f_peak + 1).
constexpr double kAbsTolOfScale = 1e-12;
const SimdIsa kIsas[] = {SimdIsa::Portable, SimdIsa::Avx2, SimdIsa::Avx512};

struct Case {
    std::string label;
    ShadeInputs<float> in;
    std::vector<Vec3f> dirs, L;
    std::vector<float> V;  // empty: null visibility
    LightsView view() const { return {int(dirs.size()), dirs.data(), L.data()}; }
    const float* vis() const { return V.empty() ? nullptr : V.data(); }
};

Vec3f random_unit(std::mt19937& rng) {
    std::normal_distribution<float> g(0.0f, 1.0f);
    Vec3f v;
    do v = Vec3f(g(rng), g(rng), g(rng));
    while (v.squaredNorm() < 1e-6f);
    return v.normalized();
}

// A unit direction at cosine `c` to n (random azimuth).
Vec3f at_cosine(const Vec3f& n, float c, std::mt19937& rng) {
    Vec3f t = random_unit(rng);
    t = (t - n * n.dot(t)).normalized();
    return (c * n + std::sqrt(std::max(0.0f, 1.0f - c * c)) * t).normalized();
}

Case random_case(uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    Case cs;
    cs.label = "random seed " + std::to_string(seed);
    ShadeInputs<float>& in = cs.in;
    in.n = random_unit(rng);
    in.wo = at_cosine(in.n, u(rng) < 0.05f ? -0.3f * u(rng) : 0.02f + 0.98f * u(rng), rng);
    in.albedo = Vec3f(u(rng), u(rng), u(rng));
    const float r = u(rng);
    in.roughness = r < 0.1f ? 0.0f : r < 0.2f ? 0.02f : 1.2f * u(rng);
    in.roughness_factor = 0.6f + 1.1f * u(rng);
    const float e = u(rng);
    in.eta = e < 0.1f ? 0.75f : e < 0.2f ? 1.02f : 1.2f + 0.6f * u(rng);
    in.specular = u(rng) < 0.1f ? 0.0f : 2.0f * u(rng);
    for (int c = 0; c < 3; ++c) {
        const float s = u(rng);
        in.sigma[c] = s < 0.2f   ? 0.0f
                      : s < 0.3f ? 40.0f * u(rng)
                      : s < 0.4f ? -0.5f
                                 : 2.5f * u(rng);
    }
    in.terms.surface = u(rng) > 0.05f;
    in.terms.subsurface = u(rng) > 0.05f;
    const int Ks[] = {0, 1, 3, 7, 8, 9, 15, 16, 17, 64, 145, 256};
    const int K = Ks[rng() % (sizeof(Ks) / sizeof(Ks[0]))];
    const int vis_mode = int(rng() % 3);  // null, binary, partial
    for (int k = 0; k < K; ++k) {
        const float kind = u(rng);
        Vec3f w;
        if (kind < 0.1f) {  // grazing, either side
            w = at_cosine(in.n, (u(rng) - 0.5f) * 2e-3f, rng);
        } else if (kind < 0.2f) {  // near the mirror direction: the lobe's peak
            const Vec3f mirror = 2.0f * in.n.dot(in.wo) * in.n - in.wo;
            w = (mirror + 1e-3f * u(rng) * random_unit(rng)).normalized();
        } else if (kind < 0.25f) {  // nearly opposite the viewer
            w = (-in.wo + 1e-2f * random_unit(rng)).normalized();
        } else {
            w = random_unit(rng);
        }
        cs.dirs.push_back(w);
        cs.L.push_back(Vec3f(u(rng), u(rng), u(rng)) * (u(rng) < 0.1f ? 1e3f : 1.0f));
        const float v = u(rng);
        if (vis_mode == 1) cs.V.push_back(v < 0.3f ? 0.0f : 1.0f);
        if (vis_mode == 2) cs.V.push_back(v < 0.2f ? 0.0f : v < 0.6f ? u(rng) : 1.0f);
    }
    in.visibility = cs.vis();
    return cs;
}

ShadeInputs<double> to_double(const ShadeInputs<float>& f) {
    ShadeInputs<double> d;
    d.n = f.n.cast<double>();
    d.wo = f.wo.cast<double>();
    d.albedo = f.albedo.cast<double>();
    d.roughness = f.roughness;
    d.eta = f.eta;
    d.specular = f.specular;
    d.sigma = f.sigma.cast<double>();
    d.roughness_factor = f.roughness_factor;
    d.visibility = f.visibility;
    d.terms = f.terms;
    return d;
}

// The double reference of a case and its tolerance per channel (see kInputUlps).
struct Reference {
    LightSums<double> sums;
    Vec3d tol_surface, tol_subsurface;
};

ShadeInputs<double> perturbed(const ShadeInputs<double>& in, std::mt19937& rng) {
    ShadeInputs<double> p = in;
    auto nudge = [&](double x) {
        return x * (1.0 + (rng() % 2 ? 1.0 : -1.0) * kInputUlps * 0x1p-24);
    };
    for (int i = 0; i < 3; ++i) {
        p.n[i] = nudge(p.n[i]);
        p.wo[i] = nudge(p.wo[i]);
    }
    return p;
}

// sum_k V_k L_kc (s f_peak + 1), f_peak = 1 / (4 pi alpha^2): the scale of the sums.
Vec3d magnitude_scale(const Case& cs) {
    const double a = shading::roughness_to_alpha(double(cs.in.roughness * cs.in.roughness_factor));
    const double f_peak = 1.0 / (4.0 * kPi * a * a);
    Vec3d m = Vec3d::Zero();
    for (size_t k = 0; k < cs.dirs.size(); ++k) {
        const double V = cs.V.empty() ? 1.0 : cs.V[k];
        for (int c = 0; c < 3; ++c) m[c] += V * cs.L[k][c] * (cs.in.specular * f_peak + 1.0);
    }
    return m;
}

Reference reference(const Case& cs) {
    const ShadeInputs<double> ind = to_double(cs.in);
    Reference r;
    r.sums = shade_light_sums(ind, detail::shade_common(ind), cs.view(), false);
    Vec3d ds = Vec3d::Zero(), dd = Vec3d::Zero();
    std::mt19937 rng(12345);
    for (int t = 0; t < kPerturbations; ++t) {
        const ShadeInputs<double> p = perturbed(ind, rng);
        const LightSums<double> q = shade_light_sums(p, detail::shade_common(p), cs.view(), false);
        for (int c = 0; c < 3; ++c) {
            ds[c] = std::max(ds[c], std::abs(q.surface[c] - r.sums.surface[c]));
            dd[c] = std::max(dd[c], std::abs(q.subsurface[c] - r.sums.subsurface[c]));
        }
    }
    const Vec3d scale = kAbsTolOfScale * magnitude_scale(cs);
    for (int c = 0; c < 3; ++c) {
        r.tol_surface[c] = kRelTol * std::abs(r.sums.surface[c]) + ds[c] + scale[c];
        r.tol_subsurface[c] = kRelTol * std::abs(r.sums.subsurface[c]) + dd[c] + scale[c];
    }
    return r;
}

void expect_sums_close(const LightSums<float>& got, const Reference& want,
                       const std::string& what) {
    for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(got.surface[c], want.sums.surface[c], want.tol_surface[c])
            << what << " surface ch " << c;
        EXPECT_NEAR(got.subsurface[c], want.sums.subsurface[c], want.tol_subsurface[c])
            << what << " subsurface ch " << c;
    }
}

void expect_sums_identical(const LightSums<float>& a, const LightSums<float>& b,
                           const std::string& what) {
    for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(a.surface[c], b.surface[c]) << what << " surface ch " << c;
        EXPECT_EQ(a.subsurface[c], b.subsurface[c]) << what << " subsurface ch " << c;
    }
}

void check_case(const Case& cs) {
    const Reference want = reference(cs);
    const detail::ShadeCommon<float> c = detail::shade_common(cs.in);
    for (LightOrder order : {LightOrder::Given, LightOrder::Spatial}) {
        const LightsSoA soa(cs.view(), nullptr, order);
        ASSERT_EQ(soa.source.size(), cs.dirs.size());
        std::vector<float> V;  // the visibility in the SoA's order
        for (int s : soa.source) V.push_back(cs.V.empty() ? 1.0f : cs.V[size_t(s)]);
        LightVisibility vis;
        vis.dense = V.data();
        for (SimdIsa isa : kIsas) {
            const std::string what = cs.label + " [" + simd_isa_name(isa) +
                                     (order == LightOrder::Spatial ? ", spatial order]" : "]");
            LightSumCounts on, off;
            const LightSums<float> culled =
                shade_light_sums_simd(cs.in, c, soa, vis, true, &on, isa);
            const LightSums<float> full =
                shade_light_sums_simd(cs.in, c, soa, vis, false, &off, isa);
            expect_sums_close(culled, want, what);
            expect_sums_identical(culled, full, what + " cull on vs off");
            if (c.cos_o > 0.0f) {
                EXPECT_EQ(on.contributing + on.below_horizon + on.occluded, cs.view().K) << what;
                EXPECT_EQ(off.lanes, (cs.view().K + 7) / 8 * 8) << what;  // every block
            }
            EXPECT_EQ(on.contributing, off.contributing) << what;
            EXPECT_LE(on.lanes, off.lanes) << what;
        }
    }
}

// The spatial order is a permutation whose blocks are tight on the sphere: for lights spread
// over the whole sphere, a random horizon leaves far fewer blocks to evaluate than in a random
// order.
TEST(ShadeLightSumsSimd, SpatialOrderSkipsBlocks) {
    std::mt19937 rng(3);
    std::vector<Vec3f> dirs, L;
    for (int k = 0; k < 256; ++k) {
        dirs.push_back(random_unit(rng));
        L.push_back(Vec3f(1, 1, 1));
    }
    const LightsView view{256, dirs.data(), L.data()};
    const LightsSoA given(view, nullptr), spatial(view, nullptr, LightOrder::Spatial);
    std::vector<int> sorted = spatial.source;
    std::sort(sorted.begin(), sorted.end());
    for (int k = 0; k < 256; ++k) ASSERT_EQ(sorted[size_t(k)], k);
    int64_t lanes_given = 0, lanes_spatial = 0;
    for (int t = 0; t < 100; ++t) {
        ShadeInputs<float> in;
        in.n = random_unit(rng);
        in.wo = in.n;
        in.terms.subsurface = false;  // horizon n . w > 0
        const detail::ShadeCommon<float> c = detail::shade_common(in);
        LightSumCounts a, b;
        shade_light_sums_simd(in, c, given, true, &a);
        shade_light_sums_simd(in, c, spatial, true, &b);
        EXPECT_EQ(a.contributing, b.contributing);
        lanes_given += a.lanes;
        lanes_spatial += b.lanes;
    }
    EXPECT_LT(double(lanes_spatial), 0.8 * double(lanes_given))
        << lanes_spatial << " vs " << lanes_given << " lanes";
}

TEST(ShadeLightSumsSimd, MatchesTheScalarTemplateOnRandomInputs) {
    for (uint32_t seed = 0; seed < 3000; ++seed) check_case(random_case(seed));
}

TEST(ShadeLightSumsSimd, EdgeCases) {
    std::mt19937 rng(7);
    Case base = random_case(11);
    while (base.dirs.size() < 20) base = random_case(uint32_t(rng()));
    base.in.terms = ShadeTerms{};
    base.in.n = Vec3f(0, 0, 1);
    base.in.wo = Vec3f(0.6f, 0, 0.8f);
    base.in.sigma = Vec3f(0.7f, 0.3f, 1.5f);

    auto run = [&](Case cs, const std::string& label) {
        cs.label = label;
        cs.in.visibility = cs.vis();
        check_case(cs);
    };
    Case c = base;
    c.in.wo = Vec3f(0.6f, 0, -0.8f);
    run(c, "n . wo < 0");
    c.in.wo = Vec3f(1, 0, 0);
    run(c, "n . wo = 0");
    c = base;
    c.in.wo = Vec3f(std::sqrt(1.0f - 1e-6f), 0, 1e-3f);
    run(c, "grazing viewer");
    c = base;
    for (Vec3f& d : c.dirs) d = Vec3f(d.x(), d.y(), 1e-4f * d.z()).normalized();
    run(c, "grazing lights");
    c = base;
    c.in.roughness = 0.0f;
    run(c, "roughness 0 (alpha clamp)");
    c.dirs[0] = Vec3f(-0.6f, 0, 0.8f);  // the mirror direction: D at its 1 / (pi alpha^2) peak
    run(c, "roughness 0 at the peak");
    c = base;
    c.in.sigma = Vec3f::Zero();
    run(c, "sigma 0");
    c.in.sigma = Vec3f(50.0f, 200.0f, 1e4f);
    run(c, "sigma large");
    c = base;
    c.V.assign(c.dirs.size(), 0.0f);
    run(c, "visibility 0");
    for (size_t k = 0; k < c.V.size(); ++k) c.V[k] = float(k % 4) / 3.0f;
    run(c, "visibility partial");
    c.V.clear();
    run(c, "visibility null");
    c = base;
    c.in.eta = 0.7f;
    run(c, "eta < 1 (total internal reflection)");
    c.in.eta = 1.0f;
    run(c, "eta 1");
    c = base;
    c.in.terms.surface = false;
    run(c, "surface off");
    c = base;
    c.in.terms.subsurface = false;
    run(c, "subsurface off");
    c.in.terms.surface = false;
    run(c, "both off");
    for (int K : {0, 1, 5, 8, 9, 19}) {
        c = base;
        c.dirs.resize(size_t(K));
        c.L.resize(size_t(K));
        c.V.resize(c.V.empty() ? 0 : size_t(K));
        run(c, "K = " + std::to_string(K));
    }
}

TEST(ShadeLightSumsSimd, KZeroAndBackfacingGiveZero) {
    Case c = random_case(3);
    c.dirs.clear();
    c.L.clear();
    c.V.clear();
    c.in.visibility = nullptr;
    const LightsSoA soa(c.view(), nullptr);
    const detail::ShadeCommon<float> common = detail::shade_common(c.in);
    for (SimdIsa isa : kIsas) {
        LightSumCounts n;
        const LightSums<float> s = shade_light_sums_simd(c.in, common, soa, true, &n, isa);
        for (int ch = 0; ch < 3; ++ch) EXPECT_EQ(s.surface[ch] + s.subsurface[ch], 0.0f);
        EXPECT_EQ(n.lanes, 0);
    }
}

// The visibility-cache bits interpolated in the kernel (from the cache rows, or from the
// per-vertex light bits) equal VisibilityCache::interpolated's values passed densely, bit for
// bit, with and without culling.
TEST(ShadeLightSumsSimd, CacheBitsEqualDenseVisibility) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    constexpr int kCandidates = 800, kWords = (kCandidates + 63) / 64;
    for (int trial = 0; trial < 200; ++trial) {
        Case cs = random_case(uint32_t(1000 + trial));
        const int K = int(cs.dirs.size());
        std::vector<int> cand(static_cast<size_t>(K));
        for (int& v : cand) v = int(rng() % kCandidates);
        std::vector<uint64_t> rows[3];
        for (auto& r : rows) {
            r.resize(kWords);
            for (uint64_t& w : r) w = (uint64_t(rng()) << 32) ^ rng();
        }
        const float b0 = u(rng), b1 = (1.0f - b0) * u(rng), b2 = 1.0f - b0 - b1;
        std::vector<float> dense(static_cast<size_t>(K));
        for (int k = 0; k < K; ++k) {
            auto bit = [&](int v) {
                return float((rows[v][size_t(cand[k] >> 6)] >> (cand[k] & 63)) & 1u);
            };
            dense[size_t(k)] = b0 * bit(0) + b1 * bit(1) + b2 * bit(2);
        }
        const LightsSoA soa(cs.view(), cand.data());
        LightVisibility bits;
        for (int v = 0; v < 3; ++v) bits.rows[v] = rows[v].data();
        bits.bary[0] = b0;
        bits.bary[1] = b1;
        bits.bary[2] = b2;
        LightVisibility dv;
        dv.dense = dense.data();
        const detail::ShadeCommon<float> c = detail::shade_common(cs.in);
        for (SimdIsa isa : kIsas) {
            const std::string what = cs.label + " [" + simd_isa_name(isa) + "]";
            // The per-vertex light bits: the cache bits in the lights' order.
            std::vector<uint8_t> lb[3];
            LightVisibility bytes;
            for (int v = 0; v < 3; ++v) {
                lb[v].assign(size_t(light_bit_bytes(soa)), 0xAB);
                light_visibility_bits(soa, rows[v].data(), lb[v].data(), isa);
                for (int k = 0; k < light_bit_bytes(soa) * 8; ++k) {
                    const bool want_bit =
                        k < K &&
                        ((rows[v][size_t(cand[size_t(k)] >> 6)] >> (cand[size_t(k)] & 63)) & 1u);
                    ASSERT_EQ(bool((lb[v][size_t(k >> 3)] >> (k & 7)) & 1u), want_bit)
                        << what << " light " << k;
                }
                bytes.light_bits[v] = lb[v].data();
                bytes.bary[v] = bits.bary[v];
            }
            const LightSums<float> ref =
                shade_light_sums_simd(cs.in, c, soa, dv, false, nullptr, isa);
            for (bool cull : {false, true}) {
                expect_sums_identical(
                    shade_light_sums_simd(cs.in, c, soa, bits, cull, nullptr, isa), ref, what);
                expect_sums_identical(
                    shade_light_sums_simd(cs.in, c, soa, bytes, cull, nullptr, isa), ref,
                    what + " light bits");
            }
        }
    }
}

// The AVX-512 kernel against the AVX2 kernel: the same bits and the same counts (lanes aside: a
// step of sixteen is evaluated when either of its blocks has a live light), for dense, cache-row
// and light-bit visibility, with and without culling, on K of every residue mod 16, lights in
// both orders (the spatial order culls whole blocks, and steps with one culled block), and the
// same per-vertex light bits and horizon lists.
TEST(ShadeLightSumsSimd, Avx512EqualsAvx2BitForBit) {
    if (resolve_simd_isa(SimdIsa::Avx512) != SimdIsa::Avx512 ||
        resolve_simd_isa(SimdIsa::Avx2) != SimdIsa::Avx2)
        GTEST_SKIP() << "this CPU or build has no AVX-512 kernel";
    std::mt19937 rng(17);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    constexpr int kCandidates = 800, kWords = (kCandidates + 63) / 64;
    int64_t steps_with_one_culled_block = 0;
    for (uint32_t trial = 0; trial < 1500; ++trial) {
        Case cs = random_case(5000 + trial);
        // K of every residue mod 16, 0 to 80, and the realistic 256.
        const int K = trial % 10 == 9 ? 256 : int(trial % 81);
        while (int(cs.dirs.size()) < K) {
            cs.dirs.push_back(random_unit(rng));
            cs.L.push_back(Vec3f(u(rng), u(rng), u(rng)));
            if (!cs.V.empty()) cs.V.push_back(u(rng) < 0.3f ? 0.0f : u(rng));
        }
        cs.dirs.resize(size_t(K));
        cs.L.resize(size_t(K));
        if (!cs.V.empty()) cs.V.resize(size_t(K));
        cs.in.visibility = cs.vis();
        std::vector<int> cand(static_cast<size_t>(K));
        for (int& v : cand) v = int(rng() % kCandidates);
        std::vector<uint64_t> rows[3];
        for (auto& r : rows) {
            r.resize(kWords);
            for (uint64_t& w : r) w = (uint64_t(rng()) << 32) ^ rng() ^ (uint64_t(rng()) << 16);
        }
        const detail::ShadeCommon<float> c = detail::shade_common(cs.in);
        for (LightOrder order : {LightOrder::Given, LightOrder::Spatial}) {
            const LightsSoA soa(cs.view(), cand.data(), order);
            const std::string what = cs.label + " K " + std::to_string(K) +
                                     (order == LightOrder::Spatial ? " spatial" : " given");
            std::vector<float> V;
            for (int s : soa.source) V.push_back(cs.V.empty() ? 1.0f : cs.V[size_t(s)]);
            LightVisibility dense, cache_rows, light_bits;
            dense.dense = V.data();
            std::vector<uint8_t> lb[2][3];  // [avx2, avx512][vertex]
            const float b0 = u(rng), b1 = (1.0f - b0) * u(rng), bary[3] = {b0, b1, 1 - b0 - b1};
            for (int v = 0; v < 3; ++v) {
                cache_rows.rows[v] = rows[v].data();
                cache_rows.bary[v] = light_bits.bary[v] = bary[v];
                for (int i = 0; i < 2; ++i) {
                    lb[i][v].assign(size_t(light_bit_bytes(soa)), 0xAB);
                    light_visibility_bits(soa, rows[v].data(), lb[i][v].data(),
                                          i ? SimdIsa::Avx512 : SimdIsa::Avx2);
                }
                ASSERT_EQ(lb[0][v], lb[1][v]) << what << " light bits of vertex " << v;
                light_bits.light_bits[v] = lb[1][v].data();
            }
            for (const LightVisibility* vis : {&dense, &cache_rows, &light_bits})
                for (bool cull : {true, false}) {
                    const std::string w = what +
                                          (vis == &dense        ? " dense"
                                           : vis == &cache_rows ? " cache rows"
                                                                : " light bits") +
                                          (cull ? " cull" : " no cull");
                    LightSumCounts n2, n5;
                    const LightSums<float> a =
                        shade_light_sums_simd(cs.in, c, soa, *vis, cull, &n2, SimdIsa::Avx2);
                    const LightSums<float> b =
                        shade_light_sums_simd(cs.in, c, soa, *vis, cull, &n5, SimdIsa::Avx512);
                    expect_sums_identical(b, a, w);
                    EXPECT_EQ(n5.contributing, n2.contributing) << w;
                    EXPECT_EQ(n5.below_horizon, n2.below_horizon) << w;
                    EXPECT_EQ(n5.occluded, n2.occluded) << w;
                    if (cull) {
                        EXPECT_GE(n5.lanes, n2.lanes) << w;
                        EXPECT_LE(n5.lanes, 2 * n2.lanes + 8) << w;
                        steps_with_one_culled_block += n5.lanes > n2.lanes;
                    } else {
                        EXPECT_EQ(n5.lanes, n2.lanes) << w;
                    }
                }
            std::vector<int> h2(size_t(K) + 1, -1), h5(size_t(K) + 1, -1);
            const int m2 = lights_above_horizon(cs.in, c, soa, h2.data(), SimdIsa::Avx2);
            const int m5 = lights_above_horizon(cs.in, c, soa, h5.data(), SimdIsa::Avx512);
            EXPECT_EQ(m5, m2) << what;
            EXPECT_EQ(h5, h2) << what << " horizon list";
        }
    }
    // The inputs did exercise a step whose one block is culled and the other not.
    EXPECT_GT(steps_with_one_culled_block, 0);
}

// lights_above_horizon keeps exactly the lights the kernel does not cull for the horizon.
TEST(ShadeLightSumsSimd, HorizonListMatchesTheKernel) {
    for (uint32_t seed = 0; seed < 300; ++seed) {
        Case cs = random_case(seed);
        cs.V.clear();
        cs.in.visibility = nullptr;
        const LightsSoA soa(cs.view(), nullptr);
        const detail::ShadeCommon<float> c = detail::shade_common(cs.in);
        for (SimdIsa isa : kIsas) {
            std::vector<int> idx(cs.dirs.size());
            const int m = lights_above_horizon(cs.in, c, soa, idx.data(), isa);
            LightSumCounts n;
            shade_light_sums_simd(cs.in, c, soa, true, &n, isa);
            EXPECT_EQ(m, n.contributing) << cs.label;
            for (int q = 1; q < m; ++q) EXPECT_LT(idx[size_t(q - 1)], idx[size_t(q)]);
            // Only the listed lights, visible, give the same sums as every light visible.
            std::vector<float> V(cs.dirs.size(), 0.0f);
            for (int q = 0; q < m; ++q) V[size_t(idx[size_t(q)])] = 1.0f;
            LightVisibility dv;
            dv.dense = V.data();
            expect_sums_identical(shade_light_sums_simd(cs.in, c, soa, dv, true, nullptr, isa),
                                  shade_light_sums_simd(cs.in, c, soa, true, nullptr, isa),
                                  cs.label);
        }
    }
}

// shade_sample_simd is shade_sample (ambient terms included) to the same tolerance.
TEST(ShadeLightSumsSimd, ShadeSampleMatches) {
    std::vector<float> field(2 * kFieldShCount);
    for (int i = 0; i < int(field.size()); ++i) field[size_t(i)] = 0.3f + 0.05f * float(i % 5);
    std::vector<double> field_d(field.begin(), field.end());
    SH9 residual;
    for (int k = 0; k < 9; ++k)
        residual[size_t(k)] = Vec3f(0.2f, 0.1f, 0.05f) * (k == 0 ? 5.0f : 1.0f);
    for (uint32_t seed = 0; seed < 300; ++seed) {
        Case cs = random_case(seed);
        cs.in.field_sh = field.data();
        cs.in.field_samples = 2;
        cs.in.residual = &residual;
        ShadeInputs<double> ind = to_double(cs.in);
        ind.field_sh = field_d.data();
        ind.field_samples = 2;
        ind.residual = &residual;
        const Vec3d want = shade_sample(ind, cs.view(), false);
        Vec3d tol = Vec3d::Zero();
        std::mt19937 rng(99);
        for (int t = 0; t < kPerturbations; ++t)
            tol = tol.cwiseMax(
                (shade_sample(perturbed(ind, rng), cs.view(), false) - want).cwiseAbs());
        tol += kRelTol * want.cwiseAbs() + kAbsTolOfScale * magnitude_scale(cs);
        const LightsSoA soa(cs.view(), nullptr);
        for (SimdIsa isa : kIsas) {
            const Vec3f got = shade_sample_simd(cs.in, soa, true, isa);
            for (int c = 0; c < 3; ++c)
                EXPECT_NEAR(got[c], want[c], tol[c]) << cs.label << " ch " << c;
        }
    }
}

TEST(ShadeLightSumsSimd, ReportsTheIsa) {
    const SimdIsa best = best_simd_isa();
    EXPECT_NE(best, SimdIsa::Best);
    EXPECT_STRNE(simd_isa_name(SimdIsa::Best), "");
    RecordProperty("isa", simd_isa_name(best));
}

}  // namespace
}  // namespace lsf
