#include "bench/runtime_bench.h"
#include "bench/timing.h"

#include "core/clock.h"
#include "core/camera.h"
#include "core/envmap.h"
#include "core/metrics.h"
#include "core/parallel.h"
#include "datasets-synthetic/procedural_hdri.h"
#include "datasets-synthetic/procedural_head.h"
#include "lsf/shader.h"
#include "model/shading_light_sums.h"

#include <Eigen/Core>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <ctime>
#include <filesystem>

#include <unistd.h>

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

// The renderer's GEMMs as raw Eigen calls: for every tile of `samples` rows, each network's
// layers chained (Y_l = Y_{l-1} W_l^T), the field `field_passes` times. Weights 1 / in keep the
// values O(1) (no denormals). Returns the CPU ms summed over the worker threads (as the
// renderer's per-phase figures are) and the flops.
struct RendererGemms {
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

double psnr_of(const Image& test, const Image& reference) {
    return compare_images(test, reference, coverage_mask(reference)).psnr;
}

// `repeats` timed renders after `warmup`: medians of wall and process CPU time.
RuntimeModeFigures time_frames(const Shader& shader, const PreparedAsset& pa,
                               const PreparedEnvironment& pe, const Camera& camera,
                               const RenderOptions& ro, const PreparedVertexTerms& vt, int warmup,
                               int repeats, RenderResult* last) {
    for (int i = 0; i < warmup; ++i) shader.render(pa, pe, camera, ro, vt);
    std::vector<double> frames, cpu;
    for (int i = 0; i < repeats; ++i) {
        const double cpu0 = process_cpu_ms();
        *last = shader.render(pa, pe, camera, ro, vt);
        cpu.push_back(process_cpu_ms() - cpu0);
        frames.push_back(last->stats.total_ms);
    }
    RuntimeModeFigures m;
    m.frame_ms = median(frames);
    m.frame_min_ms = *std::min_element(frames.begin(), frames.end());
    m.frame_cpu_ms = median(cpu);
    m.stats = last->stats.to_json();
    return m;
}

// The light sums' flops of a frame: its SIMD lanes times the kernel's flops per lane for the
// terms it sums.
double light_sum_flops(const RenderStats& st, const ModelTerms& terms, bool cached_direct) {
    int per_lane = kLightLaneFlopsCommon;
    if (terms.surface) per_lane += kLightLaneFlopsSurface;
    if (terms.subsurface && !cached_direct) per_lane += kLightLaneFlopsSubsurface;
    return double(st.light_lanes) * per_lane;
}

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
    const auto orbit = [&](float yaw, int w, int h) {
        return orbit_camera(box.center(), 0.65f, yaw, 5.0f, 30.0f, w, h);
    };
    const Camera camera = orbit(25.0f, o.width, o.height);

    const Shader shader = o.model.empty() ? Shader::general() : Shader::load(o.model);
    r.peak = measure_machine_peak();

