#include "bench/simd_bench.h"
#include "bench/timing.h"

#include "core/error.h"
#include "lsf/frozen_network.h"
#include "model/shading_light_sums.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <random>

namespace lsf::bench {

namespace {

double seconds_of(const std::function<void()>& f) {
    const auto t0 = Clock::now();
    f();
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The ISAs this machine runs, narrowest first (an ISA it lacks resolves to a narrower one).
std::vector<SimdIsa> machine_isas() {
    std::vector<SimdIsa> isas;
    for (SimdIsa isa : {SimdIsa::Portable, SimdIsa::Avx2, SimdIsa::Avx512})
        if (resolve_simd_isa(isa) == isa) isas.push_back(isa);
    return isas;
}

Vec3f random_unit(std::mt19937& rng) {
    std::normal_distribution<float> g(0.0f, 1.0f);
    Vec3f v;
    do v = Vec3f(g(rng), g(rng), g(rng));
    while (v.squaredNorm() < 1e-6f);
    return v.normalized();
}

struct LightWorkload {
    LightsSoA soa;
    std::vector<ShadeInputs<float>> in;
    std::vector<detail::ShadeCommon<float>> common;
    std::vector<std::vector<uint8_t>> vertex_bits;  // a pool of vertices' light bits
    std::vector<int> verts;                         // 3 per sample, into vertex_bits
    std::vector<float> bary;                        // 3 per sample
};

LightWorkload light_workload(const SimdBenchOptions& o) {
    std::mt19937 rng(o.seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<Vec3f> dirs, L;
    for (int k = 0; k < o.lights; ++k) {
        dirs.push_back(random_unit(rng));
        L.push_back(Vec3f(u(rng), u(rng), u(rng)) * 0.01f);
    }
    LightWorkload w;
    w.soa = LightsSoA(LightsView{o.lights, dirs.data(), L.data()}, nullptr, LightOrder::Spatial);
    const int pool = 512;
    w.vertex_bits.resize(size_t(pool));
    for (auto& bits : w.vertex_bits) {
        bits.assign(size_t(light_bit_bytes(w.soa)), 0);
        for (int k = 0; k < o.lights; ++k)
            if (u(rng) < o.visible) bits[size_t(k >> 3)] |= uint8_t(1u << (k & 7));
    }
    for (int s = 0; s < o.samples; ++s) {
        ShadeInputs<float> in;
        in.n = random_unit(rng);
        do in.wo = random_unit(rng);
        while (in.n.dot(in.wo) < 0.05f);
        in.roughness = 0.4f;
        in.eta = 1.4f;
        in.specular = 1.0f;
        in.sigma = Vec3f(o.sigma, 0.6f * o.sigma, 0.3f * o.sigma);
        w.in.push_back(in);
        w.common.push_back(detail::shade_common(in));
        const float b0 = u(rng), b1 = (1.0f - b0) * u(rng);
        for (int v = 0; v < 3; ++v) w.verts.push_back(int(rng() % uint32_t(pool)));
        w.bary.insert(w.bary.end(), {b0, b1, 1.0f - b0 - b1});
    }
    return w;
}

// One pass over the samples; the sums of every sample into `sums` (6 floats each).
void light_pass(const LightWorkload& w, SimdIsa isa, std::vector<float>& sums,
                int64_t* contributing, int64_t* lanes) {
    int64_t c = 0, l = 0;
    for (size_t s = 0; s < w.in.size(); ++s) {
        LightVisibility vis;
        for (int v = 0; v < 3; ++v) {
            vis.light_bits[v] = w.vertex_bits[size_t(w.verts[3 * s + size_t(v)])].data();
            vis.bary[v] = w.bary[3 * s + size_t(v)];
        }
        LightSumCounts n;
        const LightSums<float> r =
            shade_light_sums_simd(w.in[s], w.common[s], w.soa, vis, true, &n, isa);
        for (int ch = 0; ch < 3; ++ch) {
            sums[6 * s + size_t(ch)] = r.surface[ch];
            sums[6 * s + 3 + size_t(ch)] = r.subsurface[ch];
        }
        c += n.contributing;
        l += n.lanes;
    }
    *contributing = c;
    *lanes = l;
}

struct Net {
    NetSpec spec;
    WeightsFile file;
};

Net make_net(const char* name, const std::vector<int>& widths, uint32_t seed) {
    Net n;
    n.spec.name = name;
    n.spec.widths = widths;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (int l = 0; l < n.spec.layers(); ++l) {
        const int in = widths[size_t(l)], out = widths[size_t(l) + 1];
        WeightsTensor W{n.spec.weight_name(l), {out, in}, {}}, b{n.spec.bias_name(l), {out}, {}};
        for (int i = 0; i < out * in; ++i) W.data.push_back(u(rng) / std::sqrt(float(in)));
        for (int i = 0; i < out; ++i) b.data.push_back(0.1f * u(rng));
        n.file.tensors.push_back(std::move(W));
        n.file.tensors.push_back(std::move(b));
    }
    return n;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

SimdBenchResult run_simd_bench(const SimdBenchOptions& o) {
    if (o.lights < 1 || o.samples < 1 || o.tile_rows < 1 || o.repeats < 1)
        fail("bench simd", "lights {}, samples {}, tile rows {}, repeats {}; expected >= 1",
             o.lights, o.samples, o.tile_rows, o.repeats);
    SimdBenchResult r;
    r.options = o;
    r.best_light_sums = simd_isa_name(SimdIsa::Best);
    r.best_gemm = simd_isa_name(FrozenMlp::resolve_isa(SimdIsa::Best));
    const std::vector<SimdIsa> isas = machine_isas();
    const size_t n = isas.size();
    r.isas.resize(n);
    for (size_t i = 0; i < n; ++i) r.isas[i].isa = simd_isa_name(isas[i]);
    const auto avx2 = std::find(isas.begin(), isas.end(), SimdIsa::Avx2);
    const size_t ref = avx2 == isas.end() ? 0 : size_t(avx2 - isas.begin());

    // Light sums.
    const LightWorkload w = light_workload(o);
    std::vector<std::vector<float>> sums(n, std::vector<float>(6 * size_t(o.samples)));
    std::vector<double> best(n, std::numeric_limits<double>::infinity());
    std::vector<int64_t> contributing(n), lanes(n);
    for (size_t i = 0; i < n; ++i)  // warm-up
        light_pass(w, isas[i], sums[i], &contributing[i], &lanes[i]);
    for (int rep = 0; rep < o.repeats; ++rep)
        for (size_t i = 0; i < n; ++i)
            best[i] = std::min(best[i], seconds_of([&] {
                                   light_pass(w, isas[i], sums[i], &contributing[i], &lanes[i]);
                               }));
    r.contributing_per_sample = double(contributing[ref]) / o.samples;
    for (size_t i = 0; i < n; ++i) {
        SimdIsaFigures& f = r.isas[i];
        f.light_ns_per_sample = best[i] * 1e9 / o.samples;
        f.light_speedup_vs_avx2 = best[ref] / best[i];
        f.light_sums_identical_to_avx2 =
            same_bits(sums[i], sums[ref]) && contributing[i] == contributing[ref];
        f.lanes_per_sample = double(lanes[i]) / o.samples;
    }

    // GEMM: the two networks on one tile.
    const Net nets[2] = {make_net("material", {30, 32, 32, 12}, o.seed + 1),
                         make_net("field", {30, 64, 64, 64, 36}, o.seed + 2)};
    for (int k = 0; k < 2; ++k) {
        const FrozenMlp net(nets[k].spec, nets[k].file);
        std::mt19937 rng(o.seed + 3);
        std::uniform_real_distribution<float> u(-1.0f, 1.0f);
        std::vector<float> x(size_t(o.tile_rows) * size_t(net.in()));
        for (float& v : x) v = u(rng);
        std::vector<std::vector<float>> y(
            n, std::vector<float>(size_t(o.tile_rows) * size_t(net.out())));
        std::vector<float> scratch;
        // Forwards per timed repeat: ~20 ms at ~30 GFLOP/s.
        const int64_t flops = net.flops(o.tile_rows);
        const int calls = std::max(1, int(30e9 * 0.02 / double(flops)));
        auto pass = [&](size_t i) {
            for (int c = 0; c < calls; ++c)
                net.forward(x.data(), o.tile_rows, net.in(), y[i].data(), scratch, nullptr,
                            isas[i]);
        };
        std::fill(best.begin(), best.end(), std::numeric_limits<double>::infinity());
        for (size_t i = 0; i < n; ++i) pass(i);  // warm-up
        for (int rep = 0; rep < o.repeats; ++rep)
            for (size_t i = 0; i < n; ++i)
                best[i] = std::min(best[i], seconds_of([&] { pass(i); }));
        for (size_t i = 0; i < n; ++i) {
            const double gflops = double(flops) * calls / best[i] * 1e-9;
            SimdIsaFigures& f = r.isas[i];
            (k == 0 ? f.material_gflops : f.field_gflops) = gflops;
            (k == 0 ? f.material_speedup_vs_avx2 : f.field_speedup_vs_avx2) = best[ref] / best[i];
            f.gemm_identical_to_avx2 =
                (k == 0 || f.gemm_identical_to_avx2) && same_bits(y[i], y[ref]);
        }
    }
    return r;
}

nlohmann::json to_json(const SimdBenchResult& r) {
    const SimdBenchOptions& o = r.options;
    nlohmann::json isas = nlohmann::json::array();
    for (const SimdIsaFigures& f : r.isas)
        isas.push_back({{"isa", f.isa},
                        {"light_ns_per_sample", f.light_ns_per_sample},
                        {"light_speedup_vs_avx2", f.light_speedup_vs_avx2},
                        {"light_sums_identical_to_avx2", f.light_sums_identical_to_avx2},
                        {"lanes_per_sample", f.lanes_per_sample},
                        {"material_gflops", f.material_gflops},
                        {"field_gflops", f.field_gflops},
                        {"material_speedup_vs_avx2", f.material_speedup_vs_avx2},
                        {"field_speedup_vs_avx2", f.field_speedup_vs_avx2},
                        {"gemm_identical_to_avx2", f.gemm_identical_to_avx2}});
    return {{"benchmark", "simd"},
            {"lights", o.lights},
            {"samples", o.samples},
            {"sigma", o.sigma},
            {"visible", o.visible},
            {"tile_rows", o.tile_rows},
            {"repeats", o.repeats},
            {"best_light_sums", r.best_light_sums},
            {"best_gemm", r.best_gemm},
            {"contributing_per_sample", r.contributing_per_sample},
            {"isas", isas}};
}

std::string to_text(const SimdBenchResult& r) {
    const SimdBenchOptions& o = r.options;
    std::string s = fmt::format(
        "SIMD kernels, one thread, best of {} interleaved repeats; Best: light sums {}, GEMM {}\n"
        "  light sums: {} lights, {} samples, {:.1f} contributing per sample\n"
        "  GEMM: material [30,32,32,12] and field [30,64,64,64,36], tiles of {} rows\n"
        "  {:<10} {:>10} {:>8} {:>6} {:>9} {:>13} {:>8} {:>13} {:>8} {:>6}\n",
        o.repeats, r.best_light_sums, r.best_gemm, o.lights, o.samples, r.contributing_per_sample,
        o.tile_rows, "isa", "ns/sample", "vs avx2", "same", "lanes", "material GF/s", "vs avx2",
        "field GF/s", "vs avx2", "same");
    for (const SimdIsaFigures& f : r.isas)
        s += fmt::format(
            "  {:<10} {:>10.1f} {:>8.3f} {:>6} {:>9.1f} {:>13.2f} {:>8.3f} {:>13.2f} "
            "{:>8.3f} {:>6}\n",
            f.isa, f.light_ns_per_sample, f.light_speedup_vs_avx2,
            f.light_sums_identical_to_avx2 ? "yes" : "no", f.lanes_per_sample, f.material_gflops,
            f.material_speedup_vs_avx2, f.field_gflops, f.field_speedup_vs_avx2,
            f.gemm_identical_to_avx2 ? "yes" : "no");
    return s;
}

}  // namespace lsf::bench
