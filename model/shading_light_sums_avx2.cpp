// The light-sum kernel for AVX2 + FMA: one __m256 per eight lights. This translation unit is
// compiled with -mavx2 -mfma (core/CMakeLists.txt) and is only called after a CPU check, so it
// includes nothing but the plain-data kernel interface and the intrinsics (see
// model/light_sums_kernel.h on why).
#include "model/light_sums_kernel.h"

#if defined(__AVX2__) && defined(__FMA__)

#include <immintrin.h>

namespace lsf::simd {
namespace {

struct VF {
    __m256 v;
};
struct VM {
    __m256 v;
};

inline VF vset1(float x) { return {_mm256_set1_ps(x)}; }
inline VF vzero() { return {_mm256_setzero_ps()}; }
inline VF vload(const float* p) { return {_mm256_loadu_ps(p)}; }
inline VF operator+(VF a, VF b) { return {_mm256_add_ps(a.v, b.v)}; }
inline VF operator-(VF a, VF b) { return {_mm256_sub_ps(a.v, b.v)}; }
inline VF operator*(VF a, VF b) { return {_mm256_mul_ps(a.v, b.v)}; }
inline VF operator/(VF a, VF b) { return {_mm256_div_ps(a.v, b.v)}; }
inline VF vfma(VF a, VF b, VF c) { return {_mm256_fmadd_ps(a.v, b.v, c.v)}; }
inline VF vfnma(VF a, VF b, VF c) { return {_mm256_fnmadd_ps(a.v, b.v, c.v)}; }
inline VF vsqrt(VF a) { return {_mm256_sqrt_ps(a.v)}; }
// maxps returns its second operand when either is NaN: max(x, 0) is max0 (NaN -> 0).
inline VF vmax0(VF a) { return {_mm256_max_ps(a.v, _mm256_setzero_ps())}; }
inline VF vmin(VF a, VF b) { return {_mm256_min_ps(a.v, b.v)}; }
inline VM vgt(VF a, VF b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_GT_OQ)}; }
inline VM vlt(VF a, VF b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_LT_OQ)}; }
inline VM operator&(VM a, VM b) { return {_mm256_and_ps(a.v, b.v)}; }
inline VM operator|(VM a, VM b) { return {_mm256_or_ps(a.v, b.v)}; }
inline VF vsel(VM m, VF a, VF b) { return {_mm256_blendv_ps(b.v, a.v, m.v)}; }
inline VF vmask(VM m, VF a) { return {_mm256_and_ps(m.v, a.v)}; }
inline int vbits(VM m) { return _mm256_movemask_ps(m.v); }
inline VM vall() { return {_mm256_castsi256_ps(_mm256_set1_epi32(-1))}; }
inline VM vnone() { return {_mm256_setzero_ps()}; }
inline VM vfirst(int n) {
    const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    return {_mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_set1_epi32(n), lane))};
}
// One block a step; the lanes accumulate themselves.
constexpr int kStepLanes = kLightLanes;
using VA = VF;
inline VA vacc_zero() { return vzero(); }
inline VA vaccumulate(VA acc, VF a, VF b) { return vfma(a, b, acc); }

// ((l0 + l1) + (l2 + l3)) + ((l4 + l5) + (l6 + l7)), as the portable kernel adds them.
inline float vhsum(VF a) {
    const __m128 lo = _mm256_castps256_ps128(a.v), hi = _mm256_extractf128_ps(a.v, 1);
    const __m128 lo_pairs = _mm_add_ps(lo, _mm_shuffle_ps(lo, lo, _MM_SHUFFLE(2, 3, 0, 1)));
    const __m128 hi_pairs = _mm_add_ps(hi, _mm_shuffle_ps(hi, hi, _MM_SHUFFLE(2, 3, 0, 1)));
    const float l = _mm_cvtss_f32(lo_pairs) + _mm_cvtss_f32(_mm_movehl_ps(lo_pairs, lo_pairs));
    const float h = _mm_cvtss_f32(hi_pairs) + _mm_cvtss_f32(_mm_movehl_ps(hi_pairs, hi_pairs));
    return l + h;
}
// sum_v bary[v] bit_v: the rows' 64-bit words read as little-endian 32-bit words (bit c is
// word c >> 5, bit c & 31), gathered eight lanes at a time. The products are exact (bits are
// 0 / 1), so FMA or not, this equals VisibilityCache::interpolated bit for bit.
inline VF vvisibility_bits(const uint64_t* const rows[3], const int32_t* candidates,
                           const float bary[3]) {
    const __m256i cand = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(candidates));
    const __m256i word = _mm256_srli_epi32(cand, 5);
    const __m256i bit = _mm256_and_si256(cand, _mm256_set1_epi32(31));
    const __m256i one = _mm256_set1_epi32(1);
    __m256 V = _mm256_setzero_ps();
    for (int v = 0; v < 3; ++v) {
        const __m256i w = _mm256_i32gather_epi32(reinterpret_cast<const int*>(rows[v]), word, 4);
        const __m256 b = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srlv_epi32(w, bit), one));
        V = v == 0 ? _mm256_mul_ps(_mm256_set1_ps(bary[0]), b)
                   : _mm256_fmadd_ps(_mm256_set1_ps(bary[v]), b, V);
    }
    return {V};
}

// bary[v] where bit v is set, summed as ((v0 + v1) + v2): bary * bit exactly, in the order of
// VisibilityCache::interpolated.
inline VF vvisibility_bytes(const unsigned bits[3], const float bary[3]) {
    const __m256i lane_bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    __m256 t[3];
    for (int v = 0; v < 3; ++v) {
        const __m256i on = _mm256_cmpeq_epi32(
            _mm256_and_si256(_mm256_set1_epi32(int(bits[v])), lane_bit), lane_bit);
        t[v] = _mm256_and_ps(_mm256_castsi256_ps(on), _mm256_set1_ps(bary[v]));
    }
    return {_mm256_add_ps(_mm256_add_ps(t[0], t[1]), t[2])};
}
// The cache bits of eight candidates of one row, as a byte (lane j -> bit j).
inline unsigned vcandidate_bits(const uint64_t* row, const int32_t* candidates) {
    const __m256i cand = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(candidates));
    const __m256i w =
        _mm256_i32gather_epi32(reinterpret_cast<const int*>(row), _mm256_srli_epi32(cand, 5), 4);
    const __m256i bit =
        _mm256_slli_epi32(_mm256_srlv_epi32(w, _mm256_and_si256(cand, _mm256_set1_epi32(31))), 31);
    return unsigned(_mm256_movemask_ps(_mm256_castsi256_ps(bit)));
}

#include "model/light_sums_kernel.inc"

}  // namespace

bool avx2_kernel_compiled() { return true; }

void light_sums_avx2(const LightSumParams& p, const LightArrays& lights,
                     const VisibilitySource& vis, LightSumOut* out) {
    light_sums_kernel(p, lights, vis, out);
}

void light_bits_avx2(const LightArrays& lights, const uint64_t* row, uint8_t* out) {
    light_bits_kernel(lights, row, out);
}

}  // namespace lsf::simd

#else  // the compiler cannot target AVX2 + FMA here: the portable kernel stands in

namespace lsf::simd {

bool avx2_kernel_compiled() { return false; }

void light_sums_avx2(const LightSumParams& p, const LightArrays& lights,
                     const VisibilitySource& vis, LightSumOut* out) {
    light_sums_portable(p, lights, vis, out);
}

void light_bits_avx2(const LightArrays& lights, const uint64_t* row, uint8_t* out) {
    light_bits_portable(lights, row, out);
}

}  // namespace lsf::simd

#endif