    const auto asset = std::make_shared<const Asset>(std::move(head.asset));
    // The cold prepare writes a prepared-asset file, and a second prepare reads it, as a second
    // `lsf render --cache DIR` does; the cold figure leaves the file's write out.
    const std::filesystem::path dir =
        std::filesystem::temp_directory_path() / fmt::format("lsf-bench-runtime-{}", getpid());
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);  // a cold prepare: no file of an earlier process
    t = Clock::now();
    const PreparedAsset pa = shader.prepare(asset, dir);
    r.prepare_asset = pa.stats();
    r.prepare_cache_write_ms = r.prepare_asset["cache_write_ms"].get<double>();
    r.prepare_asset_ms = ms_since(t) - r.prepare_cache_write_ms;
    {
        t = Clock::now();
        const PreparedAsset again = shader.prepare(asset, dir);
        r.prepare_asset_cached_ms = ms_since(t);
        r.prepare_asset_from_cache = again.stats()["from_cache"].get<bool>();
        std::filesystem::remove_all(dir, ec);
    }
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
    RenderResult last;
    r.exact = time_frames(shader, pa, pe, camera, ro, lit, o.warmup, o.repeats, &last);

    // The per-vertex cache of the view-independent terms: its prepare, frame, error.
    RenderOptions cached = ro;
    cached.vertex_cache = true;
    cached.vertex_cache_view_nodes = o.view_nodes;
    t = Clock::now();
    const PreparedVertexTerms vt = shader.prepare(pa, pe, cached);
    r.prepare_vertex_terms_ms = ms_since(t);
    RenderResult vlast;
    r.cached =
        time_frames(shader, pa, pe, camera, cached, vt, std::min(o.warmup, 1), o.repeats, &vlast);
    r.vertex_cache_psnr = psnr_of(vlast.image, last.image);

    // Floors at the measured FMA peak, in CPU ms as the phases are.
    const double peak = r.peak.fma_gflops_per_core * 1e9;
    const ModelTerms& terms = shader.config().terms;
    if (peak > 0) {
        r.network_floor_cpu_ms = double(last.stats.network_flops) / peak * 1e3;
        r.light_floor_cpu_ms = light_sum_flops(last.stats, terms, false) / peak * 1e3;
        if (r.network_floor_cpu_ms > 0)
            r.network_over_floor = last.stats.network_cpu_ms() / r.network_floor_cpu_ms;
        if (r.light_floor_cpu_ms > 0)
            r.shading_over_floor = last.stats.shading_cpu_ms / r.light_floor_cpu_ms;
        const double floor_wall =
            (r.network_floor_cpu_ms + r.light_floor_cpu_ms) / double(std::max(r.threads, 1));
        if (floor_wall > 0) r.frame_over_floor = r.exact.frame_ms / floor_wall;
    }

    // Network vs raw GEMM of the same shapes, per core, interleaved with nothing else.
    RendererGemms raw;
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
    const double net_cpu = last.stats.network_cpu_ms(), gemm_cpu = median(gemm_ms);
    if (net_cpu > 0) r.network_gflops = double(last.stats.network_flops) / (net_cpu * 1e-3) * 1e-9;
    if (gemm_cpu > 0) r.gemm_gflops = double(gemm_flops) / (gemm_cpu * 1e-3) * 1e-9;
    r.ratio = r.gemm_gflops > 0 ? r.network_gflops / r.gemm_gflops : 0.0;
    const double tile_cpu =
        last.stats.features_cpu_ms + last.stats.network_cpu_ms() + last.stats.shading_cpu_ms;
    r.network_share = tile_cpu > 0 ? last.stats.network_cpu_ms() / tile_cpu : 0.0;

    // One large frame per mode.
    if (o.large > 0) {
        const Camera big = orbit(25.0f, o.large, o.large);
        RenderResult le, lc;
        r.large_exact_ms = time_frames(shader, pa, pe, big, ro, lit, 0, 1, &le).frame_ms;
        r.large_cached_ms = time_frames(shader, pa, pe, big, cached, vt, 0, 1, &lc).frame_ms;
        r.large_cached_psnr = psnr_of(lc.image, le.image);
    }

    // The turntable: a full orbit, everything prepared once for all its frames.
    if (o.frames > 0) {
        double exact_ms = 0, cached_ms = 0, min_psnr = 1e9;
        for (int i = 0; i < o.frames; ++i) {
            const Camera c = orbit(25.0f + 360.0f * float(i) / float(o.frames), o.width, o.height);
            const RenderResult e = shader.render(pa, pe, c, ro, lit);
            const RenderResult v = shader.render(pa, pe, c, cached, vt);
            exact_ms += e.stats.total_ms;
            cached_ms += v.stats.total_ms;
            const double psnr = psnr_of(v.image, e.image);
            spdlog::debug("turntable frame {}: {:.1f} ms, vertex cache {:.1f} ms, {:.2f} dB", i,
                          e.stats.total_ms, v.stats.total_ms, psnr);
            min_psnr = std::min(min_psnr, psnr);
        }
        const double prepare = r.prepare_asset_ms + r.prepare_environment_ms;
        r.turntable_exact_ms = exact_ms / o.frames;
        r.turntable_cached_ms = cached_ms / o.frames;
        r.turntable_exact_amortised_ms =
            (prepare + r.prepare_vertex_lighting_ms + exact_ms) / o.frames;
        r.turntable_cached_amortised_ms =
            (prepare + r.prepare_vertex_terms_ms + cached_ms) / o.frames;
        r.turntable_cached_min_psnr = min_psnr;
    }
    return r;
}

