// The walk's albedo inversion; see slab_albedo.h.
#include "datasets-synthetic/slab_albedo.h"

#include "core/error.h"
#include "core/fs.h"
#include "core/parallel.h"
#include "core/shading/fresnel.h"
#include "datasets-synthetic/bsdfs.h"
#include "datasets-synthetic/sampler.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace lsf::data {
namespace {

constexpr double kTable[] = {
#include "datasets-synthetic/slab_albedo_table.inc"
};
static_assert(std::size(kTable) == kSlabAlbedoSteps + 1, "slab_albedo_table.inc: wrong length");

// The committed table, checked once: G(0) = 1 at s = 0, G = 0 at s = 1, strictly decreasing in
// between (the inversion's bisection relies on it).
const std::vector<double>& checked_table() {
    static const std::vector<double> table = [] {
        std::vector<double> t(std::begin(kTable), std::end(kTable));
        const char* where = "datasets-synthetic/slab_albedo_table.inc";
        if (t.front() != 1.0 || t.back() != 0.0)
            fail(where, "expected G = 1 at s = 0 and 0 at s = 1, got {} and {}", t.front(),
                 t.back());
        for (size_t i = 1; i < t.size(); ++i)
            if (!(t[i] < t[i - 1]))
                fail(where, "expected G strictly decreasing in s, not at node {} ({} after {})", i,
                     t[i], t[i - 1]);
        return t;
    }();
    return table;
}

// Uniform in (0, 1), never 0: keeps -log(u) finite and every flight longer than 0.
double uniform_open(Pcg32& rng) { return (double(rng.next_u32() >> 8) + 0.5) * 0x1p-24; }

// One excursion of the walk in the half-space z > 0 (depth in mean free paths): it enters at
// z = 0 with a cosine-distributed direction, flies exponential distances and scatters
// isotropically (only the direction cosine along the inward normal matters) until it reaches
// z = 0 again. Returns the scattering events on the way, or -1 past max_events.
int64_t excursion(Pcg32& rng, int64_t max_events) {
    double z = 0.0;
    double mu = std::sqrt(uniform_open(rng));  // cosine entry: density 2 mu on (0, 1)
    for (int64_t n = 0;;) {
        z += -std::log(uniform_open(rng)) * mu;
        if (z <= 0.0) return n;
        if (++n > max_events) return -1;
        mu = 1.0 - 2.0 * uniform_open(rng);  // isotropic phase
    }
}

// Scattering events that make alpha_max^n < 1e-12 for the largest alpha < 1 (at least 1000).
int64_t event_budget(const std::vector<double>& alpha) {
    double alpha_max = 0.0;
    for (double a : alpha)
        if (a < 1.0) alpha_max = std::max(alpha_max, a);
    if (!(alpha_max > 0.0)) return 1000;
    return std::max<int64_t>(1000, int64_t(std::ceil(std::log(1e-12) / std::log(alpha_max))));
}

void check_alpha(const std::vector<double>& alpha, int64_t walks, const char* where) {
    if (walks < 1) fail(where, "walks: expected >= 1, got {}", walks);
    for (double a : alpha)
        if (!(a >= 0.0 && a <= 1.0)) fail(where, "alpha: expected values in [0, 1], got {}", a);
}

// Mean of alpha_i^n over walks, n = events(rng) per walk (-1: the walk never returns). Chunked
// with fixed boundaries and reduced in chunk order, so the result does not depend on threads.
template <typename Events>
std::vector<double> mean_over_walks(const std::vector<double>& alpha, int64_t walks, uint64_t seed,
                                    Events&& events) {
    const size_t m = alpha.size();
    std::vector<double> log_alpha(m);
    for (size_t i = 0; i < m; ++i) log_alpha[i] = alpha[i] > 0.0 ? std::log(alpha[i]) : 0.0;
    constexpr int64_t kChunk = 4096;
    const int64_t chunks = (walks + kChunk - 1) / kChunk;
    std::vector<std::vector<double>> partial(size_t(chunks), std::vector<double>(m, 0.0));
    parallel_chunks(walks, kChunk, [&](int64_t c, int64_t w0, int64_t w1) {
        std::vector<double>& sum = partial[size_t(c)];
        for (int64_t w = w0; w < w1; ++w) {
            Pcg32 rng(mix64(seed ^ mix64(uint64_t(w))));
            const int64_t n = events(rng);
            if (n < 0) continue;
            for (size_t i = 0; i < m; ++i) {
                if (alpha[i] >= 1.0) continue;
                if (alpha[i] <= 0.0) continue;
                sum[i] += std::exp(double(n) * log_alpha[i]);
            }
        }
    });
    std::vector<double> mean(m, 0.0);
    for (const auto& p : partial)
        for (size_t i = 0; i < m; ++i) mean[i] += p[i];
    for (size_t i = 0; i < m; ++i)
        mean[i] = alpha[i] >= 1.0 ? 1.0 : alpha[i] <= 0.0 ? 0.0 : mean[i] / double(walks);
    return mean;
}

}  // namespace

