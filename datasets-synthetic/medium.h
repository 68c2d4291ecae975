// The homogeneous scattering medium inside skin / jade assets (DESIGN.md section 6), from the
// artist-facing parameters: the albedo map (the colour the surface shows), the mean free path
// per channel (how far light travels) and the boundary's IOR.
//
//   sigma_t = 1 / mfp                      per channel, 1/m (mfp is given in millimetres)
//   alpha   = single_scattering_albedo(A, ior) of slab_albedo.h, per channel
//   sigma_s = alpha sigma_t,  sigma_a = (1 - alpha) sigma_t,  isotropic phase function
//
// The inversion is the walk's own (slab_albedo.h): a thick slab under a uniform white
// environment returns E_spec(wo) + (1 - E_spec(wo)) A for every view direction, the dielectric
// boundary's internal reflections included (skin's boundary sends about half of the light that
// reaches it back in). Known values at ior 1.4: A = 0.5 -> alpha ~ 0.972; A = 0.8 -> alpha ~
// 0.997 (several hundred scattering events per walk); A = 1 -> alpha = 1 exactly.
//
// Other renderers' parameters: mfp_mm is the mean free path 1 / sigma_t. Cycles' random walk
// (Blender 3.0 and later, anisotropy 0) sets sigma_t = 1 / (Subsurface Radius x Subsurface
// Scale), so mfp_mm = radius x scale x 1000 for a scene in metres; Arnold documents its
// subsurface_radius x subsurface_scale as the distance light travels below the surface, the
// same conversion. README.md "Materials" says it for users.
#pragma once

#include "core/math.h"
#include "datasets-synthetic/slab_albedo.h"

namespace lsf::data {

// Extinction coefficient (1/m) from a mean free path in millimetres (must be > 0).
inline Vec3f sigma_t_from_mfp_mm(const Vec3f& mfp_mm) {
    return Vec3f(1000.0f / mfp_mm[0], 1000.0f / mfp_mm[1], 1000.0f / mfp_mm[2]);
}

// A homogeneous medium, per RGB channel.
struct Medium {
    Vec3f sigma_t = Vec3f::Ones();  // extinction, 1/m, > 0
    Vec3f alpha = Vec3f::Ones();    // single-scattering albedo sigma_s / sigma_t, [0, 1]
};

// The medium of DESIGN.md section 6 from the albedo the surface shows (usually the albedo map
// at the entry point), the mean free path in millimetres and the boundary's IOR.
inline Medium medium_from_albedo(const Vec3f& albedo, const Vec3f& mfp_mm, float ior) {
    Medium m;
    m.sigma_t = sigma_t_from_mfp_mm(mfp_mm);
    for (int c = 0; c < 3; ++c) m.alpha[c] = float(single_scattering_albedo(albedo[c], ior));
    return m;
}

}  // namespace lsf::data
