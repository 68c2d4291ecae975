#include "model/shading_light_sums.h"

#include <algorithm>
#include <cmath>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace lsf {

// ---- the portable kernel ------------------------------------------------------------------------

namespace simd {
namespace {

#if defined(__SSE2__)

// Eight lanes as two SSE registers.
struct VF {
    __m128 lo, hi;
};
struct VM {
    __m128 lo, hi;
};

inline VF vset1(float x) { return {_mm_set1_ps(x), _mm_set1_ps(x)}; }
inline VF vzero() { return {_mm_setzero_ps(), _mm_setzero_ps()}; }
inline VF vload(const float* p) { return {_mm_loadu_ps(p), _mm_loadu_ps(p + 4)}; }
inline VF operator+(VF a, VF b) { return {_mm_add_ps(a.lo, b.lo), _mm_add_ps(a.hi, b.hi)}; }
inline VF operator-(VF a, VF b) { return {_mm_sub_ps(a.lo, b.lo), _mm_sub_ps(a.hi, b.hi)}; }
inline VF operator*(VF a, VF b) { return {_mm_mul_ps(a.lo, b.lo), _mm_mul_ps(a.hi, b.hi)}; }
inline VF operator/(VF a, VF b) { return {_mm_div_ps(a.lo, b.lo), _mm_div_ps(a.hi, b.hi)}; }
inline VF vfma(VF a, VF b, VF c) { return a * b + c; }
inline VF vfnma(VF a, VF b, VF c) { return c - a * b; }
inline VF vsqrt(VF a) { return {_mm_sqrt_ps(a.lo), _mm_sqrt_ps(a.hi)}; }
inline VF vmax0(VF a) {  // maxps returns the second operand on NaN: max0
    return {_mm_max_ps(a.lo, _mm_setzero_ps()), _mm_max_ps(a.hi, _mm_setzero_ps())};
}
inline VF vmin(VF a, VF b) { return {_mm_min_ps(a.lo, b.lo), _mm_min_ps(a.hi, b.hi)}; }
inline VM vgt(VF a, VF b) { return {_mm_cmpgt_ps(a.lo, b.lo), _mm_cmpgt_ps(a.hi, b.hi)}; }
inline VM vlt(VF a, VF b) { return {_mm_cmplt_ps(a.lo, b.lo), _mm_cmplt_ps(a.hi, b.hi)}; }
inline VM operator&(VM a, VM b) { return {_mm_and_ps(a.lo, b.lo), _mm_and_ps(a.hi, b.hi)}; }
inline VM operator|(VM a, VM b) { return {_mm_or_ps(a.lo, b.lo), _mm_or_ps(a.hi, b.hi)}; }
inline VF vsel(VM m, VF a, VF b) {
    return {_mm_or_ps(_mm_and_ps(m.lo, a.lo), _mm_andnot_ps(m.lo, b.lo)),
            _mm_or_ps(_mm_and_ps(m.hi, a.hi), _mm_andnot_ps(m.hi, b.hi))};
}
inline VF vmask(VM m, VF a) { return {_mm_and_ps(m.lo, a.lo), _mm_and_ps(m.hi, a.hi)}; }
inline int vbits(VM m) { return _mm_movemask_ps(m.lo) | (_mm_movemask_ps(m.hi) << 4); }
inline VM vall() {
    const __m128 ones = _mm_castsi128_ps(_mm_set1_epi32(-1));
    return {ones, ones};
}
inline VM vnone() { return {_mm_setzero_ps(), _mm_setzero_ps()}; }
inline VM vfirst(int n) {
    const __m128i nn = _mm_set1_epi32(n);
    return {_mm_castsi128_ps(_mm_cmpgt_epi32(nn, _mm_setr_epi32(0, 1, 2, 3))),
            _mm_castsi128_ps(_mm_cmpgt_epi32(nn, _mm_setr_epi32(4, 5, 6, 7)))};
}
inline float vhsum(VF a) {
    alignas(16) float l[8];
    _mm_store_ps(l, a.lo);
    _mm_store_ps(l + 4, a.hi);
    return ((l[0] + l[1]) + (l[2] + l[3])) + ((l[4] + l[5]) + (l[6] + l[7]));
}

#else  // plain C++: eight floats

struct VF {
    float v[8];
};
struct VM {
    bool v[8];
};

#define LSF_LANES(expr)                          \
    VF r;                                        \
    for (int j = 0; j < 8; ++j) r.v[j] = (expr); \
    return r
#define LSF_MASK(expr)                           \
    VM r;                                        \
    for (int j = 0; j < 8; ++j) r.v[j] = (expr); \
    return r

inline VF vset1(float x) { LSF_LANES(x); }
inline VF vzero() { LSF_LANES(0.0f); }
inline VF vload(const float* p) { LSF_LANES(p[j]); }
inline VF operator+(VF a, VF b) { LSF_LANES(a.v[j] + b.v[j]); }
inline VF operator-(VF a, VF b) { LSF_LANES(a.v[j] - b.v[j]); }
inline VF operator*(VF a, VF b) { LSF_LANES(a.v[j] * b.v[j]); }
inline VF operator/(VF a, VF b) { LSF_LANES(a.v[j] / b.v[j]); }
inline VF vfma(VF a, VF b, VF c) { return a * b + c; }
inline VF vfnma(VF a, VF b, VF c) { return c - a * b; }
inline VF vsqrt(VF a) { LSF_LANES(__builtin_sqrtf(a.v[j])); }
inline VF vmax0(VF a) { LSF_LANES(a.v[j] > 0.0f ? a.v[j] : 0.0f); }
inline VF vmin(VF a, VF b) { LSF_LANES(a.v[j] < b.v[j] ? a.v[j] : b.v[j]); }
inline VM vgt(VF a, VF b) { LSF_MASK(a.v[j] > b.v[j]); }
inline VM vlt(VF a, VF b) { LSF_MASK(a.v[j] < b.v[j]); }
inline VM operator&(VM a, VM b) { LSF_MASK(a.v[j] && b.v[j]); }
inline VM operator|(VM a, VM b) { LSF_MASK(a.v[j] || b.v[j]); }
inline VF vsel(VM m, VF a, VF b) { LSF_LANES(m.v[j] ? a.v[j] : b.v[j]); }
inline VF vmask(VM m, VF a) { LSF_LANES(m.v[j] ? a.v[j] : 0.0f); }
inline int vbits(VM m) {
    int b = 0;
    for (int j = 0; j < 8; ++j) b |= int(m.v[j]) << j;
    return b;
}
inline VM vall() { LSF_MASK(true); }
inline VM vnone() { LSF_MASK(false); }
inline VM vfirst(int n) { LSF_MASK(j < n); }
inline float vhsum(VF a) {
    const float* l = a.v;
    return ((l[0] + l[1]) + (l[2] + l[3])) + ((l[4] + l[5]) + (l[6] + l[7]));
}

#undef LSF_LANES
#undef LSF_MASK

#endif

// One block a step; the lanes accumulate themselves.
constexpr int kStepLanes = kLightLanes;
using VA = VF;
inline VA vacc_zero() { return vzero(); }
inline VA vaccumulate(VA acc, VF a, VF b) { return vfma(a, b, acc); }

// VisibilityCache::interpolated for eight candidates.
inline VF vvisibility_bits(const uint64_t* const rows[3], const int32_t* candidates,
                           const float bary[3]) {
    alignas(16) float V[8];
    for (int j = 0; j < 8; ++j) {
        const int c = candidates[j];
        const float b0 = float((rows[0][c >> 6] >> (c & 63)) & 1u);
        const float b1 = float((rows[1][c >> 6] >> (c & 63)) & 1u);
        const float b2 = float((rows[2][c >> 6] >> (c & 63)) & 1u);
        V[j] = bary[0] * b0 + bary[1] * b1 + bary[2] * b2;
    }
    return vload(V);
}

inline VF vvisibility_bytes(const unsigned bits[3], const float bary[3]) {
    alignas(16) float V[8];
    for (int j = 0; j < 8; ++j) {
        float t[3];
        for (int v = 0; v < 3; ++v) t[v] = (bits[v] >> j) & 1u ? bary[v] : 0.0f;
        V[j] = (t[0] + t[1]) + t[2];
    }
    return vload(V);
}

inline unsigned vcandidate_bits(const uint64_t* row, const int32_t* candidates) {
    unsigned b = 0;
    for (int j = 0; j < 8; ++j) {
        const int c = candidates[j];
        b |= unsigned((row[c >> 6] >> (c & 63)) & 1u) << j;
    }
    return b;
}

#include "model/light_sums_kernel.inc"

}  // namespace

void light_sums_portable(const LightSumParams& p, const LightArrays& lights,
                         const VisibilitySource& vis, LightSumOut* out) {
    light_sums_kernel(p, lights, vis, out);
}

void light_bits_portable(const LightArrays& lights, const uint64_t* row, uint8_t* out) {
    light_bits_kernel(lights, row, out);
}

}  // namespace simd

