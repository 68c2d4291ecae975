// The plain-data interface of the eight-lane float kernels behind shade_light_sums_simd
// (model/shading_light_sums.h). Nothing here but floats, ints and pointers: the kernels are
// compiled once per instruction set in their own translation units (two of them with
// -mavx2 -mfma and -mavx512f -mavx512vl), and a TU built for another ISA must not instantiate any
// inline function or template that a baseline TU also instantiates (the linker would keep one copy
// of it for both). So this header includes no Eigen and no standard-library templates.
//
// Contract of every kernel (the math and its reference are in model/shading_model.h and
// model/shading_light_sums.h):
//   out.surface[c]    = sum_k V_k (L_k Omega_k)_c s f_GGX(w_k, wo; alpha) (n . w_k)+
//   out.subsurface[c] = sum_k V_k (L_k Omega_k)_c g_sigma_c(n . w_k)
// over the K lights in blocks of kLightLanes; light k is accumulated in lane k mod kLightLanes,
// in increasing k, and the lanes are added in one fixed order at the end. A culled light (V = 0,
// or below the horizon of every enabled term) adds an exact +0 to its lane, so skipping a block
// whose lanes are all culled (`cull`) changes no bit of the result.
#pragma once

#include <cstdint>

namespace lsf::simd {

inline constexpr int kLightLanes = 8;
// The light arrays are padded to a multiple of this: the widest kernel step (AVX-512, two blocks
// of kLightLanes) loads whole steps.
inline constexpr int kLightPad = 16;

// Per-sample constants, hoisted out of the light loop. The caller guarantees cos_o > 0.
struct LightSumParams {
    float n[3];         // unit shading normal
    float n_defect;     // 1 - |n|^2 (from double): n is unit only to float rounding
    float wo[3];        // unit direction toward the viewer
    float cos_o;        // n . wo (> 0)
    float alpha2;       // alpha^2 (alpha already clamped to >= kMinAlpha)
    float smith_o;      // So = sqrt(alpha^2 + (1 - alpha^2) cos_o^2), the wo half of Smith G2
    float specular;     // s
    float eta;          // IOR n_inside / n_outside
    float width[3];     // max0(sigma_c)
    float inv_norm[3];  // 1 / N(width_c) of the scattering cosine
    float max_width;    // max_c width[c] (culling)
    int surface;        // terms.surface (0 / 1)
    int subsurface;     // terms.subsurface (0 / 1)
    int cull;           // skip blocks whose lanes are all culled
    // When set: only list the lights above the horizon of an enabled term (their indices, in
    // increasing order, K entries of room) and count them in out.contributing; no sums.
    int32_t* horizon_out;
};

// Lights as structure of arrays; every array holds at least K rounded up to kLightPad values
// (the padding is read but masked).
struct LightArrays {
    int K = 0;
    const float* dx = nullptr;
    const float* dy = nullptr;
    const float* dz = nullptr;
    const float* L[3] = {nullptr, nullptr, nullptr};  // (L Omega)_c
    const int32_t* candidate = nullptr;               // visibility-cache bit of the light
};

// Visibility of the lights: `dense` (K values, not padded) when set; else the barycentric
// interpolation sum_v bary[v] bit_v(k) of three vertices' bits, taken from `light_bits` when set
// (per vertex, light k is bit k & 7 of byte k >> 3: the cache bits already in the lights'
// order, see light_bits_kernel), else from `rows` when set (visibility-cache rows, 64-bit words,
// candidate c is bit c & 63 of word c >> 6); else 1.
struct VisibilitySource {
    const float* dense = nullptr;
    const uint8_t* light_bits[3] = {nullptr, nullptr, nullptr};
    const uint64_t* rows[3] = {nullptr, nullptr, nullptr};
    float bary[3] = {0.0f, 0.0f, 0.0f};
};

struct LightSumOut {
    float surface[3];
    float subsurface[3];
    int32_t contributing;   // lights with V > 0 above the horizon of an enabled term
    int32_t below_horizon;  // lights below the horizon of every enabled term
    int32_t occluded;       // lights above the horizon with V = 0
    int32_t lanes;          // lanes of the blocks evaluated (the work done)
};

// A vertex's visibility-cache bits of the K lights in the lights' order: out[b] bit j is the
// cache bit (row, candidate[8 b + j]); out has K / kLightLanes bytes, rounded up (padding 0).
void light_bits_portable(const LightArrays& lights, const uint64_t* row, uint8_t* out);
void light_bits_avx2(const LightArrays& lights, const uint64_t* row, uint8_t* out);
void light_bits_avx512(const LightArrays& lights, const uint64_t* row, uint8_t* out);

void light_sums_portable(const LightSumParams& p, const LightArrays& lights,
                         const VisibilitySource& vis, LightSumOut* out);
// Compiled with AVX2 + FMA where the compiler can; call only when avx2_kernel_available().
void light_sums_avx2(const LightSumParams& p, const LightArrays& lights,
                     const VisibilitySource& vis, LightSumOut* out);
bool avx2_kernel_compiled();
// Compiled with AVX-512 F + VL (and AVX2 + FMA) where the compiler can, else the AVX2 kernel;
// call only when the CPU has avx512f and avx512vl. Bit-identical to light_sums_avx2.
void light_sums_avx512(const LightSumParams& p, const LightArrays& lights,
                       const VisibilitySource& vis, LightSumOut* out);
bool avx512_kernel_compiled();

}  // namespace lsf::simd
