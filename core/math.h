// Small math vocabulary shared by every library: Eigen fixed-size vectors, constants, and
// the equirectangular direction <-> (u, v) mapping of DESIGN.md section 3.
//
// Templated helpers work for float, double and ceres::Jet.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace lsf {

template <typename T>
using Vec2 = Eigen::Matrix<T, 2, 1>;
template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Vec4 = Eigen::Matrix<T, 4, 1>;
using Vec2f = Vec2<float>;
using Vec3f = Vec3<float>;
using Vec4f = Vec4<float>;
using Vec2d = Vec2<double>;
using Vec3d = Vec3<double>;
using Vec3i = Eigen::Vector3i;
using Mat3f = Eigen::Matrix3f;
using Mat4f = Eigen::Matrix4f;

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kInvPi = 1.0 / kPi;
inline constexpr double kTwoPi = 2.0 * kPi;
inline constexpr float kDegToRad = float(kPi / 180.0);

// Rec.709 luminance of linear RGB.
template <typename T>
inline T luminance(const Vec3<T>& c) {
    return T(0.2126) * c[0] + T(0.7152) * c[1] + T(0.0722) * c[2];
}

// Direction -> equirectangular (u, v) in [0,1)^2: u = 0.5 + atan2(d.x, -d.z)/(2 pi),
// v = acos(d.y)/pi; v = 0 is the zenith (+Y). `d` must be unit length.
inline Vec2f direction_to_equirect(const Vec3f& d) {
    float u = 0.5f + std::atan2(d.x(), -d.z()) * float(0.5 * kInvPi);
    float v = std::acos(std::clamp(d.y(), -1.0f, 1.0f)) * float(kInvPi);
    u -= std::floor(u);
    return {u, std::min(v, 1.0f)};
}

// Inverse of direction_to_equirect: (u, v) -> unit direction.
inline Vec3f equirect_to_direction(float u, float v) {
    const float phi = float(kTwoPi) * (u - 0.5f);
    const float theta = float(kPi) * v;
    const float st = std::sin(theta);
    return {st * std::sin(phi), std::cos(theta), -st * std::cos(phi)};
}

// Rotation of directions by `deg` degrees about +Y (right-handed), its cosine and sine taken
// once (a map's lookups rotate every direction by the same angle).
struct RotationY {
    float c = 1.0f, s = 0.0f;
    RotationY() = default;
    explicit RotationY(float deg) {
        const float a = deg * float(kPi / 180.0);
        c = std::cos(a);
        s = std::sin(a);
    }
    Vec3f operator()(const Vec3f& d) const {
        return {c * d.x() + s * d.z(), d.y(), -s * d.x() + c * d.z()};
    }
};
inline Vec3f rotate_y(const Vec3f& d, float deg) { return RotationY(deg)(d); }

// Orthonormal basis around unit n (Duff et al. 2017, "Building an Orthonormal Basis, Revisited").
inline void orthonormal_basis(const Vec3f& n, Vec3f& t, Vec3f& b) {
    const float sign = std::copysign(1.0f, n.z());
    const float a = -1.0f / (sign + n.z());
    const float bb = n.x() * n.y() * a;
    t = Vec3f(1.0f + sign * n.x() * n.x() * a, sign * bb, -sign * n.x());
    b = Vec3f(bb, sign + n.y() * n.y() * a, -n.y());
}

inline float safe_sqrt(float x) { return std::sqrt(std::max(x, 0.0f)); }

}  // namespace lsf
