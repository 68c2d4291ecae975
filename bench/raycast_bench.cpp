#include "bench/raycast_bench.h"
#include "bench/timing.h"

#include "core/asset.h"
#include "core/parallel.h"
#include "core/procedural_mesh.h"
#include "core/raycast.h"
#include "model/visibility.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/global_control.h>

#include <bit>
#include <chrono>
#include <ctime>
#include <random>

namespace lsf::bench {

namespace {

// Radially displaced UV sphere; displacement depends only on the direction, so the seam and
// pole duplicates stay bit-identical and the mesh stays closed.
Mesh bumpy_sphere(int segments, int rings) {
    Mesh m = make_uv_sphere(0.1f, segments, rings);
    for (Vec3f& p : m.positions) {
        const Vec3f d = p.normalized();
        const float theta = std::acos(std::clamp(d.y(), -1.0f, 1.0f));
        const float phi = std::atan2(d.x(), -d.z());
        p *= 1.0f + 0.2f * std::sin(6.0f * theta) * std::cos(5.0f * phi);
    }
    m.normals.clear();
    m.tangents.clear();
    // Regenerating normals / tangents is the point here, not worth a warning.
    const auto level = spdlog::get_level();
    spdlog::set_level(spdlog::level::err);
    AssetReport report;
    finalize_mesh(m, report, "bench mesh");
    spdlog::set_level(level);
    return m;
}

std::vector<Ray> surface_rays(const Mesh& m, int64_t n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    std::uniform_int_distribution<int> tri(0, int(m.triangles.size()) - 1);
    std::vector<Ray> rays(static_cast<size_t>(n));
    for (Ray& r : rays) {
        const Vec3i& t = m.triangles[tri(rng)];
        float a = u01(rng), b = u01(rng);
        if (a + b > 1.0f) {
            a = 1.0f - a;
            b = 1.0f - b;
        }
        const Vec3f p =
            (1 - a - b) * m.positions[t[0]] + a * m.positions[t[1]] + b * m.positions[t[2]];
        const Vec3f ng = (m.positions[t[1]] - m.positions[t[0]])
                             .cross(m.positions[t[2]] - m.positions[t[0]])
                             .normalized();
        const Vec3f n = ((1 - a - b) * m.normals[t[0]] + a * m.normals[t[1]] + b * m.normals[t[2]])
                            .normalized();
        // Cosine-weighted direction about n (Malley), kept above the geometric surface.
        const float r1 = u01(rng), r2 = u01(rng);
        const float rad = std::sqrt(r1), phi = float(kTwoPi) * r2;
        Vec3f tx, ty;
        orthonormal_basis(n, tx, ty);
        Vec3f d = (rad * std::cos(phi) * tx + rad * std::sin(phi) * ty +
                   std::sqrt(std::max(0.0f, 1 - r1)) * n)
                      .normalized();
        if (d.dot(ng) <= 0.0f) d = (d - 2.0f * d.dot(ng) * ng).normalized();
        r.o = offset_ray_origin(p, ng, d);
        r.d = d;
    }
    return rays;
}

double thread_cpu_seconds() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// Best of `repeats` in rays per second: by wall clock, and by the calling thread's CPU time
// (meaningful for one-core runs on a busy machine, where wall time includes waiting).
struct Rate {
    double wall = 0.0;
    double cpu = 0.0;
};

template <typename Fn>
Rate best_rate(int64_t rays, int repeats, Fn&& fn) {
    Rate best;
    for (int i = 0; i < std::max(1, repeats); ++i) {
        const auto t0 = Clock::now();
        const double c0 = thread_cpu_seconds();
        fn();
        best.cpu = std::max(best.cpu, double(rays) / std::max(thread_cpu_seconds() - c0, 1e-9));
        best.wall = std::max(best.wall, double(rays) / std::max(seconds_since(t0), 1e-9));
    }
    return best;
}

}  // namespace

RaycastBenchResult run_raycast_bench(const RaycastBenchOptions& o) {
    RaycastBenchResult r;
    const Mesh mesh = o.mesh.empty() ? bumpy_sphere(o.segments, o.rings) : load_asset(o.mesh).mesh;
    r.mesh = o.mesh.empty() ? "procedural sphere" : o.mesh;
    r.triangles = int64_t(mesh.triangle_count());
    r.vertices = int64_t(mesh.vertex_count());
    r.rays = o.rays;
    const auto t0 = Clock::now();
    const RayScene scene(mesh);
    r.build_ms = 1e3 * seconds_since(t0);
    r.threads =
        int(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));

