// Directional albedo tables of the rough dielectric; see dielectric_albedo.h.
#include "datasets-synthetic/dielectric_albedo.h"

#include "core/shading/fresnel.h"
#include "core/shading/ggx.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

namespace lsf::data {

DielectricLobes dielectric_directional_lobes(float cos_o, float alpha, float eta, int n) {
    using namespace shading;
    DielectricLobes lobes;
    const float co = std::clamp(cos_o, 1e-4f, 1.0f);
    const Vec3f wo(std::sqrt(std::max(0.0f, 1.0f - co * co)), 0.0f, co);
    const float G1o = ggx_G1(co, alpha);
    if (!(G1o > 0.0f)) return lobes;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const float u1 = (i + 0.5f) / n, u2 = (j + 0.5f) / n;
            const Vec3f m = ggx_sample_visible_normal<float>(wo, alpha, u1, u2);
            const float om = wo.dot(m);
            if (!(om > 0.0f)) continue;
            const float F = fresnel_dielectric(om, eta);
            // Both lobes in expectation instead of choosing one with probability F.
            const Vec3f wr = reflect<float>(wo, m);
            if (wr[2] > 0.0f) lobes.reflection += F * ggx_G2(wr[2], co, alpha) / G1o;
            Vec3f wt;
            if (F < 1.0f && refract<float>(wo, m, eta, &wt) && wt[2] < 0.0f && wt.dot(m) < 0.0f)
                lobes.transmission += (1.0f - F) * ggx_G2(-wt[2], co, alpha) / G1o;
        }
    lobes.reflection /= double(n) * n;
    lobes.transmission /= double(n) * n;
    return lobes;
}

double dielectric_directional_albedo(float cos_o, float alpha, float eta, int n) {
    return dielectric_directional_lobes(cos_o, alpha, eta, n).total();
}

namespace {
float cos_node(int i) { return (i + 0.5f) / DielectricAlbedoTable::kCosSteps; }
float roughness_node(int j) { return float(j) / (DielectricAlbedoTable::kRoughnessSteps - 1); }
}  // namespace

DielectricAlbedoTable::DielectricAlbedoTable(float ior) : ior_(ior) {
    for (int side = 0; side < 2; ++side) {
        const float eta = side == 0 ? ior : 1.0f / ior;
        table_[side].resize(size_t(kCosSteps) * kRoughnessSteps);
        for (int j = 0; j < kRoughnessSteps; ++j) {
            const float alpha = shading::roughness_to_alpha(roughness_node(j));
            for (int i = 0; i < kCosSteps; ++i)
                table_[side][size_t(j) * kCosSteps + i] = float(
                    std::clamp(dielectric_directional_albedo(cos_node(i), alpha, eta, kQuadrature),
                               1e-3, 1.0));
        }
    }
}

float DielectricAlbedoTable::albedo(float cos_o, float alpha, bool inside) const {
    const std::vector<float>& t = table_[inside ? 1 : 0];
    const float x = std::clamp(cos_o * kCosSteps - 0.5f, 0.0f, float(kCosSteps - 1));
    const float y = std::clamp(std::sqrt(std::max(alpha, 0.0f)) * (kRoughnessSteps - 1), 0.0f,
                               float(kRoughnessSteps - 1));
    const int x0 = std::min(int(x), kCosSteps - 2), y0 = std::min(int(y), kRoughnessSteps - 2);
    const float fx = x - x0, fy = y - y0;
    auto at = [&](int i, int j) { return t[size_t(j) * kCosSteps + i]; };
    return (1 - fx) * (1 - fy) * at(x0, y0) + fx * (1 - fy) * at(x0 + 1, y0) +
           (1 - fx) * fy * at(x0, y0 + 1) + fx * fy * at(x0 + 1, y0 + 1);
}

std::shared_ptr<const DielectricAlbedoTable> DielectricAlbedoTable::get(float ior) {
    static std::mutex mutex;
    static std::map<float, std::shared_ptr<const DielectricAlbedoTable>> cache;
    std::lock_guard<std::mutex> lock(mutex);
    auto& entry = cache[ior];
    if (!entry) entry = std::make_shared<const DielectricAlbedoTable>(ior);
    return entry;
}

}  // namespace lsf::data
