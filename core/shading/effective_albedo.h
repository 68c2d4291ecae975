// The diffuse albedo a subsurface body showed through its dielectric boundary when the ground
// truth inverted the albedo map for an index-matched boundary (model config version 6 only).
//
// Until the path tracer took the walk's own boundary into its albedo inversion
// (datasets-synthetic/slab_albedo.h), the map was the multiple-scattering albedo A of the
// medium behind an index-matched boundary, and the real boundary (IOR 1.4) reflected a share
// F = internal_diffuse_reflectance(eta) of the light leaving the medium back in, which the
// medium returned with albedo A again, and so on. Summing the bounces,
//
//   a(A) = A (1 - F) sum_k (F A)^k = A (1 - F) / (1 - F A),
//
// normalised so that a(1) = 1 (no absorption: everything that entered leaves, the white
// furnace) and a(0) = 0; a = A at F = 0; convex in between. Model version 6 shaded a(A) instead
// of A. Since version 7 the ground truth shows A itself (E_spec + (1 - E_spec) A on a thick
// slab), so the term is off by default and only version-6 weights files turn it on, to render
// as they were trained.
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
