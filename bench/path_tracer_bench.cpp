#include "bench/path_tracer_bench.h"

#include "core/asset.h"
#include "core/envmap.h"
#include "core/error.h"
#include "core/metrics.h"
#include "core/parallel.h"
#include "core/procedural_mesh.h"
#include "core/scene.h"
#include "datasets-synthetic/path_tracer.h"

#include <fmt/format.h>
#include <tbb/global_control.h>

#include <sys/resource.h>

#include <cmath>

namespace lsf::bench {

namespace {

// Sky gradient plus a bright lobe 30 degrees above the horizon: the shape of an outdoor HDRI
// (most energy in a small region) without a file.
EnvMap bench_environment() {
    const int W = 512, H = 256;
    const Vec3f sun = Vec3f(0.5f, 0.5f, 0.7f).normalized();
    Image image = Image::rgb(W, H);
    for (int j = 0; j < H; ++j)
        for (int i = 0; i < W; ++i) {
            const Vec3f d = equirect_to_direction((i + 0.5f) / W, (j + 0.5f) / H);
            Vec3f L = d.y() > 0.0f ? Vec3f(0.3f, 0.45f, 0.9f) * (0.4f + 0.6f * d.y())
                                   : Vec3f(0.15f, 0.12f, 0.1f);
            const float c = d.dot(sun);
            if (c > std::cos(0.05f)) L += Vec3f(400.0f, 380.0f, 350.0f);
            image.set_rgb(i, j, L);
        }
    return EnvMap(std::move(image));
}

std::vector<uint8_t> hit_mask(const Image& aovs) {
    const int c = aovs.channel_index("mask.Y");
    std::vector<uint8_t> mask(size_t(aovs.pixel_count()), 0);
    int64_t n = 0;
    for (int y = 0; y < aovs.height; ++y)
        for (int x = 0; x < aovs.width; ++x)
            if (aovs.at(x, y)[c] > 0.5f) {
                mask[size_t(y) * aovs.width + x] = 1;
                ++n;
            }
    if (n == 0) mask.clear();
    return mask;
}

double process_cpu_seconds() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// First crossing of `target` dB along the ladder, interpolated in log(spp); -1 if none.
void crossing(const std::vector<ConvergenceStep>& ladder, double target, double* spp,
              double* seconds) {
    *spp = *seconds = -1.0;
    for (size_t i = 0; i < ladder.size(); ++i) {
        if (ladder[i].psnr < target) continue;
        if (i == 0) {
            *spp = ladder[0].spp;
            *seconds = ladder[0].seconds;
            return;
        }
        const ConvergenceStep& a = ladder[i - 1];
        const ConvergenceStep& b = ladder[i];
        const double t = (target - a.psnr) / std::max(b.psnr - a.psnr, 1e-9);
        *spp = std::exp(std::log(double(a.spp)) +
                        t * (std::log(double(b.spp)) - std::log(double(a.spp))));
        // Render time is proportional to spp; scale from the step above.
        *seconds = b.seconds * (*spp / b.spp);
        return;
    }
}

}  // namespace

PathTracerBenchResult run_path_tracer_bench(const PathTracerBenchOptions& o) {
    if (o.spp < 1) fail("bench path-tracer", "--spp: expected >= 1, got {}", o.spp);
    if (o.reference_spp < 4)
        fail("bench path-tracer", "--reference-spp: expected >= 4, got {}", o.reference_spp);

    Asset asset;
    EnvMap env;
    Camera camera;
    PathTracerBenchResult r;
    if (!o.scene.empty()) {
        const SceneDesc scene = load_scene_file(o.scene);
        asset = load_scene_asset(scene);
        env = load_scene_environment(scene);
        camera = scene.camera;
        r.scene = o.scene;
    } else {
        asset = make_procedural_asset("sphere", 0.1f, Vec3f::Zero(), "bench sphere");
        asset.material.type = "skin";
        env = bench_environment();
        camera.position = Vec3f(0.0f, 0.05f, 0.45f);
        camera.look_at = Vec3f::Zero();
        camera.fov_y_deg = 30.0f;
        camera.width = camera.height = 128;
        r.scene = "procedural skin sphere";
    }
    if (o.width > 0 || o.height > 0) {
        const float aspect = camera.aspect();
        camera.width = o.width > 0 ? o.width : std::max(1, int(std::lround(o.height * aspect)));
        camera.height = o.height > 0 ? o.height : std::max(1, int(std::lround(o.width / aspect)));
    }
    r.material = asset.material.type;
    r.width = camera.width;
    r.height = camera.height;
    r.triangles = int64_t(asset.mesh.triangle_count());
    r.threads =
        int(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));

    data::RenderSettings s;
    s.spp = o.spp;
    s.seed = o.seed;
    s.channel_split = o.channel_split;
    r.channel_split = o.channel_split;
    s.diffuse_boundary = o.diffuse_boundary;
    r.diffuse_boundary = o.diffuse_boundary;
    s.progress = false;
    {
        const data::PathTracer tracer(asset, env, s);
        const double cpu0 = process_cpu_seconds();
        const data::PathTraceResult all = tracer.render(camera);
        r.cpu_seconds = process_cpu_seconds() - cpu0;
        r.paths_per_cpu_second = double(all.paths) / std::max(r.cpu_seconds, 1e-9);
        r.spp = all.spp_done;
        r.seconds = all.seconds;
        r.paths_per_second = all.paths_per_second();
        r.rays_per_second = all.rays_per_second();
        r.rays_per_path = double(all.rays) / double(std::max<int64_t>(all.paths, 1));
        if (o.single_core) {
            ThreadLimit one(1);
            const data::PathTraceResult single = tracer.render(camera);
            r.paths_per_second_one_core = single.paths_per_second();
            r.rays_per_second_one_core = single.rays_per_second();
        }
    }

