#include "bench/runtime_bench.h"

#include "core/clock.h"
#include "core/camera.h"
#include "core/envmap.h"
#include "core/metrics.h"
#include "core/parallel.h"
#include "datasets-synthetic/procedural_hdri.h"
#include "datasets-synthetic/procedural_head.h"
#include "lsf/shader.h"
#include "train/export.h"
#include "train/model.h"

#include <Eigen/Core>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <ctime>

namespace lsf::bench {

namespace {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// CPU time of the whole process (every thread), ms: on a shared machine it moves far less with
// the load than wall time does.
double process_cpu_ms() {
    timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
}

// The renderer's GEMMs as raw Eigen calls: for every tile of `samples` rows, each network's
// layers chained (Y_l = Y_{l-1} W_l^T), the field `field_passes` times. Weights 1 / in keep the
// values O(1) (no denormals). Returns the CPU ms summed over the worker threads (as the
// renderer's per-phase figures are) and the flops.
struct RawGemms {
    std::vector<std::vector<RowMatrix>> nets;  // [net][layer] W [out, in]
    std::vector<int> passes;                   // times per tile

    void add(const std::vector<int>& widths, int times) {
        std::vector<RowMatrix> Ws;
        for (size_t l = 0; l + 1 < widths.size(); ++l)
            Ws.push_back(RowMatrix::Constant(widths[l + 1], widths[l], 1.0f / float(widths[l])));
        nets.push_back(std::move(Ws));
        passes.push_back(times);
    }

    std::pair<double, int64_t> run(int64_t samples, int tile) const {
        std::atomic<int64_t> ns{0}, flops{0};
        parallel_chunks(samples, tile, [&](int64_t, int64_t b, int64_t e) {
            const int n = int(e - b);
            std::vector<RowMatrix> bufs;
            for (size_t k = 0; k < nets.size(); ++k) {
                bufs.emplace_back(RowMatrix::Constant(n, nets[k][0].cols(), 0.5f));
                for (const RowMatrix& W : nets[k]) bufs.emplace_back(n, W.rows());
            }
            int64_t f = 0;
            const auto t0 = Clock::now();
            size_t bi = 0;
            for (size_t k = 0; k < nets.size(); ++k) {
                const size_t first = bi;
                for (int p = 0; p < passes[k]; ++p) {
                    bi = first;
                    for (const RowMatrix& W : nets[k]) {
                        bufs[bi + 1].noalias() = bufs[bi] * W.transpose();
                        f += 2 * int64_t(n) * W.rows() * W.cols();
                        ++bi;
                    }
                }
                ++bi;
            }
            ns += std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count();
            flops += f;
        });
        return {double(ns.load()) * 1e-6, flops.load()};
    }
};

}  // namespace

RuntimeBenchResult run_runtime_bench(const RuntimeBenchOptions& o) {
    RuntimeBenchResult r;
    r.options = o;
    r.threads = tbb::this_task_arena::max_concurrency();

    // Scene: the demo head, a procedural HDRI, a camera framing the face.
    auto t = Clock::now();
    data::HeadOptions ho;
    ho.texture_size = o.texture_size;
    ho.target_triangles = o.head_triangles;
    data::ProceduralHead head = data::make_procedural_head(ho);
    r.head_build_ms = ms_since(t);
    r.triangles = int64_t(head.asset.mesh.triangle_count());
    r.vertices = int64_t(head.asset.mesh.vertex_count());
    data::HdriOptions hdri;
    hdri.kind = data::parse_hdri_kind(o.hdri, "--hdri");
    hdri.width = o.hdri_width;
    const EnvMap env(data::make_procedural_hdri(hdri).image);
    const Eigen::AlignedBox3f box = head.asset.bounds();
    const Camera camera = orbit_camera(box.center(), 0.65f, 25.0f, 5.0f, 30.0f, o.width, o.height);

    // An untrained default-sized model through the real export path.
    ModelConfig cfg;
    cfg.terms.learned_scattering = !o.no_learned_scattering;
    train::Model model(cfg);
    const std::string bytes = encode_weights_file(cfg, train::weights_tensors(model));
    const Shader shader = Shader::from_bytes(
        std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()),
        "bench model");

