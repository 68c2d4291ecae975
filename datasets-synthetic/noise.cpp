#include "datasets-synthetic/noise.h"

#include <cmath>

namespace lsf::data {

uint64_t derive_seed(uint64_t seed, const char* stream) {
    // FNV-1a of the stream name, then mixed with the seed.
    uint64_t h = 0xCBF29CE484222325ull;
    for (const char* c = stream; *c; ++c) h = (h ^ uint8_t(*c)) * 0x100000001B3ull;
    return mix64(seed ^ mix64(h));
}

float Rng::log_uniform(float lo, float hi) { return lo * std::pow(hi / lo, uniform()); }

int Rng::uniform_int(int lo, int hi_inclusive) {
    const uint64_t span = uint64_t(int64_t(hi_inclusive) - lo + 1);
    return lo + int(next() % span);
}

float Rng::normal() {
    // Box-Muller; 1 - U keeps the log argument in (0, 1].
    const float u1 = 1.0f - uniform(), u2 = uniform();
    return std::sqrt(-2.0f * std::log(u1)) * std::cos(float(kTwoPi) * u2);
}

Vec3f Rng::unit_vector() {
    const float z = uniform(-1.0f, 1.0f);
    const float phi = float(kTwoPi) * uniform();
    const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
    return {r * std::cos(phi), r * std::sin(phi), z};
}

namespace {

inline float fade(float t) { return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f); }

// Dot of one of the 12 cube-edge gradients [1] with the offset (x, y, z).
inline float grad_dot(uint64_t h, float x, float y, float z) {
    switch (h % 12) {
        case 0: return x + y;
        case 1: return -x + y;
        case 2: return x - y;
        case 3: return -x - y;
        case 4: return x + z;
        case 5: return -x + z;
        case 6: return x - z;
        case 7: return -x - z;
        case 8: return y + z;
        case 9: return -y + z;
        case 10: return y - z;
        default: return -y - z;
    }
}

inline float lerp(float a, float b, float t) { return a + (b - a) * t; }

}  // namespace

float gradient_noise(const Vec3f& p, uint64_t seed) {
    const float fx = std::floor(p.x()), fy = std::floor(p.y()), fz = std::floor(p.z());
    const int32_t ix = int32_t(fx), iy = int32_t(fy), iz = int32_t(fz);
    const float x = p.x() - fx, y = p.y() - fy, z = p.z() - fz;
    const float u = fade(x), v = fade(y), w = fade(z);
    float c[8];
    for (int k = 0; k < 8; ++k) {
        const int dx = k & 1, dy = (k >> 1) & 1, dz = (k >> 2) & 1;
        c[k] = grad_dot(hash3(ix + dx, iy + dy, iz + dz, seed), x - dx, y - dy, z - dz);
    }
    const float x00 = lerp(c[0], c[1], u), x10 = lerp(c[2], c[3], u);
    const float x01 = lerp(c[4], c[5], u), x11 = lerp(c[6], c[7], u);
    // The 12-gradient noise peaks near +-1 only rarely; 0.9 keeps the typical range ~[-1, 1].
    return lerp(lerp(x00, x10, v), lerp(x01, x11, v), w) * 0.9f;
}

float bandlimit_weight(float wavelength, float footprint) {
    if (footprint <= 0.0f) return 1.0f;
    const float t = std::clamp((wavelength / footprint - 2.0f) / 2.0f, 0.0f, 1.0f);
    return t * t * (3.0f - 2.0f * t);
}

float fbm(const Vec3f& p, float frequency, int octaves, uint64_t seed, float footprint,
          float lacunarity, float gain) {
    float sum = 0.0f, norm = 0.0f, amplitude = 1.0f, f = frequency;
    for (int o = 0; o < octaves; ++o) {
        const float w = bandlimit_weight(1.0f / f, footprint);
        // Each octave gets its own seed and an irrational offset so lattice zeros don't align.
        if (w > 0.0f)
            sum +=
                w * amplitude *
                gradient_noise(p * f + Vec3f(0.31f, 0.73f, 0.57f) * float(o), seed + uint64_t(o));
        norm += amplitude;
        amplitude *= gain;
        f *= lacunarity;
    }
    return norm > 0.0f ? sum / norm * 1.4f : 0.0f;  // fBm's spread shrinks with octaves
}

Cellular cellular(const Vec3f& p, uint64_t seed) {
    const float fx = std::floor(p.x()), fy = std::floor(p.y()), fz = std::floor(p.z());
    const int32_t ix = int32_t(fx), iy = int32_t(fy), iz = int32_t(fz);
    Cellular out;
    float d1 = 1e30f, d2 = 1e30f;
    for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
                const uint64_t h = hash3(ix + dx, iy + dy, iz + dz, seed);
                // Three 21-bit jitters from one hash.
                constexpr float k21 = 1.0f / 2097152.0f;
                const Vec3f q(fx + float(dx) + float(h & 0x1FFFFF) * k21,
                              fy + float(dy) + float((h >> 21) & 0x1FFFFF) * k21,
                              fz + float(dz) + float((h >> 42) & 0x1FFFFF) * k21);
                const float d = (q - p).squaredNorm();
                if (d < d1) {
                    d2 = d1;
                    d1 = d;
                    out.id = h;  // re-mixed below: its bits also made the jitter
                    out.nearest = q;
                } else if (d < d2) {
                    d2 = d;
                }
            }
    out.id = mix64(out.id);
    out.f1 = std::sqrt(d1);
    out.f2 = std::sqrt(d2);
    return out;
}

}  // namespace lsf::data