    if (o.convergence) {
        data::RenderSettings ref_s = s;
        ref_s.spp = o.reference_spp;
        ref_s.seed = o.seed + 1000003;  // independent of the ladder's samples
        ref_s.aovs = true;
        ref_s.progress = true;
        const data::PathTraceResult ref = data::PathTracer(asset, env, ref_s).render(camera);
        r.reference_spp = ref.spp_done;
        r.reference_seconds = ref.seconds;
        const std::vector<uint8_t> mask = hit_mask(ref.aovs);
        for (int spp = 1; spp <= o.reference_spp / 4; spp *= 2) {
            data::RenderSettings ls = s;
            ls.spp = spp;
            const data::PathTraceResult img = data::PathTracer(asset, env, ls).render(camera);
            const ImageMetrics m = compare_images(img.beauty, ref.beauty, mask);
            r.ladder.push_back({spp, img.seconds, m.psnr, m.ssim});
        }
        crossing(r.ladder, 30.0, &r.spp_30db, &r.seconds_30db);
        crossing(r.ladder, 35.0, &r.spp_35db, &r.seconds_35db);
    }
    return r;
}

nlohmann::json to_json(const PathTracerBenchResult& r) {
    nlohmann::json j = {{"bench", "path-tracer"},
                        {"scene", r.scene},
                        {"material", r.material},
                        {"width", r.width},
                        {"height", r.height},
                        {"triangles", r.triangles},
                        {"threads", r.threads},
                        {"spp", r.spp},
                        {"channel_split", r.channel_split},
                        {"diffuse_boundary", r.diffuse_boundary},
                        {"seconds", r.seconds},
                        {"paths_per_second", r.paths_per_second},
                        {"rays_per_second", r.rays_per_second},
                        {"rays_per_path", r.rays_per_path},
                        {"cpu_seconds", r.cpu_seconds},
                        {"paths_per_cpu_second", r.paths_per_cpu_second}};
    if (r.paths_per_second_one_core > 0) {
        j["paths_per_second_one_core"] = r.paths_per_second_one_core;
        j["rays_per_second_one_core"] = r.rays_per_second_one_core;
        j["all_over_one_core"] = r.paths_per_second / r.paths_per_second_one_core;
    }
    if (!r.ladder.empty()) {
        nlohmann::json ladder = nlohmann::json::array();
        for (const ConvergenceStep& s : r.ladder)
            ladder.push_back(
                {{"spp", s.spp}, {"seconds", s.seconds}, {"psnr", s.psnr}, {"ssim", s.ssim}});
        j["convergence"] = {{"reference_spp", r.reference_spp},
                            {"reference_seconds", r.reference_seconds},
                            {"ladder", ladder},
                            {"spp_30db", r.spp_30db},
                            {"seconds_30db", r.seconds_30db},
                            {"spp_35db", r.spp_35db},
                            {"seconds_35db", r.seconds_35db}};
    }
    return j;
}

std::string to_text(const PathTracerBenchResult& r) {
    std::string s = fmt::format(
        "path-tracer: {} ({}), {} x {}, {} triangles, {} spp, {} threads\n"
        "  all cores : {:.3g} paths/s, {:.3g} rays/s ({:.1f} rays/path), {:.2f} s; "
        "{:.3g} paths per CPU-second\n",
        r.scene, r.material, r.width, r.height, r.triangles, r.spp, r.threads, r.paths_per_second,
        r.rays_per_second, r.rays_per_path, r.seconds, r.paths_per_cpu_second);
    if (r.paths_per_second_one_core > 0)
        s += fmt::format("  one core  : {:.3g} paths/s, {:.3g} rays/s (all / one x{:.2f})\n",
                         r.paths_per_second_one_core, r.rays_per_second_one_core,
                         r.paths_per_second / r.paths_per_second_one_core);
    if (!r.ladder.empty()) {
        s += fmt::format("  convergence vs {} spp reference ({:.1f} s):\n", r.reference_spp,
                         r.reference_seconds);
        for (const ConvergenceStep& c : r.ladder)
            s += fmt::format("    {:6d} spp {:9.3f} s  PSNR {:6.2f} dB  SSIM {:.4f}\n", c.spp,
                             c.seconds, c.psnr, c.ssim);
        auto fmt_target = [](double spp, double sec) {
            return spp < 0 ? std::string("not reached")
                           : fmt::format("{:.0f} spp, {:.2f} s", spp, sec);
        };
        s += fmt::format("  30 dB: {}\n  35 dB: {}\n", fmt_target(r.spp_30db, r.seconds_30db),
                         fmt_target(r.spp_35db, r.seconds_35db));
    }
    return s;
}

}  // namespace lsf::bench