nlohmann::json to_json(const RuntimeBenchResult& r) {
    const auto& o = r.options;
    const auto mode = [](const RuntimeModeFigures& m) {
        return nlohmann::json{{"frame_ms", m.frame_ms},
                              {"frame_min_ms", m.frame_min_ms},
                              {"frame_cpu_ms", m.frame_cpu_ms},
                              {"render_stats", m.stats}};
    };
    return {
        {"bench", "runtime"},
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
          {"model", o.model.empty() ? "built-in general model" : o.model},
          {"frames", o.frames},
          {"large", o.large},
          {"view_nodes", o.view_nodes}}},
        {"asset", "procedural head (datasets-synthetic/procedural_head.h, seed 0)"},
        {"threads", r.threads},
        {"triangles", r.triangles},
        {"vertices", r.vertices},
        {"head_build_ms", r.head_build_ms},
        {"prepare_asset_ms", r.prepare_asset_ms},
        {"prepare_asset", r.prepare_asset},
        {"prepare_asset_cached_ms", r.prepare_asset_cached_ms},
        {"prepare_asset_from_cache", r.prepare_asset_from_cache},
        {"prepare_cache_write_ms", r.prepare_cache_write_ms},
        {"prepare_environment_ms", r.prepare_environment_ms},
        {"prepare_vertex_lighting_ms", r.prepare_vertex_lighting_ms},
        {"prepare_vertex_terms_ms", r.prepare_vertex_terms_ms},
        {"frame_ms", r.exact.frame_ms},
        {"frame_min_ms", r.exact.frame_min_ms},
        {"frame_cpu_ms", r.exact.frame_cpu_ms},
        {"machine_peak", r.peak.to_json()},
        {"floors",
         {{"network_cpu_ms", r.network_floor_cpu_ms},
          {"light_sums_cpu_ms", r.light_floor_cpu_ms},
          {"network_over_floor", r.network_over_floor},
          {"shading_over_floor", r.shading_over_floor},
          {"frame_over_floor", r.frame_over_floor}}},
        {"network_gflops_per_core", r.network_gflops},
        {"gemm_gflops_per_core", r.gemm_gflops},
        {"network_vs_gemm", r.ratio},
        {"network_share_of_tile_cpu", r.network_share},
        {"vertex_cache_frame_ms", r.cached.frame_ms},
        {"vertex_cache_psnr_vs_per_sample", r.vertex_cache_psnr},
        {"vertex_cache", mode(r.cached)},
        {"large",
         {{"side", o.large},
          {"frame_ms", r.large_exact_ms},
          {"vertex_cache_frame_ms", r.large_cached_ms},
          {"vertex_cache_psnr_vs_per_sample", r.large_cached_psnr}}},
        {"turntable",
         {{"frames", o.frames},
          {"frame_ms", r.turntable_exact_ms},
          {"amortised_ms", r.turntable_exact_amortised_ms},
          {"vertex_cache_frame_ms", r.turntable_cached_ms},
          {"vertex_cache_amortised_ms", r.turntable_cached_amortised_ms},
          {"vertex_cache_min_psnr_vs_per_sample", r.turntable_cached_min_psnr}}},
        {"targets", {{"frame_ms", 30.0}, {"prepare_asset_ms", 300.0}, {"vertex_cache_psnr", 40.0}}},
        {"render_stats", r.exact.stats}};
}

