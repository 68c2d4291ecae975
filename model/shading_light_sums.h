// The light sums of the lsf shading model (model/shading_model.h, shade_light_sums) in float,
// eight lights at a time: the hot loop of the runtime (~145 lights per sample).
//
//   surface    S_c = sum_k V_k (L_k Omega_k)_c s f_GGX(w_k, wo; alpha) (n . w_k)+
//   subsurface D_c = sum_k V_k (L_k Omega_k)_c g_sigma_c(n . w_k)
//
// Same equation as the templated scalar shade_light_sums (the slow, obviously correct
// reference; tested against each other on random and edge-case inputs to 1e-5 relative, see
// tests/model/shading_light_sums_test.cpp), with the per-sample constants (So of Smith G2, the
// scattering cosines' normalisers, 1 / eta^2) hoisted and the per-light GGX D x Smith x Fresnel
// regrouped into one divide and two square roots (model/light_sums_kernel.inc).
//
// Summation order: light k goes to lane k mod 8, lanes are added in one fixed order, so a
// culled light (V = 0 or below the horizon) adds an exact +0 and skipping a block of eight
// culled lights (cull = true) gives bit-identical sums to evaluating every light (cull = false).
// The order differs from the scalar loop's, so the two agree to float rounding, not bit for bit.
//
// Instruction set: the kernel is compiled for baseline x86-64, for AVX2 + FMA (eight lanes) and
// for AVX-512 (sixteen lanes, two blocks a step, each block's lanes accumulated in block order so
// the sums are bit-identical to AVX2's); SimdIsa::Best picks the widest the CPU has
// (model/simd_isa.h). The baseline rounds differently (no FMA): images are reproducible per ISA
// family, not across it.
#pragma once

#include "model/light_sums_kernel.h"
#include "model/shading_model.h"
#include "model/simd_isa.h"

#include <cstdint>
#include <vector>

namespace lsf {

// The order of the lights in a LightsSoA.
enum class LightOrder {
    Given,    // the source's order
    Spatial,  // blocks of eight neighbouring directions (see below)
};

// Floating-point operations per SIMD lane of the kernel (model/light_sums_kernel.inc), counted
// from its source: an FMA is 2, an add, multiply, divide, square root, min or max is 1, compares,
// selects and masks 0. The common part is n . w, the visibility interpolation and V L Omega;
// the surface (GGX) and subsurface (three scattering cosines) parts are added when their term
// is on. `lsf bench runtime` divides lanes x these by the machine's measured FMA peak: the
// light sums' floor.
inline constexpr int kLightLaneFlopsCommon = 10;
inline constexpr int kLightLaneFlopsSurface = 62;
inline constexpr int kLightLaneFlopsSubsurface = 12;

// A LightSet's lights as structure of arrays, each padded to a multiple of simd::kLightPad
// with zero lights (direction 0, L Omega 0, candidate 0): what the kernel reads.
//
// LightOrder::Spatial groups the lights into blocks of eight that are close on the sphere (a
// k-d split of the directions at the median of the widest axis, halves rounded to multiples of
// eight, each block in source order), so a sample's horizon cuts few blocks and the kernel
// skips the rest whole. The sums are the same up to float rounding (another summation order).
struct LightsSoA {
    int K = 0;
    std::vector<float> dx, dy, dz;
    std::vector<float> L[3];
    std::vector<int32_t> candidate;  // visibility-cache bit (Fibonacci candidate); 0 if unknown
    std::vector<int> source;         // K entries: light k of the SoA is light source[k] of the set

    LightsSoA() = default;
    explicit LightsSoA(const LightSet& lights, LightOrder order = LightOrder::Given);
    // candidate_index may be null (then every light's candidate is 0: use dense visibility).
    LightsSoA(const LightsView& lights, const int* candidate_index,
              LightOrder order = LightOrder::Given);
    simd::LightArrays arrays() const;
};

// Where V_k comes from. Default: in.visibility (dense, K values, null = all visible). Dense
// values are in the SoA's order (dense[k] belongs to SoA light k, i.e. source[k]).
struct LightVisibility {
    const float* dense = nullptr;
    // Or the barycentric interpolation of the triangle's three vertices' visibility-cache bits,
    // as VisibilityCache::interpolated computes it, with the bits taken from
    // light_visibility_bits rows (light_bits, the fast way: a byte per block) or read from the
    // cache rows (VisibilityCache::vertex_words) for the blocks evaluated.
    const uint8_t* light_bits[3] = {nullptr, nullptr, nullptr};
    const uint64_t* rows[3] = {nullptr, nullptr, nullptr};
    float bary[3] = {0.0f, 0.0f, 0.0f};
};

// A vertex's visibility-cache bits of the lights, in the SoA's order: bit k & 7 of out[k >> 3] is
// the cache bit of light k's candidate in `cache_row` (VisibilityCache::vertex_words). out holds
// light_bit_bytes(lights) bytes (padding bits 0). For LightVisibility::light_bits: computed once
// per vertex, it replaces 3 gathers per block and sample.
int light_bit_bytes(const LightsSoA& lights);
void light_visibility_bits(const LightsSoA& lights, const uint64_t* cache_row, uint8_t* out,
                           SimdIsa isa = SimdIsa::Best);

// What the kernel did for one sample (all lights: contributing + below + occluded = K).
struct LightSumCounts {
    int contributing = 0;   // V > 0 and above the horizon of an enabled term
    int below_horizon = 0;  // zero for every enabled term
    int occluded = 0;       // above the horizon, V = 0
    int lanes = 0;          // lanes of the blocks evaluated (multiple of 8; the work done)
};

// The light sums of one sample; both are 0 when c.cos_o <= 0 (counts all 0). `c` must be
// detail::shade_common(in). Reads the visibility from `vis` (see LightVisibility).
LightSums<float> shade_light_sums_simd(const ShadeInputs<float>& in,
                                       const detail::ShadeCommon<float>& c, const LightsSoA& lights,
                                       const LightVisibility& vis, bool cull = true,
                                       LightSumCounts* counts = nullptr,
                                       SimdIsa isa = SimdIsa::Best);
// With the visibility of `in.visibility` (dense, K values; null = all visible).
LightSums<float> shade_light_sums_simd(const ShadeInputs<float>& in,
                                       const detail::ShadeCommon<float>& c, const LightsSoA& lights,
                                       bool cull = true, LightSumCounts* counts = nullptr,
                                       SimdIsa isa = SimdIsa::Best);

// shade_sample (model/shading_model.h) with the SIMD light sums: Lo of one sample.
Vec3f shade_sample_simd(const ShadeInputs<float>& in, const LightsSoA& lights, bool cull = true,
                        SimdIsa isa = SimdIsa::Best);

// The lights above the horizon of an enabled term, by the kernel's own test on the kernel's own
// n . w_k (so a light left out here is one the kernel culls): writes their indices in increasing
// order to `out` (K entries of room) and returns how many. For exact visibility, which traces a
// shadow ray per survivor only. 0 when c.cos_o <= 0.
int lights_above_horizon(const ShadeInputs<float>& in, const detail::ShadeCommon<float>& c,
                         const LightsSoA& lights, int* out, SimdIsa isa = SimdIsa::Best);

}  // namespace lsf
