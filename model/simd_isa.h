// The instruction sets of the runtime's SIMD kernels (the light sums, model/shading_light_sums.h,
// and the frozen networks' GEMM, lsf/frozen_network.h), chosen at run time.
//
// A default (portable) build compiles each kernel for baseline x86-64 (SSE2; plain C++
// elsewhere) and, where the compiler can, for AVX2 + FMA and for AVX-512 (F + VL) in translation
// units of their own; SimdIsa::Best is the widest the CPU has (once, __builtin_cpu_supports), so
// the build runs the wide kernels on a machine that has them and still runs on any x86-64. The
// environment variable LSF_SIMD caps Best: "portable" (baseline kernels, Eigen's GEMM), "avx2"
// (no AVX-512), for benchmarks and debugging. An explicit ISA falls back to the next narrower one
// the machine has. The AVX-512 kernels give the same bits as the AVX2 ones; the baseline rounds
// differently (no FMA), so images are reproducible per ISA family, not across it.
#pragma once

namespace lsf {

enum class SimdIsa {
    Best,      // the widest of the below that the CPU and the build have (capped by LSF_SIMD)
    Portable,  // SSE2 on x86-64, plain C++ elsewhere
    Avx2,      // AVX2 + FMA; falls back to Portable
    Avx512,    // AVX-512 F + VL; falls back to Avx2, then Portable
};

// The ISA that SimdIsa::Best resolves to on this machine (never Best).
SimdIsa best_simd_isa();
// The ISA an explicit choice runs on this machine (never Best): `isa` when the CPU and the build
// have it, else its fallback; Best gives best_simd_isa().
SimdIsa resolve_simd_isa(SimdIsa isa);
// "avx512", "avx2+fma", "sse2" or "scalar": the name of resolve_simd_isa(isa).
const char* simd_isa_name(SimdIsa isa);

}  // namespace lsf