std::string to_text(const RuntimeBenchResult& r) {
    const auto& a = r.prepare_asset;
    const auto& st = r.exact.stats;
    std::string s;
    s += fmt::format(
        "runtime: {} x {} frame of the procedural head ({} triangles), {} HDRI, {} threads, {}\n",
        r.options.width, r.options.height, r.triangles, r.options.hdri, r.threads,
        r.options.model.empty() ? "built-in general model" : r.options.model);
    s += fmt::format(
        "  prepare asset            {:9.1f} ms (target <= 300): scene {:.0f}, visibility {:.0f}, "
        "back {:.0f}, diffusion {:.0f}, features {:.0f}\n",
        r.prepare_asset_ms, a["scene_ms"].get<double>(), a["visibility_ms"].get<double>(),
        a["back_visibility_ms"].get<double>(), a["diffusion_kernel_ms"].get<double>(),
        a["features_ms"].get<double>());
    s += fmt::format(
        "  prepare asset, cached    {:9.1f} ms (the second run with --cache; {}, written in {:.0f} "
        "ms)\n",
        r.prepare_asset_cached_ms, r.prepare_asset_from_cache ? "read" : "NOT read",
        r.prepare_cache_write_ms);
    s += fmt::format("  prepare environment      {:9.1f} ms (SkyDome, specular map, codes)\n",
                     r.prepare_environment_ms);
    s += fmt::format("  prepare vertex lighting  {:9.1f} ms (B, Delta of asset x environment)\n",
                     r.prepare_vertex_lighting_ms);
    s += fmt::format(
        "  frame (median)           {:9.1f} ms  (min {:.1f}; target <= 30), {:.1f} ms CPU\n",
        r.exact.frame_ms, r.exact.frame_min_ms, r.exact.frame_cpu_ms);
    s += fmt::format(
        "  samples / lights         {} shaded, {:.1f} lights per sample of {} ({:.1f} "
        "SIMD lanes, {})\n",
        st["samples_shaded"].get<int64_t>(), st["mean_lights_per_sample"].get<double>(),
        st["lights"].get<int>(), st["mean_lanes_per_sample"].get<double>(),
        st["simd"].get<std::string>());
    s += fmt::format(
        "  phases (CPU ms)          features {:.0f}, material {:.0f}, field {:.0f}, shading "
        "{:.0f}; primary rays {:.0f} ms wall\n",
        st["ms"]["features_cpu"].get<double>(), st["ms"]["material_cpu"].get<double>(),
        st["ms"]["field_cpu"].get<double>(), st["ms"]["shading_cpu"].get<double>(),
        st["ms"]["primary"].get<double>());
    s += fmt::format(
        "  machine peak             {:9.1f} GFLOP/s per core ({} FMA; avx2 {:.1f}, avx512 "
        "{:.1f})\n",
        r.peak.fma_gflops_per_core, r.peak.isa, r.peak.avx2_fma, r.peak.avx512_fma);
    s += fmt::format(
        "  floors (CPU ms)          network {:.1f} (phase {:.1f}x it), light sums {:.1f} "
        "(shading {:.1f}x it); frame {:.1f}x the two floors\n",
        r.network_floor_cpu_ms, r.network_over_floor, r.light_floor_cpu_ms, r.shading_over_floor,
        r.frame_over_floor);
    s += fmt::format(
        "  network                  {:9.2f} GFLOP/s per core, raw Eigen GEMM {:.2f}: {:.0f}%; "
        "{:.0f}% of tile CPU\n",
        r.network_gflops, r.gemm_gflops, 100.0 * r.ratio, 100.0 * r.network_share);
    s += fmt::format(
        "  vertex cache             {:9.1f} ms/frame (prepare {:.1f} ms), {:.1f} ms CPU, PSNR "
        "{:.1f} dB vs per-sample (target >= 40)\n",
        r.cached.frame_ms, r.prepare_vertex_terms_ms, r.cached.frame_cpu_ms, r.vertex_cache_psnr);
    if (r.options.large > 0)
        s += fmt::format(
            "  {0} x {0}              {1:9.1f} ms; vertex cache {2:.1f} ms, {3:.1f} dB\n",
            r.options.large, r.large_exact_ms, r.large_cached_ms, r.large_cached_psnr);
    if (r.options.frames > 0)
        s += fmt::format(
            "  turntable, {} frames     {:9.1f} ms/frame ({:.1f} with prepare amortised); vertex "
            "cache {:.1f} ({:.1f}), min {:.1f} dB\n",
            r.options.frames, r.turntable_exact_ms, r.turntable_exact_amortised_ms,
            r.turntable_cached_ms, r.turntable_cached_amortised_ms, r.turntable_cached_min_psnr);
    return s;
}

}  // namespace lsf::bench
