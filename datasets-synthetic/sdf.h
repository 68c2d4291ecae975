// Signed distance primitives and smooth blending operators for the procedural shapes.
//
// Convention: negative inside, positive outside, meters. The ellipsoid and the blends are
// bounds rather than exact distances (|grad| may deviate from 1 by tens of percent away from
// the surface); the zero set is exact, which is all the mesher needs.
//
// References:
//   [1] I. Quilez, "distance functions" and "smooth minimum" (iquilezles.org articles):
//       polynomial smooth min, ellipsoid bound k0 (k0 - 1) / k1.
#pragma once

#include "core/math.h"

#include <algorithm>
#include <cmath>

namespace lsf::data::sdf {

// sqrt(a^2 + b^2) without std::hypot's overflow care (our values are meters).
inline float length2(float a, float b) { return std::sqrt(a * a + b * b); }

inline float sphere(const Vec3f& p, const Vec3f& centre, float radius) {
    return (p - centre).norm() - radius;
}

// Axis-aligned ellipsoid bound [1]: exact on the surface, close nearby.
inline float ellipsoid(const Vec3f& p, const Vec3f& centre, const Vec3f& radii) {
    const Vec3f q = p - centre;
    const float k0 = q.cwiseQuotient(radii).norm();
    const float k1 = q.cwiseQuotient(radii.cwiseProduct(radii)).norm();
    return k1 > 0.0f ? k0 * (k0 - 1.0f) / k1 : -radii.minCoeff();
}

// Ellipsoid with axes along the columns of `frame` (orthonormal), radii along each column.
inline float oriented_ellipsoid(const Vec3f& p, const Vec3f& centre, const Mat3f& frame,
                                const Vec3f& radii) {
    return ellipsoid(frame.transpose() * (p - centre), Vec3f::Zero(), radii);
}

// Capsule whose radius varies linearly from ra at a to rb at b (a bound; exact when ra == rb).
inline float tapered_capsule(const Vec3f& p, const Vec3f& a, const Vec3f& b, float ra, float rb) {
    const Vec3f ba = b - a, pa = p - a;
    const float t = std::clamp(pa.dot(ba) / ba.squaredNorm(), 0.0f, 1.0f);
    return (pa - ba * t).norm() - (ra + (rb - ra) * t);
}

// Rectangle {o + u e1 + v e2 : u, v in [0, 1]} (e1 orthogonal to e2) thickened by r: a
// rounded slab. Exact.
inline float rounded_rectangle(const Vec3f& p, const Vec3f& o, const Vec3f& e1, const Vec3f& e2,
                               float r) {
    const Vec3f d = p - o;
    const float u = std::clamp(d.dot(e1) / e1.squaredNorm(), 0.0f, 1.0f);
    const float v = std::clamp(d.dot(e2) / e2.squaredNorm(), 0.0f, 1.0f);
    return (d - u * e1 - v * e2).norm() - r;
}

// Torus in its local frame: axis +Y, major radius R, minor radius r.
inline float torus(const Vec3f& q, float R, float r) {
    const float ring = std::sqrt(q.x() * q.x() + q.z() * q.z()) - R;
    return std::sqrt(ring * ring + q.y() * q.y()) - r;
}

// Vertical cylinder of radius r between y0 < y1, edges rounded by `round` (<= r, <= half height).
inline float rounded_cylinder(const Vec3f& p, const Vec3f& axis_point, float r, float y0, float y1,
                              float round) {
    const float dx = length2(p.x() - axis_point.x(), p.z() - axis_point.z()) - (r - round);
    const float half = 0.5f * (y1 - y0);
    const float dy = std::abs(p.y() - 0.5f * (y0 + y1)) - (half - round);
    const float outside = length2(std::max(dx, 0.0f), std::max(dy, 0.0f));
    return outside + std::min(std::max(dx, dy), 0.0f) - round;
}

// Polynomial smooth minimum [1]: equals min(a, b) when |a - b| >= k; blends with radius ~k.
inline float smin(float a, float b, float k) {
    if (k <= 0.0f) return std::min(a, b);
    const float h = std::max(k - std::abs(a - b), 0.0f) / k;
    return std::min(a, b) - h * h * k * 0.25f;
}

inline float smax(float a, float b, float k) { return -smin(-a, -b, k); }

// Smooth subtraction of b from a.
inline float ssub(float a, float b, float k) { return smax(a, -b, k); }

inline float smoothstep(float e0, float e1, float x) {
    const float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
    return t * t * (3.0f - 2.0f * t);
}

// Rotation about +Y by `radians` (right-handed), as a matrix whose columns are the rotated axes.
inline Mat3f rotation_y(float radians) {
    return Eigen::AngleAxisf(radians, Vec3f::UnitY()).toRotationMatrix();
}

}  // namespace lsf::data::sdf