    const std::vector<Ray> rays = surface_rays(mesh, o.rays, o.seed);
    std::vector<uint8_t> occ(rays.size());
    std::vector<Hit> hits(rays.size());

    r.occlusion_all_cores = best_rate(o.rays, o.repeats, [&] { scene.occluded(rays, occ); }).wall;
    r.closest_all_cores = best_rate(o.rays, o.repeats, [&] { scene.intersect(rays, hits); }).wall;
    int64_t blocked = 0;
    for (uint8_t b : occ) blocked += b;
    r.occluded_fraction = double(blocked) / std::max<int64_t>(1, o.rays);
    {
        // With one allowed worker the calling thread runs every chunk itself, so its CPU time
        // is the whole cost.
        ThreadLimit one(1);
        Rate rate = best_rate(o.rays, o.repeats, [&] { scene.occluded(rays, occ); });
        r.occlusion_one_core = rate.wall;
        r.occlusion_one_core_cpu = rate.cpu;
        rate = best_rate(o.rays, o.repeats, [&] { scene.intersect(rays, hits); });
        r.closest_one_core = rate.wall;
        r.closest_one_core_cpu = rate.cpu;
        // One Embree call per ray, on the calling thread.
        rate = best_rate(o.rays, o.repeats, [&] {
            for (size_t i = 0; i < rays.size(); ++i) occ[i] = scene.occluded(rays[i]);
        });
        r.occlusion_single_ray_api = rate.wall;
        r.occlusion_single_ray_api_cpu = rate.cpu;
        rate = best_rate(o.rays, o.repeats, [&] {
            for (size_t i = 0; i < rays.size(); ++i) hits[i] = scene.intersect(rays[i]);
        });
        r.closest_single_ray_api = rate.wall;
        r.closest_single_ray_api_cpu = rate.cpu;
    }
    if (o.visibility) {
        const RayScene fast(mesh, RayScene::Traversal::Fast);
        VisibilityCache cache, cache_fast;
        r.visibility_seconds = r.visibility_fast_seconds = 1e30;
        for (int rep = 0; rep < 3; ++rep) {
            auto tv = Clock::now();
            cache = build_visibility_cache(scene, mesh, 800);
            r.visibility_seconds = std::min(r.visibility_seconds, seconds_since(tv));
            tv = Clock::now();
            cache_fast = build_visibility_cache(fast, mesh, 800);
            r.visibility_fast_seconds = std::min(r.visibility_fast_seconds, seconds_since(tv));
        }
        for (size_t i = 0; i < cache.words().size(); ++i) {
            const uint64_t robust = cache.words()[i], fast = cache_fast.words()[i];
            r.visibility_fast_bits_differ += std::popcount(robust ^ fast);
            r.visibility_fast_leaks += std::popcount(~robust & fast);
        }
        // Rays cast = upper-hemisphere candidates per vertex.
        for (int v = 0; v < cache.vertex_count(); ++v)
            for (int c = 0; c < cache.candidates(); ++c)
                r.visibility_rays += mesh.normals[v].dot(cache.directions()[c]) > 0.0f;
    }
    return r;
}

