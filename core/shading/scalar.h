// Scalar helpers shared by the shading kernels (core/shading/*.h).
//
// Every kernel is a template on the scalar T: float, double or ceres::Jet<double, N>. They call
// sqrt / exp / log / ... unqualified after `using std::xxx;`, so argument-dependent lookup finds
// the Jet overloads in namespace ceres while float and double get the std overloads. No header
// here includes Ceres. Comparisons (`x > T(0)`) work for Jets (they compare the value part), so
// branches are written as `select` / ternaries instead of std::max, which has no Jet overload.
// At a branch point the derivative is that of the branch taken (one-sided), as for ReLU.
#pragma once

#include "core/math.h"

#include <type_traits>

namespace lsf::shading {

// The value part of a scalar (float, double, or a ceres::Jet's .a), for indexing tables.
template <typename T>
inline double scalar_value(const T& x) {
    if constexpr (std::is_arithmetic_v<T>)
        return double(x);
    else
        return x.a;
}

template <typename T>
inline T select(bool condition, const T& a, const T& b) {
    return condition ? a : b;
}

// max(x, 0); the derivative is 0 on the clamped side.
template <typename T>
inline T max0(const T& x) {
    return x > T(0) ? x : T(0);
}

template <typename T>
inline T min_of(const T& a, const T& b) {
    return a < b ? a : b;
}
template <typename T>
inline T max_of(const T& a, const T& b) {
    return a > b ? a : b;
}

template <typename T>
inline T clamp_to(const T& x, const T& lo, const T& hi) {
    return x < lo ? lo : (x > hi ? hi : x);
}

template <typename T>
inline T sqr(const T& x) {
    return x * x;
}

// sqrt(max(x, 0)): guards rounding below zero (1 - cos^2 for a unit cosine, ...). At x <= 0
// the value is 0 with derivative 0 (sqrt has an infinite slope at 0, which would poison Jets).
template <typename T>
inline T safe_sqrt(const T& x) {
    using std::sqrt;
    return x > T(0) ? sqrt(x) : T(0);
}

template <typename T>
inline T dot(const Vec3<T>& a, const Vec3<T>& b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// v / |v|; v must not be zero.
template <typename T>
inline Vec3<T> normalize(const Vec3<T>& v) {
    using std::sqrt;
    const T inv_len = T(1) / sqrt(dot(v, v));
    return Vec3<T>(v[0] * inv_len, v[1] * inv_len, v[2] * inv_len);
}

template <typename T>
inline Vec3<T> cross(const Vec3<T>& a, const Vec3<T>& b) {
    return Vec3<T>(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]);
}

// Right-handed orthonormal frame (t, b, n) around unit n, branch on the sign of n.z only
// (Duff et al. 2017, "Building an Orthonormal Basis, Revisited"; same frame as
// lsf::orthonormal_basis for float).
template <typename T>
struct Frame {
    Vec3<T> t, b, n;
    Vec3<T> to_local(const Vec3<T>& v) const { return {dot(v, t), dot(v, b), dot(v, n)}; }
    Vec3<T> to_world(const Vec3<T>& v) const {
        return Vec3<T>(t[0] * v[0] + b[0] * v[1] + n[0] * v[2],
                       t[1] * v[0] + b[1] * v[1] + n[1] * v[2],
                       t[2] * v[0] + b[2] * v[1] + n[2] * v[2]);
    }
};

template <typename T>
inline Frame<T> frame_from_normal(const Vec3<T>& n) {
    const T sign = n[2] < T(0) ? T(-1) : T(1);
    const T a = T(-1) / (sign + n[2]);
    const T bb = n[0] * n[1] * a;
    Frame<T> f;
    f.t = Vec3<T>(T(1) + sign * n[0] * n[0] * a, sign * bb, -sign * n[0]);
    f.b = Vec3<T>(bb, sign + n[1] * n[1] * a, -n[1]);
    f.n = n;
    return f;
}

}  // namespace lsf::shading
