// Procedural jade carvings (DESIGN.md section 7, "simple translucent objects"): seeded,
// closed, about 8-10 cm across, textured.
//
// Shape: a pebble (ellipsoid displaced by low-frequency noise) merged with a bulging ring
// (torus) at a seeded orientation, with two or three grooves carved by smooth subtraction of
// thin tori, so the silhouette has both broad convex regions and thin-ish lips for light to
// bleed through. Meshed like the head (sdf_asset.h); centred at the origin, meters, +Y up.
//
// Textures: albedo (single-scattering colour for the random walk) in a seeded jade palette
// from imperial green to pale celadon, with cloudy variation, lighter veins and sparse dark
// inclusions; a faint polish normal map; roughness map (grooves rougher than the polish).
// Material: type "jade", ior 1.61 (nephrite), roughness seeded in [0.15, 0.25] (grooves;
// polished faces about 0.6x), mean free path about (8, 14, 9) mm times a seeded factor in
// [0.8, 1.25]: much longer than skin and longest in green, so thick parts glow green.
#pragma once

#include "core/asset.h"
#include "datasets-synthetic/sdf_asset.h"

#include <cstdint>

namespace lsf::data {

struct JadeShape {
    uint64_t seed = 0;
    Vec3f pebble_radii = Vec3f(0.045f, 0.030f, 0.038f);
    float bump_amplitude = 0.0025f;  // noise displacement, meters
    Mat3f ring_frame = Mat3f::Identity();
    float ring_major = 0.032f, ring_minor = 0.011f;
    int grooves = 2;
    Mat3f groove_frame[3] = {Mat3f::Identity(), Mat3f::Identity(), Mat3f::Identity()};
    float groove_major[3] = {0.03f, 0.03f, 0.03f};
    Vec3f base = Vec3f(0.25f, 0.55f, 0.28f);  // linear RGB
    Vec3f vein = Vec3f(0.75f, 0.85f, 0.72f);
    float roughness = 0.2f;
    Vec3f mfp_mm = Vec3f(8.0f, 14.0f, 9.0f);
};

JadeShape make_jade_shape(uint64_t seed);
float jade_sdf(const JadeShape& shape, const Vec3f& p);  // design frame, meters (cheap)

struct JadeOptions {
    uint64_t seed = 0;
    int texture_size = 1024;
    float cell_mm = 1.0f;
    int64_t target_triangles = 40000;
    bool roughness_map = true;
};

struct ProceduralJade {
    Asset asset;
    JadeShape shape;
    Vec3f translation = Vec3f::Zero();  // asset position = design position + translation
    SdfAssetStats stats;
};

// Throws lsf::Error for out-of-range options (texture size 64..8192, cell 0.5..8 mm).
ProceduralJade make_procedural_jade(const JadeOptions& options);

}  // namespace lsf::data