    t = Clock::now();
    const PreparedAsset pa = shader.prepare(std::make_shared<const Asset>(std::move(head.asset)));
    r.prepare_asset_ms = ms_since(t);
    t = Clock::now();
    const PreparedEnvironment pe = shader.prepare(env);
    r.prepare_environment_ms = ms_since(t);

    // The exact frame: per-sample field, B and Delta prepared once for (asset, environment).
    RenderOptions ro;
    ro.tile_rows = o.tile_rows;
    ro.vertex_cache = false;
    t = Clock::now();
    const PreparedVertexTerms lit = shader.prepare(pa, pe, ro);
    r.prepare_vertex_lighting_ms = ms_since(t);
    for (int i = 0; i < o.warmup; ++i) shader.render(pa, pe, camera, ro, lit);
    std::vector<double> frames, frame_cpu, net_ms;
    RenderResult last;
    for (int i = 0; i < o.repeats; ++i) {
        const double cpu0 = process_cpu_ms();
        last = shader.render(pa, pe, camera, ro, lit);
        frame_cpu.push_back(process_cpu_ms() - cpu0);
        frames.push_back(last.stats.total_ms);
        net_ms.push_back(last.stats.network_cpu_ms());
    }
    r.frame_ms = median(frames);
    r.frame_cpu_ms = median(frame_cpu);
    r.frame_min_ms = *std::min_element(frames.begin(), frames.end());
    r.stats = last.stats.to_json();

    // Network vs raw GEMM of the same shapes, per core, interleaved with nothing else.
    RawGemms raw;
    const nlohmann::json plan = shader.describe();  // a local: the loop reads into it
    for (const auto& n : plan["runtime"]["networks"]) {
        const std::string name = n["name"];
        if (name == "encoder") continue;  // per environment, not per frame
        raw.add(n["gemm_widths"].get<std::vector<int>>(),
                name == "field" ? last.stats.field_samples : 1);
    }
    std::vector<double> gemm_ms;
    int64_t gemm_flops = 0;
    for (int i = 0; i < o.warmup + o.repeats; ++i) {
        const auto [ms, flops] = raw.run(last.stats.samples_shaded, o.tile_rows);
        if (i >= o.warmup) gemm_ms.push_back(ms);
        gemm_flops = flops;
    }
    const double net_cpu = median(net_ms), gemm_cpu = median(gemm_ms);
    r.network_gflops = double(last.stats.network_flops) / (net_cpu * 1e-3) * 1e-9;
    r.gemm_gflops = double(gemm_flops) / (gemm_cpu * 1e-3) * 1e-9;
    r.ratio = r.gemm_gflops > 0 ? r.network_gflops / r.gemm_gflops : 0.0;
    const double tile_cpu =
        last.stats.features_cpu_ms + last.stats.network_cpu_ms() + last.stats.shading_cpu_ms;
    r.network_share = tile_cpu > 0 ? last.stats.network_cpu_ms() / tile_cpu : 0.0;

    // The per-vertex field cache: its prepare, its frame time, its error vs per-sample.
    t = Clock::now();
    RenderOptions cached = ro;
    cached.vertex_cache = true;
    const PreparedVertexTerms vt = shader.prepare(pa, pe, cached);
    r.prepare_vertex_terms_ms = ms_since(t);
    std::vector<double> vframes;
    RenderResult vlast;
    for (int i = 0; i < std::max(1, o.repeats / 2); ++i) {
        vlast = shader.render(pa, pe, camera, cached, vt);
        vframes.push_back(vlast.stats.total_ms);
    }
    r.vertex_cache_frame_ms = median(vframes);
    r.vertex_cache_stats = vlast.stats.to_json();
    std::vector<uint8_t> mask(size_t(last.image.pixel_count()));
    for (size_t i = 0; i < mask.size(); ++i) mask[i] = last.image.pixels[i * 4 + 3] > 0.5f;
    r.vertex_cache_psnr = compare_images(vlast.image, last.image, mask).psnr;
    return r;
}