nlohmann::json to_json(const RaycastBenchResult& r) {
    nlohmann::json j = {
        {"bench", "raycast"},
        {"mesh", r.mesh},
        {"triangles", r.triangles},
        {"vertices", r.vertices},
        {"rays", r.rays},
        {"threads", r.threads},
        {"build_ms", r.build_ms},
        {"occluded_fraction", r.occluded_fraction},
        {"occlusion_rays_per_s",
         {{"one_core", r.occlusion_one_core},
          {"all_cores", r.occlusion_all_cores},
          {"all_over_one", r.occlusion_all_cores / r.occlusion_one_core},
          {"single_ray_api_one_core", r.occlusion_single_ray_api},
          {"stream_over_single_ray_api", r.occlusion_one_core / r.occlusion_single_ray_api}}},
        {"one_core_rays_per_cpu_s",
         {{"occlusion", r.occlusion_one_core_cpu},
          {"occlusion_single_ray_api", r.occlusion_single_ray_api_cpu},
          {"closest_hit", r.closest_one_core_cpu},
          {"closest_hit_single_ray_api", r.closest_single_ray_api_cpu}}},
        {"closest_hit_rays_per_s",
         {{"one_core", r.closest_one_core},
          {"all_cores", r.closest_all_cores},
          {"all_over_one", r.closest_all_cores / r.closest_one_core},
          {"single_ray_api_one_core", r.closest_single_ray_api},
          {"stream_over_single_ray_api", r.closest_one_core / r.closest_single_ray_api}}},
    };
    if (r.visibility_seconds > 0.0)
        j["visibility_cache"] = {
            {"seconds", r.visibility_seconds},
            {"rays", r.visibility_rays},
            {"rays_per_s", double(r.visibility_rays) / r.visibility_seconds},
            {"fast_seconds", r.visibility_fast_seconds},
            {"fast_over_robust", r.visibility_fast_seconds / r.visibility_seconds},
            {"fast_bits_differ", r.visibility_fast_bits_differ},
            {"fast_leaks", r.visibility_fast_leaks}};
    return j;
}

std::string to_text(const RaycastBenchResult& r) {
    auto mrays = [](double x) { return x / 1e6; };
    std::string s = fmt::format(
        "raycast: {}, {} triangles, {} vertices, {} rays per run, BVH build {:.1f} ms, {} "
        "threads\n"
        "  occlusion   : {:7.2f} Mrays/s one core, {:7.2f} Mrays/s all cores (x{:.2f}); "
        "single-ray API {:.2f} Mrays/s (stream x{:.2f}); {:.1f}% blocked\n"
        "  closest hit : {:7.2f} Mrays/s one core, {:7.2f} Mrays/s all cores (x{:.2f}); "
        "single-ray API {:.2f} Mrays/s (stream x{:.2f})\n",
        r.mesh, r.triangles, r.vertices, r.rays, r.build_ms, r.threads, mrays(r.occlusion_one_core),
        mrays(r.occlusion_all_cores), r.occlusion_all_cores / r.occlusion_one_core,
        mrays(r.occlusion_single_ray_api), r.occlusion_one_core / r.occlusion_single_ray_api,
        100.0 * r.occluded_fraction, mrays(r.closest_one_core), mrays(r.closest_all_cores),
        r.closest_all_cores / r.closest_one_core, mrays(r.closest_single_ray_api),
        r.closest_one_core / r.closest_single_ray_api);
    s += fmt::format(
        "  one core by CPU time (load-independent): occlusion {:.2f} Mrays/s (single-ray API "
        "{:.2f}), closest hit {:.2f} Mrays/s (single-ray API {:.2f})\n",
        mrays(r.occlusion_one_core_cpu), mrays(r.occlusion_single_ray_api_cpu),
        mrays(r.closest_one_core_cpu), mrays(r.closest_single_ray_api_cpu));
    if (r.visibility_seconds > 0.0)
        s += fmt::format(
            "  visibility cache (800 candidates): {:.2f} s, {:.2f} Mrays/s; fast traversal "
            "{:.2f}x the time, {} of {} bits differ ({} of them leaks)\n",
            r.visibility_seconds, mrays(double(r.visibility_rays) / r.visibility_seconds),
            r.visibility_fast_seconds / r.visibility_seconds, r.visibility_fast_bits_differ,
            r.visibility_rays, r.visibility_fast_leaks);
    return s;
}

}  // namespace lsf::bench
