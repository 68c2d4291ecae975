#include "datasets-synthetic/procedural_jade.h"

#include "core/error.h"
#include "datasets-synthetic/noise.h"
#include "datasets-synthetic/sdf.h"

#include <cmath>

namespace lsf::data {
namespace {

Mat3f random_rotation(Rng& rng) {
    const Vec3f axis = rng.unit_vector();
    return Eigen::AngleAxisf(rng.uniform(0.0f, float(kTwoPi)), axis).toRotationMatrix();
}

// Distance to the carved grooves' tubes (a union of thin tori).
float grooves_sdf(const JadeShape& s, const Vec3f& p) {
    float d = 1e3f;
    for (int k = 0; k < s.grooves; ++k)
        d = std::min(d, sdf::torus(s.groove_frame[k].transpose() * p, s.groove_major[k], 0.0022f));
    return d;
}

}  // namespace

JadeShape make_jade_shape(uint64_t seed) {
    Rng rng(derive_seed(seed, "jade.shape"));
    JadeShape s;
    s.seed = seed;
    s.pebble_radii = Vec3f(rng.uniform(0.038f, 0.050f), rng.uniform(0.024f, 0.034f),
                           rng.uniform(0.030f, 0.042f));
    s.bump_amplitude = rng.uniform(0.0015f, 0.0035f);
    s.ring_frame = random_rotation(rng);
    s.ring_major = rng.uniform(0.026f, 0.036f);
    s.ring_minor = rng.uniform(0.008f, 0.013f);
    s.grooves = rng.uniform_int(2, 3);
    for (int k = 0; k < 3; ++k) {
        s.groove_frame[k] = random_rotation(rng);
        s.groove_major[k] = rng.uniform(0.024f, 0.038f);
    }
    // Palette: imperial green, spinach green, celadon, pale "mutton fat".
    const Vec3f bases[] = {
        {0.06f, 0.38f, 0.10f}, {0.10f, 0.25f, 0.10f}, {0.35f, 0.55f, 0.36f}, {0.70f, 0.72f, 0.55f}};
    Rng look(derive_seed(seed, "jade.look"));
    s.base = bases[look.uniform_int(0, 3)] * look.uniform(0.85f, 1.1f);
    s.vein = (s.base + Vec3f(0.55f, 0.50f, 0.45f)).cwiseMin(0.9f);
    s.roughness = look.uniform(0.15f, 0.25f);
    const float mfp_scale = look.uniform(0.8f, 1.25f);
    s.mfp_mm = Vec3f(8.0f, 14.0f, 9.0f) * mfp_scale;
    return s;
}

float jade_sdf(const JadeShape& s, const Vec3f& p) {
    using namespace sdf;
    const uint64_t seed = derive_seed(s.seed, "jade.bumps");
    float d = ellipsoid(p, Vec3f::Zero(), s.pebble_radii) +
              s.bump_amplitude * gradient_noise(p * 28.0f, seed);
    d = smin(d, torus(s.ring_frame.transpose() * p, s.ring_major, s.ring_minor), 0.015f);
    return ssub(d, grooves_sdf(s, p), 0.0015f);
}

ProceduralJade make_procedural_jade(const JadeOptions& options) {
    const std::string where = fmt::format("procedural jade (seed {})", options.seed);
    if (options.texture_size < 64 || options.texture_size > 8192)
        fail(where, "texture size {} out of range (expected 64..8192)", options.texture_size);
    if (!(options.cell_mm >= 0.5f && options.cell_mm <= 8.0f))
        fail(where, "mesh cell {} mm out of range (expected 0.5..8)", options.cell_mm);
    ProceduralJade jade;
    jade.shape = make_jade_shape(options.seed);
    const JadeShape& s = jade.shape;
    const uint64_t seed = derive_seed(options.seed, "jade.texture");

    SurfaceFields fields;
    fields.albedo = [&](const Vec3f& p, const Vec3f& n, float fp) {
        // Cloudy body colour, lighter veins along the zero set of a warped noise, and sparse
        // dark inclusions.
        const float cloud = fbm(p, 30.0f, 3, seed + 1, fp);
        Vec3f a = s.base * (1.0f + 0.25f * cloud);
        const Vec3f warped =
            p + 0.01f * Vec3f(fbm(p, 20.0f, 2, seed + 2, fp), fbm(p, 20.0f, 2, seed + 3, fp),
                              fbm(p, 20.0f, 2, seed + 4, fp));
        const float ridge = std::abs(fbm(warped, 35.0f, 3, seed + 5, fp));
        const float vein = sdf::smoothstep(0.08f, 0.0f, ridge) * 0.6f;
        a = a + (s.vein - a) * vein;
        const Cellular c = cellular(p / 0.004f, seed + 6);
        if (hash_to_unit(c.id) < 0.06f)
            a *= 1.0f - 0.6f * sdf::smoothstep(0.25f, 0.1f, c.f1) * bandlimit_weight(0.002f, fp);
        return Vec3f(a.cwiseMax(0.0f).cwiseMin(0.95f));
    };
    fields.height = [&](const Vec3f& p, const Vec3f& n, float fp) {
        // Polish: a faint low ripple.
        return 0.00002f * fbm(p, 120.0f, 2, seed + 7, fp);
    };
    if (options.roughness_map)
        fields.roughness = [&](const Vec3f& p, const Vec3f& n, float fp) {
            // Rough inside the carved grooves (tool marks), polished elsewhere.
            const float groove = sdf::smoothstep(0.0015f, 0.0f, grooves_sdf(s, p) - 0.0022f);
            return 0.6f + 0.4f * groove;
        };

    SdfAssetOptions build;
    const float extent = s.pebble_radii.maxCoeff() + s.bump_amplitude + 0.005f;
    const float ring = s.ring_major + s.ring_minor + 0.005f;
    const float r = std::max(extent, ring);
    build.bounds = Eigen::AlignedBox3f(Vec3f::Constant(-r), Vec3f::Constant(r));
    build.cell = options.cell_mm * 1e-3f;
    build.target_triangles = options.target_triangles;
    build.texture_size = options.texture_size;
    // The noise displacement raises |grad| up to ~1 + 28 * amplitude * 2.5 < 1.3: margin 2.
    build.lipschitz = 2.0f;
    build.where = where;
    SdfAsset built = build_sdf_asset([&](const Vec3f& p) { return jade_sdf(s, p); }, fields, build);
    jade.asset = std::move(built.asset);
    jade.translation = built.translation;
    jade.stats = built.stats;

    Material& m = jade.asset.material;
    m.type = "jade";
    m.albedo = Vec3f::Ones();
    m.roughness = s.roughness;
    m.ior = 1.61f;
    m.mfp_mm = s.mfp_mm;
    return jade;
}

}  // namespace lsf::data