nlohmann::json to_json(const RuntimeBenchResult& r) {
    const auto& o = r.options;
    return {{"bench", "runtime"},
            {"options",
             {{"width", o.width},
              {"height", o.height},
              {"repeats", o.repeats},
              {"warmup", o.warmup},
              {"hdri", o.hdri},
              {"hdri_width", o.hdri_width},
              {"texture_size", o.texture_size},
              {"head_triangles", o.head_triangles},
              {"tile_rows", o.tile_rows},
              {"no_learned_scattering", o.no_learned_scattering}}},
            {"asset", "procedural head (datasets-synthetic/procedural_head.h, seed 0)"},
            {"threads", r.threads},
            {"triangles", r.triangles},
            {"vertices", r.vertices},
            {"head_build_ms", r.head_build_ms},
            {"prepare_asset_ms", r.prepare_asset_ms},
            {"prepare_environment_ms", r.prepare_environment_ms},
            {"prepare_vertex_lighting_ms", r.prepare_vertex_lighting_ms},
            {"prepare_vertex_terms_ms", r.prepare_vertex_terms_ms},
            {"frame_ms", r.frame_ms},
            {"frame_min_ms", r.frame_min_ms},
            {"frame_cpu_ms", r.frame_cpu_ms},
            {"network_gflops_per_core", r.network_gflops},
            {"gemm_gflops_per_core", r.gemm_gflops},
            {"network_vs_gemm", r.ratio},
            {"network_share_of_tile_cpu", r.network_share},
            {"vertex_cache_frame_ms", r.vertex_cache_frame_ms},
            {"vertex_cache_psnr_vs_per_sample", r.vertex_cache_psnr},
            {"targets", {{"frame_ms", 100.0}, {"network_vs_gemm", 0.5}}},
            {"render_stats", r.stats},
            {"vertex_cache_render_stats", r.vertex_cache_stats}};
}

std::string to_text(const RuntimeBenchResult& r) {
    std::string s;
    s += fmt::format(
        "runtime: {} x {} frame of the procedural head ({} triangles), {} HDRI, {} "
        "threads\n",
        r.options.width, r.options.height, r.triangles, r.options.hdri, r.threads);
    s += fmt::format("  prepare asset            {:9.1f} ms (visibility cache + features)\n",
                     r.prepare_asset_ms);
    s += fmt::format("  prepare environment      {:9.1f} ms (SkyDome + lighting codes)\n",
                     r.prepare_environment_ms);
    s += fmt::format("  prepare vertex lighting  {:9.1f} ms (B, Delta of asset x environment)\n",
                     r.prepare_vertex_lighting_ms);
    s += fmt::format(
        "  frame (median)           {:9.1f} ms  (min {:.1f}; target <= 100), {:.1f} ms CPU\n",
        r.frame_ms, r.frame_min_ms, r.frame_cpu_ms);
    s += fmt::format(
        "  samples / lights         {} shaded, {:.1f} lights per sample of {} ({:.1f} "
        "SIMD lanes, {})\n",
        r.stats["samples_shaded"].get<int64_t>(), r.stats["mean_lights_per_sample"].get<double>(),
        r.stats["lights"].get<int>(), r.stats["mean_lanes_per_sample"].get<double>(),
        r.stats["simd"].get<std::string>());
    s += fmt::format(
        "  network                  {:9.2f} GFLOP/s per core, raw GEMM {:.2f}: "
        "{:.0f}% (target >= 50%)\n",
        r.network_gflops, r.gemm_gflops, 100.0 * r.ratio);
    s += fmt::format("  network share of tiles   {:9.0f}% of CPU time\n", 100.0 * r.network_share);
    s += fmt::format(
        "  phases (CPU ms, 2 cores) features {:.0f}, material {:.0f}, field {:.0f}, "
        "shading {:.0f}; primary rays {:.0f} ms wall\n",
        r.stats["ms"]["features_cpu"].get<double>(), r.stats["ms"]["material_cpu"].get<double>(),
        r.stats["ms"]["field_cpu"].get<double>(), r.stats["ms"]["shading_cpu"].get<double>(),
        r.stats["ms"]["primary"].get<double>());
    s += fmt::format(
        "  vertex cache             {:9.1f} ms/frame (prepare {:.1f} ms), {:.1f} "
        "lights per sample, PSNR {:.1f} dB vs per-sample\n",
        r.vertex_cache_frame_ms, r.prepare_vertex_terms_ms,
        r.vertex_cache_stats["mean_lights_per_sample"].get<double>(), r.vertex_cache_psnr);
    return s;
}

}  // namespace lsf::bench
