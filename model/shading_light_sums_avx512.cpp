// The light-sum kernel for AVX-512 (F + VL): sixteen lights, two blocks of eight, per __m512
// step, with mask registers for the lane masks. The two blocks are accumulated into one eight-lane
// accumulator in block order (vaccumulate), so light k is added in lane k mod 8 in increasing k
// exactly as the AVX2 kernel adds it: the sums and the light counts are bit-identical to AVX2 +
// FMA (the lanes evaluated are not: a step runs both blocks when either has a live light). This
// translation unit is compiled with -mavx512f -mavx512vl -mavx2 -mfma (model/CMakeLists.txt) and
// is only called after a CPU check, so it includes nothing but the plain-data kernel interface and
// the intrinsics (see model/light_sums_kernel.h on why).
#include "model/light_sums_kernel.h"

#if defined(__AVX512F__) && defined(__AVX512VL__) && defined(__FMA__)

// GCC 12's AVX-512 intrinsics warn that their own _mm512_undefined_* is uninitialised (GCC bug
// 105593, fixed in 13).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

namespace lsf::simd {
namespace {

constexpr int kStepLanes = 16;
static_assert(kStepLanes <= kLightPad, "the SoA padding must cover a step");

struct VF {
    __m512 v;
};
struct VM {
    __mmask16 m;
};
struct VA {
    __m256 v;
};

inline VF vset1(float x) { return {_mm512_set1_ps(x)}; }
inline VF vzero() { return {_mm512_setzero_ps()}; }
inline VF vload(const float* p) { return {_mm512_loadu_ps(p)}; }
inline VF operator+(VF a, VF b) { return {_mm512_add_ps(a.v, b.v)}; }
inline VF operator-(VF a, VF b) { return {_mm512_sub_ps(a.v, b.v)}; }
inline VF operator*(VF a, VF b) { return {_mm512_mul_ps(a.v, b.v)}; }
inline VF operator/(VF a, VF b) { return {_mm512_div_ps(a.v, b.v)}; }
inline VF vfma(VF a, VF b, VF c) { return {_mm512_fmadd_ps(a.v, b.v, c.v)}; }
inline VF vfnma(VF a, VF b, VF c) { return {_mm512_fnmadd_ps(a.v, b.v, c.v)}; }
inline VF vsqrt(VF a) { return {_mm512_sqrt_ps(a.v)}; }
// maxps returns its second operand when either is NaN: max(x, 0) is max0 (NaN -> 0).
inline VF vmax0(VF a) { return {_mm512_max_ps(a.v, _mm512_setzero_ps())}; }
inline VF vmin(VF a, VF b) { return {_mm512_min_ps(a.v, b.v)}; }
inline VM vgt(VF a, VF b) { return {_mm512_cmp_ps_mask(a.v, b.v, _CMP_GT_OQ)}; }
inline VM vlt(VF a, VF b) { return {_mm512_cmp_ps_mask(a.v, b.v, _CMP_LT_OQ)}; }
inline VM operator&(VM a, VM b) { return {__mmask16(a.m & b.m)}; }
inline VM operator|(VM a, VM b) { return {__mmask16(a.m | b.m)}; }
inline VF vsel(VM m, VF a, VF b) { return {_mm512_mask_blend_ps(m.m, b.v, a.v)}; }
inline VF vmask(VM m, VF a) { return {_mm512_maskz_mov_ps(m.m, a.v)}; }
inline int vbits(VM m) { return int(m.m); }
inline VM vall() { return {__mmask16(0xFFFF)}; }
inline VM vnone() { return {__mmask16(0)}; }
inline VM vfirst(int n) { return {__mmask16(n >= 16 ? 0xFFFF : (1u << n) - 1u)}; }

// The first block's products into the accumulator, then the second's: light k in lane k mod 8,
// in increasing k, as the eight-lane kernels add them.
inline VA vacc_zero() { return {_mm256_setzero_ps()}; }
inline VA vaccumulate(VA acc, VF a, VF b) {
    const __m256 lo =
        _mm256_fmadd_ps(_mm512_castps512_ps256(a.v), _mm512_castps512_ps256(b.v), acc.v);
    const __m256 a_hi = _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(a.v), 1));
    const __m256 b_hi = _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(b.v), 1));
    return {_mm256_fmadd_ps(a_hi, b_hi, lo)};
}
// ((l0 + l1) + (l2 + l3)) + ((l4 + l5) + (l6 + l7)), as the portable kernel adds them.
inline float vhsum(VA a) {
    const __m128 lo = _mm256_castps256_ps128(a.v), hi = _mm256_extractf128_ps(a.v, 1);
    const __m128 lo_pairs = _mm_add_ps(lo, _mm_shuffle_ps(lo, lo, _MM_SHUFFLE(2, 3, 0, 1)));
    const __m128 hi_pairs = _mm_add_ps(hi, _mm_shuffle_ps(hi, hi, _MM_SHUFFLE(2, 3, 0, 1)));
    const float l = _mm_cvtss_f32(lo_pairs) + _mm_cvtss_f32(_mm_movehl_ps(lo_pairs, lo_pairs));
    const float h = _mm_cvtss_f32(hi_pairs) + _mm_cvtss_f32(_mm_movehl_ps(hi_pairs, hi_pairs));
    return l + h;
}

