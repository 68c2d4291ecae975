// Fresnel reflectance of a smooth dielectric interface, and the reflect / refract helpers the
// microfacet code needs.
//
// Conventions: cosines are taken against the side of the interface the light arrives from
// being the "outside" when cos_theta_i > 0; eta = n_inside / n_outside (1.4 for skin in air).
// A negative cos_theta_i means the light arrives from inside, and eta is inverted.
// All functions are templated on T (float, double, ceres::Jet); see core/shading/scalar.h.
//
// References
//  [1] M. Born, E. Wolf, "Principles of Optics", section 1.5 (Fresnel equations).
//  [2] C. Schlick, "An Inexpensive BRDF Model for Physically-based Rendering", CGF 13(3), 1994.
#pragma once

#include "core/shading/scalar.h"

namespace lsf::shading {

// Normal-incidence reflectance of a dielectric: F0 = ((eta - 1) / (eta + 1))^2.
// Known value: eta = 1.4 -> F0 = (0.4 / 2.4)^2 = 0.027777...  (DESIGN.md: "F0 ~ 0.028").
template <typename T>
inline T f0_from_ior(const T& eta) {
    return sqr((eta - T(1)) / (eta + T(1)));
}

// Schlick's approximation [2]: F = F0 + (1 - F0) (1 - cos)^5, cos clamped to [0, 1].
// Known values: F(1) = F0, F(0) = 1.
template <typename T>
inline T fresnel_schlick(const T& cos_theta, const T& F0) {
    const T m = T(1) - clamp_to(cos_theta, T(0), T(1));
    const T m2 = m * m;
    return F0 + (T(1) - F0) * (m2 * m2 * m);
}

// Exact unpolarised Fresnel reflectance of a smooth dielectric [1]:
//   sin_t = sin_i / eta (Snell), rs = (cos_i - eta cos_t) / (cos_i + eta cos_t),
//   rp = (eta cos_i - cos_t) / (eta cos_i + cos_t), F = (rs^2 + rp^2) / 2.
// cos_theta_i < 0 means incidence from inside: eta -> 1 / eta. Returns 1 under total internal
// reflection (sin_t >= 1). Known values: F(1, eta) = f0_from_ior(eta); F(0, eta) = 1;
// at Brewster's angle (tan theta_i = eta) rp = 0.
template <typename T>
inline T fresnel_dielectric(const T& cos_theta_i, const T& eta) {
    T cos_i = clamp_to(cos_theta_i, T(-1), T(1));
    T e = eta;
    if (cos_i < T(0)) {
        e = T(1) / e;
        cos_i = -cos_i;
    }
    const T sin2_t = (T(1) - cos_i * cos_i) / (e * e);
    if (!(sin2_t < T(1))) return T(1);  // total internal reflection
    using std::sqrt;
    const T cos_t = sqrt(T(1) - sin2_t);
    const T rs = (cos_i - e * cos_t) / (cos_i + e * cos_t);
    const T rp = (e * cos_i - cos_t) / (e * cos_i + cos_t);
    return T(0.5) * (rs * rs + rp * rp);
}

// Mirror of w about unit m: 2 (w.m) m - w (both pointing away from the surface).
template <typename T>
inline Vec3<T> reflect(const Vec3<T>& w, const Vec3<T>& m) {
    const T k = T(2) * dot(w, m);
    return Vec3<T>(k * m[0] - w[0], k * m[1] - w[1], k * m[2] - w[2]);
}

// Refraction of wi (pointing away from the surface, on the side m points to when wi.m > 0)
// through an interface with normal m and relative IOR eta (as in fresnel_dielectric).
// Writes the transmitted direction (unit, on the other side) and returns false under total
// internal reflection.
template <typename T>
inline bool refract(const Vec3<T>& wi, const Vec3<T>& m, const T& eta, Vec3<T>* wt) {
    T cos_i = dot(wi, m);
    T e = eta;
    Vec3<T> mm = m;
    if (cos_i < T(0)) {
        e = T(1) / e;
        cos_i = -cos_i;
        mm = -m;
    }
    const T sin2_t = (T(1) - cos_i * cos_i) / (e * e);
    if (!(sin2_t < T(1))) return false;
    using std::sqrt;
    const T cos_t = sqrt(T(1) - sin2_t);
    const T inv_e = T(1) / e;
    for (int k = 0; k < 3; ++k) (*wt)[k] = -wi[k] * inv_e + (cos_i * inv_e - cos_t) * mm[k];
    return true;
}

// Hemispherical reflectance of a smooth dielectric for diffuse (cosine-distributed) light arriving
// from inside, eta = n_inside / n_outside >= 1: F_dr = integral of F(cos, 1 / eta) 2 cos dcos.
// Egan and Hilgeman's fit [3], as Jensen et al. use it for the diffusion dipole's boundary [4]:
//   F_dr(eta) = -1.440 / eta^2 + 0.710 / eta + 0.668 + 0.0636 eta, clamped to [0, 1].
// Within 0.002 of the quadrature of fresnel_dielectric for eta in [1, 2] (0.016 at eta = 3;
// tested); 0.0016 at eta = 1 where the exact value is 0. Known value: F_dr(1.4) = 0.5295 (total
// internal reflection beyond 45.6 degrees returns about half the light).
//  [3] W. G. Egan, T. W. Hilgeman, "Optical Properties of Inhomogeneous Materials", 1979.
//  [4] H. W. Jensen, S. R. Marschner, M. Levoy, P. Hanrahan, "A Practical Model for Subsurface
//      Light Transport", SIGGRAPH 2001, section 2.
template <typename T>
inline T internal_diffuse_reflectance(const T& eta) {
    const T e = eta < T(1) ? T(1) : eta;
    return clamp_to(T(-1.440) / (e * e) + T(0.710) / e + T(0.668) + T(0.0636) * e, T(0), T(1));
}

}  // namespace lsf::shading