float walk_exit_reflectance(float ior) {
    if (std::abs(ior - 1.0f) < RoughDielectricBsdf::kIndexMatchedEps) return 0.0f;
    return shading::internal_diffuse_reflectance(ior);
}

double slab_albedo_from_excursion(double G, double F) {
    G = std::clamp(G, 0.0, 1.0);
    return (1.0 - F) * G / (1.0 - F * G);
}

double excursion_albedo_from_slab(double A, double F) {
    A = std::clamp(A, 0.0, 1.0);
    return A / (1.0 - F + F * A);
}

double excursion_albedo(double alpha) {
    const std::vector<double>& G = checked_table();
    const double s = std::sqrt(std::clamp(1.0 - alpha, 0.0, 1.0));
    const double x = s * kSlabAlbedoSteps;
    const int i = std::min(int(x), kSlabAlbedoSteps - 1);
    const double f = x - i;
    return G[size_t(i)] + f * (G[size_t(i) + 1] - G[size_t(i)]);
}

double single_scattering_from_excursion(double g) {
    const std::vector<double>& G = checked_table();
    if (!(g < 1.0)) return 1.0;  // also NaN: a white medium, never absorbing
    if (!(g > 0.0)) return 0.0;
    // G[lo] >= g > G[hi], G strictly decreasing.
    int lo = 0, hi = kSlabAlbedoSteps;
    while (hi - lo > 1) {
        const int mid = (lo + hi) / 2;
        (G[size_t(mid)] >= g ? lo : hi) = mid;
    }
    const double s =
        (lo + (G[size_t(lo)] - g) / (G[size_t(lo)] - G[size_t(hi)])) / double(kSlabAlbedoSteps);
    return std::clamp(1.0 - s * s, 0.0, 1.0);
}

double slab_albedo(double alpha, float ior) {
    return slab_albedo_from_excursion(excursion_albedo(alpha), walk_exit_reflectance(ior));
}

double single_scattering_albedo(double A, float ior) {
    if (!(A < 1.0)) return 1.0;
    return single_scattering_from_excursion(
        excursion_albedo_from_slab(A, walk_exit_reflectance(ior)));
}

const std::vector<double>& slab_albedo_table() { return checked_table(); }

std::vector<double> slab_albedo_nodes() {
    std::vector<double> alpha(kSlabAlbedoSteps + 1);
    for (int i = 0; i <= kSlabAlbedoSteps; ++i) {
        const double s = double(i) / kSlabAlbedoSteps;
        alpha[size_t(i)] = 1.0 - s * s;
    }
    return alpha;
}

std::vector<double> simulate_excursion_albedo(const std::vector<double>& alpha, int64_t walks,
                                              uint64_t seed) {
    check_alpha(alpha, walks, "excursion albedo");
    const int64_t budget = event_budget(alpha);
    return mean_over_walks(alpha, walks, seed,
                           [budget](Pcg32& rng) { return excursion(rng, budget); });
}

std::vector<double> simulate_slab_albedo(const std::vector<double>& alpha, double F, int64_t walks,
                                         uint64_t seed) {
    check_alpha(alpha, walks, "slab albedo");
    if (!(F >= 0.0 && F < 1.0)) fail("slab albedo", "F: expected [0, 1), got {}", F);
    const int64_t budget = event_budget(alpha);
    return mean_over_walks(alpha, walks, seed, [budget, F](Pcg32& rng) -> int64_t {
        int64_t total = 0;
        while (true) {
            const int64_t n = excursion(rng, budget - total);
            if (n < 0) return -1;
            total += n;
            if (uniform_open(rng) >= F) return total;  // the diffuse exit lets it out
        }
    });
}

void write_slab_albedo_table(const std::filesystem::path& path, const std::vector<double>& G,
                             int64_t walks, uint64_t seed) {
    if (G.size() != size_t(kSlabAlbedoSteps) + 1)
        fail(path.string(), "expected {} table values, got {}", kSlabAlbedoSteps + 1, G.size());
    std::string text = fmt::format(
        "// Generated by `lsf datagen albedo-table --walks {} --seed {}`; do not edit.\n"
        "// G(alpha): the excursion albedo of our random walk in an index-matched half-space "
        "under\n"
        "// a cosine entry (datasets-synthetic/slab_albedo.h), at s = sqrt(1 - alpha) = i / {},\n"
        "// i = 0 .. {}.\n",
        walks, seed, kSlabAlbedoSteps, kSlabAlbedoSteps);
    for (size_t i = 0; i < G.size(); ++i) text += fmt::format("{:.10f},\n", G[i]);
    atomic_write_text(path, text);
}

}  // namespace lsf::data
