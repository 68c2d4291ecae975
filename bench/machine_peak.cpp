#include "bench/machine_peak.h"

#include "core/parallel.h"

#include <tbb/task_arena.h>

#include <immintrin.h>

#include <algorithm>
#include <cstdint>
#include <ctime>
#include <vector>

namespace lsf::bench {

namespace {

// Twelve independent chains: enough to cover the FMA latency of two pipes (4 cycles x 2).
constexpr int kChains = 12;

double thread_cpu_ms() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

// The chains converge to c / (1 - b) and stay normal; the sum is returned so that the loop is
// not optimised away.
__attribute__((target("avx2,fma"))) float fma_loop_avx2(int64_t iters, float seed) {
    __m256 a[kChains];
    for (int i = 0; i < kChains; ++i) a[i] = _mm256_set1_ps(seed + 0.001f * float(i));
    const __m256 b = _mm256_set1_ps(0.999f), c = _mm256_set1_ps(0.001f);
    for (int64_t it = 0; it < iters; ++it)
        for (int i = 0; i < kChains; ++i) a[i] = _mm256_fmadd_ps(a[i], b, c);
    __m256 s = a[0];
    for (int i = 1; i < kChains; ++i) s = _mm256_add_ps(s, a[i]);
    alignas(32) float out[8];
    _mm256_store_ps(out, s);
    return out[0] + out[7];
}

__attribute__((target("avx512f"))) float fma_loop_avx512(int64_t iters, float seed) {
    __m512 a[kChains];
    for (int i = 0; i < kChains; ++i) a[i] = _mm512_set1_ps(seed + 0.001f * float(i));
    const __m512 b = _mm512_set1_ps(0.999f), c = _mm512_set1_ps(0.001f);
    for (int64_t it = 0; it < iters; ++it)
        for (int i = 0; i < kChains; ++i) a[i] = _mm512_fmadd_ps(a[i], b, c);
    __m512 s = a[0];
    for (int i = 1; i < kChains; ++i) s = _mm512_add_ps(s, a[i]);
    return _mm512_reduce_add_ps(s);
}

// GFLOP/s per core of `loop` (lanes floats per register) on every worker at once: the loop
// is sized by a short calibration run to about ms of thread CPU time.
template <typename Loop>
double per_core_gflops(Loop loop, int lanes, int threads, double ms) {
    const double t0 = thread_cpu_ms();
    volatile float sink = loop(int64_t(1) << 16, 1.0f);
    const double calib = std::max(thread_cpu_ms() - t0, 1e-3);
    const int64_t iters = std::max<int64_t>(int64_t(double(int64_t(1) << 16) * ms / calib), 1024);
    std::vector<double> gflops(size_t(threads), 0.0);
    std::vector<float> sums(size_t(threads), 0.0f);
    parallel_chunks(threads, 1, [&](int64_t t, int64_t, int64_t) {
        const double c0 = thread_cpu_ms();
        sums[size_t(t)] = loop(iters, 1.0f + float(t));
        const double c = thread_cpu_ms() - c0;
        gflops[size_t(t)] = double(iters) * kChains * lanes * 2.0 / (c * 1e-3) * 1e-9;
    });
    for (float x : sums) sink = sink + x;
    std::sort(gflops.begin(), gflops.end());
    return gflops[gflops.size() / 2];
}

}  // namespace

nlohmann::json MachinePeak::to_json() const {
    return {{"avx2_fma_gflops_per_core", avx2_fma},
            {"avx512_fma_gflops_per_core", avx512_fma},
            {"fma_gflops_per_core", fma_gflops_per_core},
            {"isa", isa},
            {"threads", threads}};
}

MachinePeak measure_machine_peak(double ms_per_isa) {
    MachinePeak p;
    p.threads = tbb::this_task_arena::max_concurrency();
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))
        p.avx2_fma = per_core_gflops(fma_loop_avx2, 8, p.threads, ms_per_isa);
    if (__builtin_cpu_supports("avx512f"))
        p.avx512_fma = per_core_gflops(fma_loop_avx512, 16, p.threads, ms_per_isa);
    p.fma_gflops_per_core = std::max(p.avx2_fma, p.avx512_fma);
    p.isa = p.fma_gflops_per_core == 0.0 ? "none"
            : p.avx512_fma > p.avx2_fma  ? "avx512f"
                                         : "avx2+fma";
    return p;
}

}  // namespace lsf::bench
