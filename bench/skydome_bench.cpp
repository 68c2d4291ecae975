#include "bench/skydome_bench.h"
#include "bench/timing.h"

#include "core/envmap.h"
#include "core/error.h"
#include "core/parallel.h"

#include <fmt/format.h>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <limits>

namespace lsf::bench {

namespace {

template <typename F>
double best_ms(int repeats, F&& f) {
    double best = std::numeric_limits<double>::infinity();
    for (int r = 0; r < repeats; ++r) {
        const auto t0 = Clock::now();
        f();
        best = std::min(best, std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    }
    return best;
}

// Gradient sky over a dim ground plus a 0.53 degree sun 1e5 x the sky; the sun's pixels get the
// disc's area fraction (8 x 8 sub-samples) so it exists at any resolution.
EnvMap sky_and_sun(int W, int H) {
    const Vec3f sun = Vec3f(0.35f, 0.55f, -0.6f).normalized();
    const double radius = 0.5 * 0.53 * kPi / 180.0, cos_r = std::cos(radius);
    const double reach = radius + 2.0 * (kTwoPi / W + kPi / H);
    const Vec3f sun_L = 1e5f * Vec3f(1.0f, 0.95f, 0.9f);
    Image image = Image::rgb(W, H);
    parallel_for(0, H, 4, [&](int64_t j) {
        for (int i = 0; i < W; ++i) {
            const Vec3f d = equirect_to_direction((i + 0.5f) / W, (j + 0.5f) / H);
            const float t = std::sqrt(std::max(d.y(), 0.0f));
            Vec3f L =
                d.y() >= 0.0f
                    ? Vec3f((1 - t) * Vec3f(0.9f, 0.95f, 1.0f) + t * Vec3f(0.25f, 0.45f, 1.0f))
                    : Vec3f(0.3f, 0.25f, 0.2f);
            if (std::acos(std::clamp(double(d.dot(sun)), -1.0, 1.0)) < reach) {
                int inside = 0;
                for (int b = 0; b < 8; ++b)
                    for (int a = 0; a < 8; ++a)
                        inside += double(equirect_to_direction((i + (a + 0.5f) / 8) / W,
                                                               (j + (b + 0.5f) / 8) / H)
                                             .dot(sun)) >= cos_r;
                L += sun_L * (inside / 64.0f);
            }
            image.set_rgb(i, int(j), L);
        }
    });
    return EnvMap(std::move(image), 30.0f);
}

}  // namespace

SkydomeBenchResult run_skydome_bench(const SkydomeBenchOptions& o) {
    if (o.width < 1 || o.height < 1)
        fail("bench skydome", "size {} x {}; expected >= 1 x 1", o.width, o.height);
    if (o.repeats < 1) fail("bench skydome", "repeats is {}; expected >= 1", o.repeats);
    SkyDomeSettings settings;
    settings.candidates = o.candidates;
    settings.validate("bench skydome");

    const EnvMap env = sky_and_sun(o.width, o.height);
    SkydomeBenchResult r;
    r.width = o.width;
    r.height = o.height;
    r.candidates = o.candidates;
    r.repeats = o.repeats;
    // --threads caps parallelism through a global_control, which the arena size does not show.
    r.threads = int(std::min<size_t>(
        size_t(tbb::this_task_arena::max_concurrency()),
        tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)));

    volatile double sink = 0.0;  // keeps the baseline from being optimised away
    r.energy_pass_ms = best_ms(o.repeats, [&] { sink = sink + env.energy()[0]; });
    r.cells_ms = best_ms(o.repeats, [&] {
        sink =
            sink + skydome_cells(env, o.candidates, settings.min_samples_per_cell).solid_angle[0];
    });
    LightSet lights;
    r.skydome_ms = best_ms(o.repeats, [&] { lights = build_skydome(env, settings); });
    r.stats = lights.stats;
    if (o.brute_force)
        r.brute_cells_ms = best_ms(1, [&] {
            sink = sink + skydome_cells(env, o.candidates, settings.min_samples_per_cell, true)
                              .solid_angle[0];
        });
    return r;
}

nlohmann::json to_json(const SkydomeBenchResult& r) {
    nlohmann::json j = {
        {"benchmark", "skydome"},
        {"width", r.width},
        {"height", r.height},
        {"candidates", r.candidates},
        {"repeats", r.repeats},
        {"threads", r.threads},
        {"energy_pass_ms", r.energy_pass_ms},
        {"cells_ms", r.cells_ms},
        {"skydome_ms", r.skydome_ms},
        {"skydome_vs_energy_pass", r.skydome_ms / r.energy_pass_ms},
        {"megapixels_per_second", r.width * double(r.height) / (r.skydome_ms * 1e3)},
        {"stats", r.stats.to_json()}};
    if (r.brute_cells_ms > 0.0) {
        j["brute_cells_ms"] = r.brute_cells_ms;
        j["grid_speedup"] = r.brute_cells_ms / r.cells_ms;
    }
    return j;
}

std::string to_text(const SkydomeBenchResult& r) {
    std::string s = fmt::format(
        "SkyDome build, {} x {} HDRI (sky + 1e5 sun), {} candidates, {} threads, best of {}\n"
        "  energy pass (baseline)  {:9.2f} ms\n"
        "  Voronoi cells           {:9.2f} ms\n"
        "  build_skydome           {:9.2f} ms   {:.1f} x the energy pass, {:.1f} Mpixel/s\n",
        r.width, r.height, r.candidates, r.threads, r.repeats, r.energy_pass_ms, r.cells_ms,
        r.skydome_ms, r.skydome_ms / r.energy_pass_ms,
        r.width * double(r.height) / (r.skydome_ms * 1e3));
    if (r.brute_cells_ms > 0.0)
        s += fmt::format("  brute-force cells       {:9.2f} ms   grid lookup is {:.1f} x faster\n",
                         r.brute_cells_ms, r.brute_cells_ms / r.cells_ms);
    s += fmt::format("  {} lights ({} centroid), kept {:.4f}, residual {:.4f}, clipped {:.4f}\n",
                     r.stats.kept_lights, r.stats.centroid_lights, r.stats.kept_fraction,
                     r.stats.residual_fraction, r.stats.clipped_fraction);
    return s;
}

}  // namespace lsf::bench
