#include "model/simd_isa.h"

#include "model/light_sums_kernel.h"

#include <cstdlib>
#include <cstring>

namespace lsf {

namespace {

bool avx2_available() {
#if defined(__x86_64__) || defined(__i386__)
    static const bool ok = simd::avx2_kernel_compiled() && __builtin_cpu_supports("avx2") &&
                           __builtin_cpu_supports("fma");
    return ok;
#else
    return false;
#endif
}

bool avx512_available() {
#if defined(__x86_64__) || defined(__i386__)
    static const bool ok = avx2_available() && simd::avx512_kernel_compiled() &&
                           __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl");
    return ok;
#else
    return false;
#endif
}

bool capped_at(const char* name) {
    const char* env = std::getenv("LSF_SIMD");
    return env && std::strcmp(env, name) == 0;
}

SimdIsa detect_isa() {
    if (capped_at("portable")) return SimdIsa::Portable;
    if (avx512_available() && !capped_at("avx2")) return SimdIsa::Avx512;
    return avx2_available() ? SimdIsa::Avx2 : SimdIsa::Portable;
}

}  // namespace

SimdIsa best_simd_isa() {
    static const SimdIsa isa = detect_isa();
    return isa;
}

SimdIsa resolve_simd_isa(SimdIsa isa) {
    switch (isa) {
        case SimdIsa::Best: return best_simd_isa();
        case SimdIsa::Avx512:
            if (avx512_available()) return isa;
            [[fallthrough]];
        case SimdIsa::Avx2:
            if (avx2_available()) return SimdIsa::Avx2;
            [[fallthrough]];
        default: return SimdIsa::Portable;
    }
}

const char* simd_isa_name(SimdIsa isa) {
    switch (resolve_simd_isa(isa)) {
        case SimdIsa::Avx512: return "avx512";
        case SimdIsa::Avx2: return "avx2+fma";
        default:
#if defined(__SSE2__)
            return "sse2";
#else
            return "scalar";
#endif
    }
}

}  // namespace lsf
