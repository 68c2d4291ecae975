// The diffuse albedo a subsurface body shows through its dielectric boundary.
//
// The albedo map of a skin / jade asset is the multiple-scattering albedo A of the medium
// (DESIGN.md section 6: the path tracer inverts it with van de Hulst's relation), which is what
// the body reflects when its boundary is index-matched. A real boundary (IOR 1.4) reflects the
// light leaving the medium back in: a share F = internal_diffuse_reflectance(eta) of it (about
// half for skin, mostly total internal reflection), which the medium returns with albedo A
// again, and so on. Summing the bounces,
//
//   a(A) = A (1 - F) sum_k (F A)^k = A (1 - F) / (1 - F A),
//
// normalised so that a(1) = 1 (no absorption: everything that entered leaves, the white
// furnace) and a(0) = 0; a = A at F = 0. The curve is convex: a dark albedo loses more light
// to the extra trips through the medium than a light one, so reflectance is not proportional to
// the map. A gain per channel cannot make that up for skin tones outside the training data (a
// model trained with A ~ 0.55 rendered a 0.65 green 6% too dark); this curve does.
//
// Measured on the reference path tracer (tests/datasets/path_tracer_test.cpp,
// Subsurface.SlabAlbedoFollowsTheBoundaryBounceLaw): the slab's diffuse reflectance over a(A)
// stays within 15% across A = 0.2 .. 0.8 (the map albedo alone: 1.5-1.9x apart); the learned
// diffuse gain carries the rest.
//
// Templated on T (float, double, ceres::Jet) like the kernels; no gradient flows through it (the
// albedo is a constant input of the shading op).
#pragma once

#include "core/shading/fresnel.h"

namespace lsf::shading {

// a(A) for one channel; F in [0, 1), A in [0, 1].
template <typename T>
inline T effective_albedo(const T& A, const T& F) {
    return A * (T(1) - F) / (T(1) - F * A);
}

// a(A) per channel with F from the boundary's IOR (eta = n_inside / n_outside).
template <typename T>
inline Vec3<T> effective_albedo(const Vec3<T>& A, const T& eta) {
    const T F = internal_diffuse_reflectance(eta);
    return Vec3<T>(effective_albedo(A[0], F), effective_albedo(A[1], F), effective_albedo(A[2], F));
}

}  // namespace lsf::shading