// ---- dispatch -----------------------------------------------------------------------------------

namespace {

void run_kernel(SimdIsa isa, const simd::LightSumParams& p, const simd::LightArrays& lights,
                const simd::VisibilitySource& vis, simd::LightSumOut* out) {
    switch (resolve_simd_isa(isa)) {
        case SimdIsa::Avx512: return simd::light_sums_avx512(p, lights, vis, out);
        case SimdIsa::Avx2: return simd::light_sums_avx2(p, lights, vis, out);
        default: return simd::light_sums_portable(p, lights, vis, out);
    }
}

size_t padded(int K) {
    return size_t((K + simd::kLightPad - 1) / simd::kLightPad * simd::kLightPad);
}

simd::LightSumParams make_params(const ShadeInputs<float>& in, const detail::ShadeCommon<float>& c,
                                 bool cull) {
    simd::LightSumParams p{};
    for (int k = 0; k < 3; ++k) {
        p.n[k] = in.n[k];
        p.wo[k] = in.wo[k];
        const float w = shading::max0(in.sigma[k]);
        p.width[k] = w;
        p.inv_norm[k] = 1.0f / (w > 1.0f ? 4.0f * w : shading::sqr(1.0f + w));
    }
    p.n_defect = float(
        1.0 - (double(in.n[0]) * in.n[0] + double(in.n[1]) * in.n[1] + double(in.n[2]) * in.n[2]));
    p.cos_o = c.cos_o;
    p.alpha2 = c.alpha * c.alpha;
    p.smith_o = std::sqrt(p.alpha2 + (1.0f - p.alpha2) * c.cos_o * c.cos_o);
    p.specular = in.specular;
    p.eta = in.eta;
    p.max_width = c.max_width;
    p.surface = detail::light_specular_on(in, c) ? 1 : 0;
    p.subsurface = in.terms.subsurface ? 1 : 0;
    p.cull = cull ? 1 : 0;
    p.horizon_out = nullptr;
    return p;
}

}  // namespace