// sum_v bary[v] bit_v, the rows read as 32-bit words (bit c is word c >> 5, bit c & 31), as the
// AVX2 kernel computes it (the products are exact: bits are 0 / 1).
inline VF vvisibility_bits(const uint64_t* const rows[3], const int32_t* candidates,
                           const float bary[3]) {
    const __m512i cand = _mm512_loadu_si512(candidates);
    const __m512i word = _mm512_srli_epi32(cand, 5);
    const __m512i bit = _mm512_and_si512(cand, _mm512_set1_epi32(31));
    const __m512i one = _mm512_set1_epi32(1);
    __m512 V = _mm512_setzero_ps();
    for (int v = 0; v < 3; ++v) {
        const __m512i w = _mm512_i32gather_epi32(word, rows[v], 4);
        const __m512 b = _mm512_cvtepi32_ps(_mm512_and_si512(_mm512_srlv_epi32(w, bit), one));
        V = v == 0 ? _mm512_mul_ps(_mm512_set1_ps(bary[0]), b)
                   : _mm512_fmadd_ps(_mm512_set1_ps(bary[v]), b, V);
    }
    return {V};
}

// bary[v] where bit v is set, summed as ((v0 + v1) + v2), as VisibilityCache::interpolated.
inline VF vvisibility_bytes(const unsigned bits[3], const float bary[3]) {
    __m512 t[3];
    for (int v = 0; v < 3; ++v)
        t[v] = _mm512_maskz_mov_ps(__mmask16(bits[v]), _mm512_set1_ps(bary[v]));
    return {_mm512_add_ps(_mm512_add_ps(t[0], t[1]), t[2])};
}

// The cache bits of sixteen candidates of one row (lane j -> bit j).
inline unsigned vcandidate_bits(const uint64_t* row, const int32_t* candidates) {
    const __m512i cand = _mm512_loadu_si512(candidates);
    const __m512i w = _mm512_i32gather_epi32(_mm512_srli_epi32(cand, 5), row, 4);
    const __m512i shifted = _mm512_srlv_epi32(w, _mm512_and_si512(cand, _mm512_set1_epi32(31)));
    return unsigned(_mm512_test_epi32_mask(shifted, _mm512_set1_epi32(1)));
}

#include "model/light_sums_kernel.inc"

}  // namespace

bool avx512_kernel_compiled() { return true; }

void light_sums_avx512(const LightSumParams& p, const LightArrays& lights,
                       const VisibilitySource& vis, LightSumOut* out) {
    light_sums_kernel(p, lights, vis, out);
}

void light_bits_avx512(const LightArrays& lights, const uint64_t* row, uint8_t* out) {
    light_bits_kernel(lights, row, out);
}

}  // namespace lsf::simd

#else  // the compiler cannot target AVX-512 here: the AVX2 kernel stands in

namespace lsf::simd {

bool avx512_kernel_compiled() { return false; }

void light_sums_avx512(const LightSumParams& p, const LightArrays& lights,
                       const VisibilitySource& vis, LightSumOut* out) {
    light_sums_avx2(p, lights, vis, out);
}

void light_bits_avx512(const LightArrays& lights, const uint64_t* row, uint8_t* out) {
    light_bits_avx2(lights, row, out);
}

}  // namespace lsf::simd

#endif
