#include "core/specular_map.h"

#include "core/parallel.h"
#include "core/shading/ggx.h"

#include <cmath>
#include <vector>

namespace lsf {

namespace {

// Rows of each level for a map of at least 128 rows; the width is twice. Level 0 keeps the
// detail a mirror shows; a rougher lobe needs fewer texels (level 2's lobe is ~20 degrees wide
// at 5.6-degree texels). A smaller map has no more detail to keep: every level shrinks with it,
// down to 8 rows at level 0.
constexpr int kLevelHeight[SpecularMap::kLevels] = {128, 64, 32, 16, 16, 16};
constexpr int kPyramid = 6;  // source downsamples: level 0's rows, halved 5 times (>= 1)
constexpr int kMinLevel0Height = 8;

double radical_inverse_2(uint32_t i) {
    i = (i << 16u) | (i >> 16u);
    i = ((i & 0x55555555u) << 1u) | ((i & 0xAAAAAAAAu) >> 1u);
    i = ((i & 0x33333333u) << 2u) | ((i & 0xCCCCCCCCu) >> 2u);
    i = ((i & 0x0F0F0F0Fu) << 4u) | ((i & 0xF0F0F0F0u) >> 4u);
    i = ((i & 0x00FF00FFu) << 8u) | ((i & 0xFF00FF00u) >> 8u);
    return double(i) * 2.3283064365386963e-10;
}

}  // namespace

SpecularMap SpecularMap::build(const EnvMap& env) {
    SpecularMap m;
    if (env.empty()) return m;
    // 1 for maps of 128 rows and more; 1/2, 1/4, ... for smaller ones.
    const int H0 = std::clamp(env.height(), kMinLevel0Height, kLevelHeight[0]);
    auto level_height = [&](int l) { return std::max(1, kLevelHeight[l] * H0 / kLevelHeight[0]); };
    std::vector<EnvMap> pyramid;
    for (int k = 0; k < kPyramid; ++k) {
        const int h = std::max(1, H0 >> k);
        pyramid.push_back(env.downsample(h, 2 * h));
    }
    const double omega0 = 2.0 * kPi / double(H0 * H0);  // a level-0 texel
    // What a lobe sample does not owe to the texel: its half-vector in the texel's (t, b, r)
    // frame, its pyramid level and its weight (r . w)+ = 2 (h . r)^2 - 1, once per level.
    struct LobeSample {
        double along_t, along_b, along_r, lod, weight;
    };
    std::vector<LobeSample> lobe(kSamples);
    m.levels_.push_back(pyramid[0]);
    for (int l = 1; l < kLevels; ++l) {
        const double rough = rough_of_level(l);
        const double alpha = std::max(rough * rough, shading::kMinAlpha);
        const int H = level_height(l), W = 2 * H;
        Image img = Image::rgb(W, H);
        for (int s = 0; s < kSamples; ++s) {
            const double u1 = (s + 0.5) / kSamples, u2 = radical_inverse_2(uint32_t(s));
            const double c2 = (1.0 - u1) / (1.0 + (alpha * alpha - 1.0) * u1);
            const double ch = std::sqrt(c2), sh = std::sqrt(std::max(0.0, 1.0 - c2));
            const double phi = kTwoPi * u2;
            // The sample's solid angle 1 / (N pdf), pdf = D / 4 at n = wo.
            const double pdf = shading::ggx_D(ch, alpha) / 4.0;
            lobe[size_t(s)] = {sh * std::cos(phi), sh * std::sin(phi), ch,
                               0.5 * std::log2(1.0 / (kSamples * pdf * omega0)), 2.0 * c2 - 1.0};
        }
        // The texels of a row are one direction turned about the map's pole (+y), by 2 pi / W
        // per column, and so is a frame (t = y x r / |y x r|, b = r x t) and every lobe sample
        // around them: the row's samples are looked up once, in the map frame, and column i
        // reads them at u + i / W, the same lobe turned with its texel. The pyramid shares the
        // map's rotation, so map-frame uvs are its uvs.
        parallel_for(0, H, 1, [&](int64_t j) {
            const Vec3d r =
                equirect_to_direction(0.5f / float(W), (float(j) + 0.5f) / float(H)).cast<double>();
            const Vec3d t = Vec3d(-r.z(), 0.0, r.x()).normalized();  // y x r; r is off the pole
            const Vec3d b = r.cross(t);
            // Per sample: its u, the two pyramid levels it reads (trilinear), their rows.
            struct Tap {
                float u, t;
                int k0;
                EnvMap::Row rows[2];
                double weight;
            };
            std::vector<Tap> taps;
            for (const LobeSample& ls : lobe) {
                if (!(ls.weight > 0.0)) continue;
                const Vec3d h = ls.along_t * t + ls.along_b * b + ls.along_r * r;
                const Vec3d w = 2.0 * ls.along_r * h - r;  // reflect(r, h)
                const Vec2f uv = direction_to_equirect(w.normalized().cast<float>());
                const double lod = std::clamp(ls.lod, 0.0, double(kPyramid - 1));
                const int k0 = std::min(int(lod), kPyramid - 2);
                taps.push_back(
                    {uv.x(),
                     float(lod - k0),
                     k0,
                     {pyramid[size_t(k0)].row_of(uv.y()), pyramid[size_t(k0 + 1)].row_of(uv.y())},
                     ls.weight});
            }
            for (int i = 0; i < W; ++i) {
                const float du = float(i) / float(W);
                Vec3d sum = Vec3d::Zero();
                double wsum = 0.0;
                for (const Tap& q : taps) {
                    const float u = q.u + du;
                    const Vec3f v = (1.0f - q.t) * pyramid[size_t(q.k0)].eval_row(q.rows[0], u) +
                                    q.t * pyramid[size_t(q.k0 + 1)].eval_row(q.rows[1], u);
                    sum += q.weight * v.cast<double>();
                    wsum += q.weight;
                }
                img.set_rgb(i, int(j),
                            wsum > 0 ? Vec3f((sum / wsum).cast<float>()) : Vec3f::Zero());
            }
        });
        m.levels_.emplace_back(std::move(img), env.rotation_deg());
    }
    return m;
}

}  // namespace lsf