// ---- LightsSoA ----------------------------------------------------------------------------------

namespace {

// Recursive median split of idx[b, e) along the widest axis of its directions, the left part
// a multiple of the lane count; leaves (one block) end in source order. The comparator is a
// strict total order (value, then index), so the partition is defined by the math alone.
void spatial_split(std::vector<int>& idx, size_t b, size_t e, const Vec3f* dirs) {
    const size_t lanes = size_t(simd::kLightLanes), n = e - b;
    if (n <= lanes) {
        std::sort(idx.begin() + ptrdiff_t(b), idx.begin() + ptrdiff_t(e));
        return;
    }
    Vec3f lo = Vec3f::Constant(1e30f), hi = Vec3f::Constant(-1e30f);
    for (size_t i = b; i < e; ++i) {
        lo = lo.cwiseMin(dirs[idx[i]]);
        hi = hi.cwiseMax(dirs[idx[i]]);
    }
    int axis = 0;
    for (int a = 1; a < 3; ++a)
        if (hi[a] - lo[a] > hi[axis] - lo[axis]) axis = a;
    size_t left = (n / 2 + lanes / 2) / lanes * lanes;
    left = std::clamp(left, lanes, (n - 1) / lanes * lanes);
    auto less = [&](int i, int j) {
        const float a = dirs[i][axis], c = dirs[j][axis];
        return a < c || (a == c && i < j);
    };
    std::nth_element(idx.begin() + ptrdiff_t(b), idx.begin() + ptrdiff_t(b + left),
                     idx.begin() + ptrdiff_t(e), less);
    spatial_split(idx, b, b + left, dirs);
    spatial_split(idx, b + left, e, dirs);
}

}  // namespace

LightsSoA::LightsSoA(const LightSet& lights, LightOrder order)
    : LightsSoA(
          lights_view(lights),
          lights.candidate_index.size() == lights.size() ? lights.candidate_index.data() : nullptr,
          order) {}

