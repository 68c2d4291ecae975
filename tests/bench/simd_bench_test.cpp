// `lsf bench simd` (bench/simd_bench.h) on a small workload: every ISA the machine runs is
// measured, the AVX2 and AVX-512 kernels agree with AVX2 bit for bit (the bench's own check),
// the light counts are those of the workload, and the JSON carries the figures.
#include "bench/simd_bench.h"

#include "model/simd_isa.h"

#include <gtest/gtest.h>

namespace lsf::bench {
namespace {

TEST(SimdBench, MeasuresEveryIsaAndFindsAvx512EqualToAvx2) {
    SimdBenchOptions o;
    o.lights = 37;  // a tail step
    o.samples = 64;
    o.tile_rows = 23;  // not a multiple of any tile height
    o.repeats = 1;
    const SimdBenchResult r = run_simd_bench(o);
    ASSERT_FALSE(r.isas.empty());
    EXPECT_EQ(r.best_light_sums, simd_isa_name(SimdIsa::Best));
    EXPECT_GT(r.contributing_per_sample, 0.0);
    EXPECT_LE(r.contributing_per_sample, double(o.lights));
    for (const SimdIsaFigures& f : r.isas) {
        EXPECT_GT(f.light_ns_per_sample, 0.0) << f.isa;
        EXPECT_GT(f.material_gflops, 0.0) << f.isa;
        EXPECT_GT(f.field_gflops, 0.0) << f.isa;
        if (f.isa == "avx2+fma" || f.isa == "avx512") {
            EXPECT_TRUE(f.light_sums_identical_to_avx2) << f.isa;
            EXPECT_TRUE(f.gemm_identical_to_avx2) << f.isa;
        }
    }
    const nlohmann::json j = to_json(r);
    EXPECT_EQ(j["benchmark"], "simd");
    EXPECT_EQ(j["isas"].size(), r.isas.size());
    EXPECT_FALSE(to_text(r).empty());
}

}  // namespace
}  // namespace lsf::bench
