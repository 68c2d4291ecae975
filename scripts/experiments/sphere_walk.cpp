// An independent check of the path tracer's subsurface walk on a curved body (bench/RESULTS.md,
// "The ground truth's albedo convention"): the share of the light that a walk entering at the
// pole of an analytic sphere (no mesh, no Embree, none of lsf's code) brings back out, with the
// path tracer's boundary: a cosine-distributed entry, unit extinction, isotropic scattering of
// single-scattering albedo ALPHA, and at the boundary a diffuse exit that reflects back in
// (cosine about the inward normal) with probability F, else lets the walk out.
//
//   g++ -O2 -o sphere_walk scripts/experiments/sphere_walk.cpp
//   ./sphere_walk R_IN_MEAN_FREE_PATHS ALPHA F WALKS
//   e.g. ./sphere_walk 27 0.97193 0.52949 2000000   (albedo 0.5 at IOR 1.4, red on a 0.1 m sphere)
//
// Prints the escaping share P and its standard error; a slab shows P = A at R -> infinity.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

namespace {

struct V {
    double x, y, z;
};
V operator+(V a, V b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V operator*(V a, double s) { return {a.x * s, a.y * s, a.z * s}; }
double dot(V a, V b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V cross(V a, V b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }

std::mt19937_64 rng(7);
double uniform() { return std::uniform_real_distribution<double>(1e-12, 1.0)(rng); }

// A cosine-distributed direction about the unit vector n.
V cosine_about(V n) {
    const double u1 = uniform(), u2 = uniform(), r = std::sqrt(u1), phi = 2.0 * M_PI * u2;
    V t = std::fabs(n.x) > 0.5 ? V{0, 1, 0} : V{1, 0, 0};
    V b = cross(n, t);
    b = b * (1.0 / std::sqrt(dot(b, b)));
    const V c = cross(n, b);
    return b * (r * std::cos(phi)) + c * (r * std::sin(phi)) + n * std::sqrt(1.0 - u1);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 5) {
        std::fprintf(stderr, "usage: %s R_IN_MEAN_FREE_PATHS ALPHA F WALKS\n", argv[0]);
        return 2;
    }
    const double R = std::atof(argv[1]), alpha = std::atof(argv[2]), F = std::atof(argv[3]);
    const long walks = std::atol(argv[4]);
    double escaped = 0.0;
    for (long i = 0; i < walks; ++i) {
        V p{0, 0, R};
        V d = cosine_about({0, 0, -1});
        double w = 1.0;
        while (true) {
            const double t = -std::log(uniform());
            const double b = dot(p, d), c = dot(p, p) - R * R;
            const double t_exit = -b + std::sqrt(std::max(0.0, b * b - c));
            if (t < t_exit) {  // scatter
                p = p + d * t;
                w *= alpha;
                if (w < 1e-6) {  // unbiased roulette
                    if (uniform() >= 0.5) break;
                    w *= 2.0;
                }
                const double z = 1.0 - 2.0 * uniform(), phi = 2.0 * M_PI * uniform();
                const double r = std::sqrt(1.0 - z * z);
                d = {r * std::cos(phi), r * std::sin(phi), z};
                continue;
            }
            p = p + d * t_exit;  // the boundary
            const V n = p * (1.0 / std::sqrt(dot(p, p)));
            p = n * (R * (1.0 - 1e-12));
            if (uniform() < F) {
                d = cosine_about(n * -1.0);
                continue;
            }
            escaped += w;
            break;
        }
    }
    std::printf("R %g alpha %g F %g: P = %.5f +- %.5f\n", R, alpha, F, escaped / walks,
                0.5 / std::sqrt(double(walks)));
}