LightsSoA::LightsSoA(const LightsView& lights, const int* candidate_index, LightOrder order)
    : K(lights.K) {
    const size_t n = padded(K);
    dx.assign(n, 0.0f);
    dy.assign(n, 0.0f);
    dz.assign(n, 0.0f);
    for (auto& l : L) l.assign(n, 0.0f);
    candidate.assign(n, 0);
    source.resize(size_t(K));
    for (int k = 0; k < K; ++k) source[size_t(k)] = k;
    if (order == LightOrder::Spatial) spatial_split(source, 0, size_t(K), lights.directions);
    for (int k = 0; k < K; ++k) {
        const int s = source[size_t(k)];
        dx[size_t(k)] = lights.directions[s].x();
        dy[size_t(k)] = lights.directions[s].y();
        dz[size_t(k)] = lights.directions[s].z();
        for (int c = 0; c < 3; ++c) L[c][size_t(k)] = lights.L_Omega[s][c];
        if (candidate_index) candidate[size_t(k)] = candidate_index[s];
    }
}

simd::LightArrays LightsSoA::arrays() const {
    simd::LightArrays a;
    a.K = K;
    a.dx = dx.data();
    a.dy = dy.data();
    a.dz = dz.data();
    for (int c = 0; c < 3; ++c) a.L[c] = L[c].data();
    a.candidate = candidate.data();
    return a;
}

// ---- entry points -------------------------------------------------------------------------------

LightSums<float> shade_light_sums_simd(const ShadeInputs<float>& in,
                                       const detail::ShadeCommon<float>& c, const LightsSoA& lights,
                                       const LightVisibility& vis, bool cull,
                                       LightSumCounts* counts, SimdIsa isa) {
    LightSums<float> sums;
    if (counts) *counts = {};
    if (!(c.cos_o > 0.0f)) return sums;
    const simd::LightSumParams p = make_params(in, c, cull);
    simd::VisibilitySource v;
    v.dense = vis.dense;
    for (int k = 0; k < 3; ++k) {
        v.light_bits[k] = vis.light_bits[k];
        v.rows[k] = vis.rows[k];
        v.bary[k] = vis.bary[k];
    }
    simd::LightSumOut out;
    run_kernel(isa, p, lights.arrays(), v, &out);
    for (int ch = 0; ch < 3; ++ch) {
        sums.surface[ch] = out.surface[ch];
        sums.subsurface[ch] = out.subsurface[ch];
    }
    if (counts) *counts = {out.contributing, out.below_horizon, out.occluded, out.lanes};
    return sums;
}

LightSums<float> shade_light_sums_simd(const ShadeInputs<float>& in,
                                       const detail::ShadeCommon<float>& c, const LightsSoA& lights,
                                       bool cull, LightSumCounts* counts, SimdIsa isa) {
    LightVisibility vis;
    vis.dense = in.visibility;
    return shade_light_sums_simd(in, c, lights, vis, cull, counts, isa);
}

Vec3f shade_sample_simd(const ShadeInputs<float>& in, const LightsSoA& lights, bool cull,
                        SimdIsa isa) {
    const detail::ShadeCommon<float> c = detail::shade_common(in);
    return shade_compose(in, c, shade_light_sums_simd(in, c, lights, cull, nullptr, isa));
}

int light_bit_bytes(const LightsSoA& lights) {
    return (lights.K + simd::kLightLanes - 1) / simd::kLightLanes;
}

void light_visibility_bits(const LightsSoA& lights, const uint64_t* cache_row, uint8_t* out,
                           SimdIsa isa) {
    switch (resolve_simd_isa(isa)) {
        case SimdIsa::Avx512: return simd::light_bits_avx512(lights.arrays(), cache_row, out);
        case SimdIsa::Avx2: return simd::light_bits_avx2(lights.arrays(), cache_row, out);
        default: return simd::light_bits_portable(lights.arrays(), cache_row, out);
    }
}

int lights_above_horizon(const ShadeInputs<float>& in, const detail::ShadeCommon<float>& c,
                         const LightsSoA& lights, int* out, SimdIsa isa) {
    if (!(c.cos_o > 0.0f)) return 0;
    simd::LightSumParams p = make_params(in, c, true);
    static_assert(sizeof(int) == sizeof(int32_t));
    p.horizon_out = reinterpret_cast<int32_t*>(out);
    simd::LightSumOut o;
    run_kernel(isa, p, lights.arrays(), simd::VisibilitySource{}, &o);
    return o.contributing;
}

}  // namespace lsf
