// Seeded, platform-independent randomness for the procedural generators: a counter-free RNG,
// integer hashing, gradient noise, fBm and cellular (Worley) noise in 3D.
//
// Everything here is a pure function of its inputs and the seed (no global state, no
// std::*_distribution, whose output differs between standard libraries), so an asset or HDRI
// generated from a seed is bit-identical on every run and thread count.
//
// References:
//   [1] K. Perlin, "Improving Noise", SIGGRAPH 2002 (quintic fade, 12 edge gradients).
//   [2] S. Worley, "A Cellular Texture Basis Function", SIGGRAPH 1996.
#pragma once

#include "core/math.h"
#include "datasets-synthetic/sampler.h"  // mix64, the hash

#include <cstdint>

namespace lsf::data {

// Hash of a lattice point and a seed: the coordinates are spread by distinct odd multipliers
// (distinct points give distinct pre-images for |coordinates| < 2^21) and avalanched once.
inline uint64_t hash3(int32_t x, int32_t y, int32_t z, uint64_t seed) {
    return mix64(seed ^ (uint64_t(uint32_t(x)) * 0x8CB92BA72F3D8DD7ull) ^
                 (uint64_t(uint32_t(y)) * 0xD6E8FEB86659FD93ull) ^
                 (uint64_t(uint32_t(z)) * 0xA0761D6478BD642Full));
}

// Uniform float in [0, 1) from the top 24 bits of a hash.
inline float hash_to_unit(uint64_t h) { return float(h >> 40) * (1.0f / 16777216.0f); }

// Seeds a named stream from a user seed, so adding a parameter to one generator never
// shifts the random numbers another one draws.
uint64_t derive_seed(uint64_t seed, const char* stream);

// SplitMix64 generator: small state, fast, statistically solid for content generation.
class Rng {
public:
    explicit Rng(uint64_t seed) : state_(seed) {}
    uint64_t next() {
        state_ += 0x9E3779B97F4A7C15ull;
        return mix64(state_ - 0x9E3779B97F4A7C15ull);
    }
    float uniform() { return hash_to_unit(next()); }                          // [0, 1)
    float uniform(float lo, float hi) { return lo + (hi - lo) * uniform(); }  // [lo, hi)
    float log_uniform(float lo, float hi);                                    // lo * (hi/lo)^U
    int uniform_int(int lo, int hi_inclusive);
    float normal();       // standard normal (Box-Muller)
    Vec3f unit_vector();  // uniform on the sphere

private:
    uint64_t state_;
};

// Gradient noise [1]: smooth, zero at lattice points, range about [-1, 1]; period 1 lattice.
float gradient_noise(const Vec3f& p, uint64_t seed);

// Fractal sum of `octaves` gradient-noise octaves starting at `frequency` (cycles per unit),
// each octave `lacunarity` x the frequency and `gain` x the amplitude of the previous.
// `footprint` (same unit as p) band-limits the sum: octaves whose wavelength is below two
// footprints fade out, so a baked texture does not alias. Normalised to range about [-1, 1].
float fbm(const Vec3f& p, float frequency, int octaves, uint64_t seed, float footprint = 0.0f,
          float lacunarity = 2.0f, float gain = 0.5f);

// Weight in [0, 1] for a feature of `wavelength` sampled with `footprint`: 1 when the
// wavelength spans 4+ footprints, 0 at 2 or fewer.
float bandlimit_weight(float wavelength, float footprint);

// Cellular noise [2] with one jittered feature point per unit cell.
struct Cellular {
    float f1 = 0.0f;                // distance to the nearest feature point (cell units)
    float f2 = 0.0f;                // distance to the second nearest
    uint64_t id = 0;                // hash of the nearest point's cell (a per-spot random number)
    Vec3f nearest = Vec3f::Zero();  // nearest feature point (same space as p)
};
Cellular cellular(const Vec3f& p, uint64_t seed);

}  // namespace lsf::data
