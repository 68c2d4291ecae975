// The environment prefiltered by the GGX lobe: what a glossy or mirror-like surface reflects
// toward the viewer, looked up at the mirror direction (the radiance half of the split-sum
// approximation of image-based lighting; the other half is the lobe's directional albedo,
// core/shading/ggx_lobe.h).
//
// Level l holds, for every direction r, the lobe-weighted mean of the environment around r at
// perceptual roughness rough_l = l / (kLevels - 1), alpha_l = max(rough_l^2, kMinAlpha):
//   P_l(r) = integral L(w) K_l(r, w) dw / integral K_l(r, w) dw,
// with K_l the GGX reflection lobe of a surface seen along its normal (n = wo = r), weighted by
// (r . w)+, as Karis ("Real Shading in Unreal Engine 4", SIGGRAPH 2013) prefilters. Level 0 is
// the map itself (downsampled); the others are integrated by filtered importance sampling
// (Krivanek and Colbert, "Real-time Shading with Filtered Importance Sampling", EGSR 2008):
// kSamples GGX half-vectors per texel, each reading an area-correct downsample of the map whose
// texel matches the sample's share of the lobe, so that the estimate is smooth (256: 64 were
// 14% low in the tails of a bright source). The texels of a row share one sample pattern turned
// about the pole with them (a frame t = y x r per row), so a row's samples are mapped to the
// map's coordinates once and each column reads them shifted in u.
// Known values: a constant map gives L at every level and direction; every level keeps the
// map's energy to the estimator's accuracy (tests/core/specular_map_test.cpp).
//
// Between levels the lookup is linear in rough (templated on T so that the roughness correction
// gets its gradient); within a level it is EnvMap::eval's bilinear lookup.
#pragma once

#include "core/envmap.h"
#include "core/shading/scalar.h"

#include <vector>

namespace lsf {

class SpecularMap {
public:
    static constexpr int kLevels = 6;
    static constexpr int kSamples = 256;

    SpecularMap() = default;  // empty: eval returns 0
    // Prefilters `env` (rotation and scale applied). An empty map gives an empty SpecularMap.
    static SpecularMap build(const EnvMap& env);

    bool empty() const { return levels_.empty(); }
    const EnvMap& level(int l) const { return levels_[size_t(l)]; }
    static double rough_of_level(int l) { return double(l) / double(kLevels - 1); }

    // P(r) at perceptual roughness `rough` (clamped to [0, 1]); r unit, world frame. When
    // `d_rough` is given it receives dP / d rough (0 outside [0, 1]).
    template <typename T>
    Vec3<T> eval(const Vec3f& r, const T& rough, Vec3<T>* d_rough = nullptr) const {
        if (empty()) return Vec3<T>(T(0), T(0), T(0));
        const double rv = shading::scalar_value(rough);
        const double x = std::clamp(rv, 0.0, 1.0) * double(kLevels - 1);
        const int l0 = std::min(int(x), kLevels - 2);
        const bool inside = rv >= 0.0 && rv <= 1.0;
        const T t = inside ? rough * T(double(kLevels - 1)) - T(double(l0)) : T(x - double(l0));
        // The levels share the map's rotation: one direction, one uv for both reads.
        const Vec2f uv = levels_[size_t(l0)].map_uv(r);
        const Vec3f a = levels_[size_t(l0)].eval_uv(uv), b = levels_[size_t(l0 + 1)].eval_uv(uv);
        Vec3<T> out;
        for (int c = 0; c < 3; ++c) out[c] = T(a[c]) + t * T(b[c] - a[c]);
        if (d_rough) {
            const double k = inside ? double(kLevels - 1) : 0.0;
            for (int c = 0; c < 3; ++c) (*d_rough)[c] = T(double(b[c] - a[c]) * k);
        }
        return out;
    }

private:
    std::vector<EnvMap> levels_;
};

}  // namespace lsf
