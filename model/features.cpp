#include "model/features.h"

#include "core/json.h"

#include "core/error.h"
#include "core/fibonacci.h"
#include "core/parallel.h"
#include "core/raycast.h"
#include "core/sh.h"

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <bit>
#include <cmath>

namespace lsf {

// ---------------------------------------------------------------------------------------------
// Settings and layout

void FeatureSettings::validate(const std::string& where) const {
    require_field(thickness_max_mm > 0.0f && std::isfinite(thickness_max_mm), where,
                  "thickness_max_mm", "a positive number of millimetres", thickness_max_mm);
    require_field(curvature_scale_m > 0.0f && std::isfinite(curvature_scale_m), where,
                  "curvature_scale_m", "a positive length in metres", curvature_scale_m);
    require_field(vis_sh_order >= 0 && vis_sh_order <= 2, where, "vis_sh_order", "0, 1 or 2",
                  vis_sh_order);
}

nlohmann::json FeatureSettings::to_json() const {
    return {{"thickness_max_mm", thickness_max_mm},
            {"curvature_scale_m", curvature_scale_m},
            {"curvature", curvature},
            {"thickness", thickness},
            {"visibility", visibility},
            {"vis_sh_order", vis_sh_order},
            {"texture_filtering", texture_filtering}};
}

FeatureSettings FeatureSettings::from_json(const nlohmann::json& j, const std::string& where) {
    return from_json(j, where, FeatureSettings());
}

FeatureSettings FeatureSettings::from_json(const nlohmann::json& j, const std::string& where,
                                           const FeatureSettings& defaults) {
    JsonObject r(j, where, "a JSON object of feature settings");
    FeatureSettings s = defaults;
    r.number("thickness_max_mm", s.thickness_max_mm);
    r.number("curvature_scale_m", s.curvature_scale_m);
    r.boolean("curvature", s.curvature);
    r.boolean("thickness", s.thickness);
    r.boolean("visibility", s.visibility);
    r.integer("vis_sh_order", s.vis_sh_order);
    r.boolean("texture_filtering", s.texture_filtering);
    r.finish();
    s.validate(where);
    return s;
}

FeatureLayout FeatureLayout::make(const FeatureSettings& s) {
    FeatureLayout L;
    int i = 0;
    auto take = [&](int n) {
        const int at = i;
        i += n;
        return at;
    };
    L.n_shading = take(3);
    L.n_geometric = take(3);
    L.albedo = take(3);
    L.uv = take(2);
    L.curvature = s.curvature ? take(1) : -1;
    L.thickness = s.thickness ? take(1) : -1;
    L.ao = s.visibility ? take(1) : -1;
    L.vis_sh_count =
        s.visibility && s.vis_sh_order > 0 ? (s.vis_sh_order + 1) * (s.vis_sh_order + 1) : 0;
    L.vis_sh = L.vis_sh_count > 0 ? take(L.vis_sh_count) : -1;
    L.log_mfp = take(3);
    L.roughness = take(1);
    L.ior = take(1);
    L.subsurface = take(1);
    L.cos_o = take(1);
    L.network_count = i;
    L.wo = take(3);
    L.position = take(3);
    L.inv_half_extent = take(1);
    L.count = i;
    return L;
}

std::vector<std::string> FeatureLayout::names() const {
    std::vector<std::string> out(static_cast<size_t>(count));
    auto vec = [&](int at, const char* name, const char* comps) {
        if (at < 0) return;
        for (int k = 0; comps[k]; ++k) out[size_t(at + k)] = fmt::format("{}.{}", name, comps[k]);
    };
    auto one = [&](int at, const char* name) {
        if (at >= 0) out[size_t(at)] = name;
    };
    vec(n_shading, "n_shading", "xyz");
    vec(n_geometric, "n_geometric", "xyz");
    vec(albedo, "albedo", "rgb");
    vec(uv, "uv", "uv");
    one(curvature, "curvature");
    one(thickness, "thickness");
    one(ao, "ao");
    for (int k = 0; k < vis_sh_count; ++k) out[size_t(vis_sh + k)] = fmt::format("vis_sh.{}", k);
    vec(log_mfp, "log_mfp", "rgb");
    one(roughness, "roughness");
    one(ior, "ior");
    one(subsurface, "subsurface");
    one(cos_o, "cos_o");
    vec(wo, "wo", "xyz");
    vec(position, "position", "xyz");
    one(inv_half_extent, "inv_half_extent");
    return out;
}

// ---------------------------------------------------------------------------------------------
// Per-vertex precompute

namespace {

std::vector<float> vertex_curvature(const Mesh& mesh) {
    const size_t V = mesh.vertex_count();
    std::vector<double> sum(V, 0.0);
    std::vector<int> count(V, 0);
    if (mesh.normals.size() != V) return std::vector<float>(V, 0.0f);
    // Normal variation along each incident triangle edge: (n_v - n_u).(p_v - p_u) / |p_v - p_u|^2,
    // the normal curvature in the edge's direction (exactly 1/r on a sphere).
    for (const Vec3i& t : mesh.triangles) {
        for (int e = 0; e < 3; ++e) {
            const int a = t[e], b = t[(e + 1) % 3];
            const Vec3f dp = mesh.positions[size_t(a)] - mesh.positions[size_t(b)];
            const float len2 = dp.squaredNorm();
            if (!(len2 > 0.0f)) continue;
            const double k =
                double((mesh.normals[size_t(a)] - mesh.normals[size_t(b)]).dot(dp)) / len2;
            sum[size_t(a)] += k;
            sum[size_t(b)] += k;
            ++count[size_t(a)];
            ++count[size_t(b)];
        }
    }
    std::vector<float> H(V, 0.0f);
    for (size_t v = 0; v < V; ++v) H[v] = count[v] > 0 ? float(sum[v] / count[v]) : 0.0f;
    return H;
}

std::vector<float> vertex_thickness(const Mesh& mesh, const RayScene& scene, float max_m) {
    const size_t V = mesh.vertex_count();
    std::vector<Ray> rays(V);
    for (size_t v = 0; v < V; ++v) {
        const Vec3f n = mesh.normals[v];
        Ray r;
        r.o = offset_ray_origin(mesh.positions[v], Vec3f(-n));
        r.d = -n;
        r.tmin = 0.0f;
        r.tmax = max_m;
        rays[v] = r;
    }
    std::vector<Hit> hits(V);
    scene.intersect(rays, hits);
    std::vector<float> t(V);
    for (size_t v = 0; v < V; ++v) t[v] = hits[v].valid() ? std::min(hits[v].t, max_m) : max_m;
    return t;
}

}  // namespace

AssetFeatures prepare_asset_features(const Asset& asset, const RayScene& scene,
                                     const VisibilityCache& cache,
                                     const FeatureSettings& settings) {
    return assemble_asset_features(asset, cache, settings,
                                   compute_vertex_features(asset, scene, cache, settings));
}

VertexFeatures compute_vertex_features(const Asset& asset, const RayScene& scene,
                                       const VisibilityCache& cache,
                                       const FeatureSettings& settings) {
    const std::string where =
        asset.source.empty() ? std::string("asset features") : asset.source.string();
    settings.validate(where + ":features");
    const Mesh& mesh = asset.mesh;
    const size_t V = mesh.vertex_count();
    if (mesh.normals.size() != V)
        fail(where, "mesh has {} normals for {} vertices (run finalize_mesh first)",
             mesh.normals.size(), V);
    if (size_t(cache.vertex_count()) != V)
        fail(where, "visibility cache has {} vertices, the mesh {}", cache.vertex_count(), V);
    if (scene.vertex_count() != V)
        fail(where, "ray scene has {} vertices, the mesh {}", scene.vertex_count(), V);

    VertexFeatures vf;
    vf.curvature = vertex_curvature(mesh);
    vf.thickness = vertex_thickness(mesh, scene, settings.thickness_max_mm * 1e-3f);

    // AO and the plain SH projection of the visibility bits; each Fibonacci candidate stands
    // for an equal 4 pi / N of the sphere.
    const int N = cache.candidates();
    std::vector<std::array<float, 9>> Yw(static_cast<size_t>(N));
    const double w = 4.0 * kPi / N;
    for (int c = 0; c < N; ++c) {
        const std::array<double, 9> Y =
            sh_basis<9>(Vec3d(cache.directions()[size_t(c)].cast<double>()));
        for (int k = 0; k < 9; ++k) Yw[size_t(c)][size_t(k)] = float(w * Y[size_t(k)]);
    }
    vf.ao.assign(V, 0.0f);
    vf.vis_sh.assign(V, {});
    parallel_for(0, int64_t(V), 256, [&](int64_t v) {
        vf.ao[size_t(v)] = cache.ambient_occlusion(int(v));
        std::array<double, 9> c{};
        const std::span<const uint64_t> words = cache.vertex_words(int(v));
        for (size_t wi = 0; wi < words.size(); ++wi) {
            uint64_t bits = words[wi];
            while (bits) {
                const int cand = int(wi * 64) + std::countr_zero(bits);
                bits &= bits - 1;
                for (int k = 0; k < 9; ++k) c[size_t(k)] += Yw[size_t(cand)][size_t(k)];
            }
        }
        for (int k = 0; k < 9; ++k) vf.vis_sh[size_t(v)][size_t(k)] = float(c[size_t(k)]);
    });
    return vf;
}

AssetFeatures assemble_asset_features(const Asset& asset, const VisibilityCache& cache,
                                      const FeatureSettings& settings, VertexFeatures vertex) {
    const std::string where =
        asset.source.empty() ? std::string("asset features") : asset.source.string();
    const size_t V = asset.mesh.vertex_count();
    if (vertex.curvature.size() != V || vertex.thickness.size() != V || vertex.ao.size() != V ||
        vertex.vis_sh.size() != V || size_t(cache.vertex_count()) != V)
        fail(where, "per-vertex features for {} vertices, the mesh has {}", vertex.curvature.size(),
             V);
    AssetFeatures f;
    f.settings = settings;
    f.layout = FeatureLayout::make(settings);
    f.visibility = &cache;
    f.curvature = std::move(vertex.curvature);
    f.thickness = std::move(vertex.thickness);
    f.ao = std::move(vertex.ao);
    f.vis_sh = std::move(vertex.vis_sh);
    {
        const Mesh& m = asset.mesh;
        const bool tangents = m.tangents.size() == V;
        f.records.resize(V);
        for (size_t v = 0; v < V; ++v) {
            VertexRecord& r = f.records[v];
            r.position = m.positions[v];
            r.normal = m.normals.empty() ? Vec3f::Zero() : m.normals[v];
            r.uv = m.uvs.empty() ? Vec2f::Zero() : m.uvs[v];
            r.tangent = tangents ? m.tangents[v] : Vec4f::Zero();
            r.curvature = f.curvature[v];
            r.thickness = f.thickness[v];
            r.ao = f.ao[v];
            r.vis_sh = f.vis_sh[v];
        }
    }
    f.textures =
        group_textures(asset.albedo_map ? &*asset.albedo_map : nullptr,
                       asset.normal_map ? &*asset.normal_map : nullptr,
                       asset.metallic_roughness_map ? &*asset.metallic_roughness_map : nullptr,
                       settings.texture_filtering);

    for (int c = 0; c < 3; ++c)
        f.log_mfp[size_t(c)] = std::log(std::max(asset.material.mfp_mm[c], 1e-6f));
    f.log1p_thickness_max = std::log1p(settings.thickness_max_mm);
    const Mesh& mesh = asset.mesh;
    if (settings.texture_filtering && !mesh.uvs.empty()) {
        f.texels_per_m2.assign(mesh.triangles.size(), 0.0f);
        for (size_t i = 0; i < mesh.triangles.size(); ++i) {
            const Vec3i& t = mesh.triangles[i];
            const Vec2f d1 = mesh.uvs[size_t(t[1])] - mesh.uvs[size_t(t[0])];
            const Vec2f d2 = mesh.uvs[size_t(t[2])] - mesh.uvs[size_t(t[0])];
            const float a_uv = std::abs(d1.x() * d2.y() - d1.y() * d2.x());
            const Vec3f& p0 = mesh.positions[size_t(t[0])];
            const float a_w =
                (mesh.positions[size_t(t[1])] - p0).cross(mesh.positions[size_t(t[2])] - p0).norm();
            if (a_w > 0.0f && std::isfinite(a_uv)) f.texels_per_m2[i] = a_uv / a_w;
        }
    }
    const Eigen::AlignedBox3f box = asset.bounds();
    if (!box.isEmpty()) {
        f.center = box.center();
        const float h = 0.5f * box.sizes().maxCoeff();
        f.half_extent = h > 0.0f ? h : 1.0f;
    }
    return f;
}

// ---------------------------------------------------------------------------------------------
// Per sample

namespace {

// Bilinear tap of one level at glTF UV (v = 0 at the top row), wrapping in both axes (REPEAT,
// the glTF default): `stride` floats into out.
void bilinear_texels(const TextureGroup::Level& level, int stride, const Vec2f& uv, float* out) {
    std::fill(out, out + stride, 0.0f);
    if (level.width <= 0 || level.height <= 0) return;
    const float x = uv[0] * float(level.width) - 0.5f;
    const float y = uv[1] * float(level.height) - 0.5f;
    if (!std::isfinite(x) || !std::isfinite(y)) return;
    const float fx0 = std::floor(x), fy0 = std::floor(y);
    const float tx = x - fx0, ty = y - fy0;
    // Wrapped texel index; the neighbours of an in-range UV need no division.
    auto wrap = [](int64_t i, int n) {
        if (i >= 0 && i < n) return int(i);
        if (i == -1) return n - 1;
        if (i == n) return 0;
        return int(((i % n) + n) % n);
    };
    const int x0 = wrap(int64_t(fx0), level.width), x1 = wrap(int64_t(fx0) + 1, level.width);
    const int y0 = wrap(int64_t(fy0), level.height), y1 = wrap(int64_t(fy0) + 1, level.height);
    const auto at = [&](int xi, int yi) {
        return level.texels.data() + (size_t(yi) * size_t(level.width) + size_t(xi)) * stride;
    };
    const float *a = at(x0, y0), *b = at(x1, y0), *c = at(x0, y1), *d = at(x1, y1);
    for (int k = 0; k < stride; ++k)
        out[k] =
            (1.0f - ty) * ((1.0f - tx) * a[k] + tx * b[k]) + ty * ((1.0f - tx) * c[k] + tx * d[k]);
}

}  // namespace

std::vector<TextureGroup> group_textures(const Image* albedo, const Image* normal,
                                         const Image* roughness, bool mips) {
    std::vector<TextureGroup> groups;
    struct Map {
        const Image* image;
        int TextureGroup::*offset;
        int floats;
    };
    const Map maps[] = {{albedo, &TextureGroup::albedo, 3},
                        {normal, &TextureGroup::normal, 3},
                        {roughness, &TextureGroup::roughness, 1}};
    std::vector<std::vector<const Map*>> members;
    for (const Map& m : maps) {
        if (!m.image) continue;
        size_t g = 0;
        while (g < groups.size() && (groups[g].levels[0].width != m.image->width ||
                                     groups[g].levels[0].height != m.image->height))
            ++g;
        if (g == groups.size()) {
            groups.emplace_back().levels.push_back({m.image->width, m.image->height, {}});
            members.emplace_back();
        }
        groups[g].*m.offset = groups[g].stride;
        groups[g].stride += m.floats;
        members[g].push_back(&m);
    }
    for (size_t g = 0; g < groups.size(); ++g) {
        TextureGroup& G = groups[g];
        G.stride = (G.stride + 3) / 4 * 4;
        // Each map's levels: itself, then its mips; maps of one size have the same count.
        // The maps' mips side by side, and each level's rows in parallel: every texel is
        // computed as in one pass, so the group is the same for any thread count.
        std::vector<std::vector<Image>> map_mips(members[g].size());
        parallel_for(0, int64_t(members[g].size()), 1, [&](int64_t k) {
            if (mips) map_mips[size_t(k)] = build_mips(*members[g][size_t(k)]->image);
        });
        for (const Image& mip : map_mips[0]) G.levels.push_back({mip.width, mip.height, {}});
        for (size_t l = 0; l < G.levels.size(); ++l) {
            TextureGroup::Level& L = G.levels[l];
            const size_t row_floats = size_t(L.width) * size_t(G.stride);
            L.texels.resize(size_t(L.height) * row_floats);  // unwritten: the rows below
            parallel_for(0, L.height, 16, [&](int64_t y) {
                std::fill_n(L.texels.data() + size_t(y) * row_floats, row_floats, 0.0f);
                for (size_t k = 0; k < members[g].size(); ++k) {
                    const Map& m = *members[g][k];
                    const Image& img = l == 0 ? *m.image : map_mips[k][l - 1];
                    const int at = G.*m.offset;
                    for (int x = 0; x < L.width; ++x) {
                        const Vec3f v = img.rgb_at(x, int(y));
                        float* t = L.texels.data() +
                                   (size_t(y) * size_t(L.width) + size_t(x)) * size_t(G.stride) +
                                   at;
                        // The roughness map's factor is its green channel (glTF).
                        if (m.floats == 1) {
                            t[0] = v[1];
                        } else {
                            for (int c = 0; c < 3; ++c) t[c] = v[c];
                        }
                    }
                }
            });
        }
    }
    return groups;
}

std::vector<Image> build_mips(const Image& image) {
    std::vector<Image> mips;
    const Image* prev = &image;
    while (prev->width > 1 || prev->height > 1) {
        const int W = std::max(1, prev->width / 2), H = std::max(1, prev->height / 2);
        Image next = Image::rgb(W, H);
        parallel_for(0, H, 16, [&](int64_t yy) {
            const int y = int(yy);
            for (int x = 0; x < W; ++x) {
                // Source texels [x0, x1) x [y0, y1): 2 x 2, or 3 wide at an odd side's end.
                const int x0 = std::min(2 * x, prev->width - 1);
                const int x1 = x == W - 1 ? prev->width : std::min(2 * x + 2, prev->width);
                const int y0 = std::min(2 * y, prev->height - 1);
                const int y1 = y == H - 1 ? prev->height : std::min(2 * y + 2, prev->height);
                Vec3f acc = Vec3f::Zero();
                for (int v = y0; v < y1; ++v)
                    for (int u = x0; u < x1; ++u) acc += prev->rgb_at(u, v);
                next.set_rgb(x, y, acc / float((x1 - x0) * (y1 - y0)));
            }
        });
        mips.push_back(std::move(next));
        prev = &mips.back();
    }
    return mips;
}

void sample_texture_group(const TextureGroup& group, const Vec2f& uv, float lod, float* out) {
    const int top = int(group.levels.size()) - 1;
    if (!(lod > 0.0f) || top == 0) return bilinear_texels(group.levels[0], group.stride, uv, out);
    if (lod >= float(top)) return bilinear_texels(group.levels.back(), group.stride, uv, out);
    const int l0 = int(std::floor(lod));
    const float t = lod - float(l0);
    float a[kMaxTexelFloats], b[kMaxTexelFloats];
    bilinear_texels(group.levels[size_t(l0)], group.stride, uv, a);
    bilinear_texels(group.levels[size_t(l0 + 1)], group.stride, uv, b);
    for (int k = 0; k < group.stride; ++k) out[k] = (1.0f - t) * a[k] + t * b[k];
}

void sample_features(const AssetFeatures& af, const Asset& asset, int tri, const Vec3f& bary,
                     const Vec3f& wo, float* out, float footprint_m) {
    const Mesh& mesh = asset.mesh;
    const Material& mat = asset.material;
    const FeatureLayout& L = af.layout;
    LSF_CHECK(tri >= 0 && size_t(tri) < mesh.triangles.size());
    LSF_CHECK_EQ(af.records.size(), mesh.vertex_count());
    const Vec3i& t = mesh.triangles[size_t(tri)];
    const VertexRecord& r0 = af.records[size_t(t[0])];
    const VertexRecord& r1 = af.records[size_t(t[1])];
    const VertexRecord& r2 = af.records[size_t(t[2])];
    auto interp1 = [&](float VertexRecord::*a) {
        return bary[0] * r0.*a + bary[1] * r1.*a + bary[2] * r2.*a;
    };
    const Vec3f& p0 = r0.position;
    const Vec3f& p1 = r1.position;
    const Vec3f& p2 = r2.position;
    const Vec3f p = bary[0] * p0 + bary[1] * p1 + bary[2] * p2;

    // Geometric normal, oriented like the vertex normals (they define the outside).
    Vec3f ng = (p1 - p0).cross(p2 - p0);
    ng = ng.squaredNorm() > 0.0f ? Vec3f(ng.normalized()) : Vec3f(0.0f, 1.0f, 0.0f);
    Vec3f n = mesh.normals.empty()
                  ? ng
                  : Vec3f(bary[0] * r0.normal + bary[1] * r1.normal + bary[2] * r2.normal);
    n = n.squaredNorm() > 0.0f ? Vec3f(n.normalized()) : ng;
    if (ng.dot(n) < 0.0f) ng = -ng;

    const Vec2f uv = mesh.uvs.empty() ? Vec2f::Zero()
                                      : Vec2f(bary[0] * r0.uv + bary[1] * r1.uv + bary[2] * r2.uv);

    // Mip level of a texture of w x h texels: log2 of the footprint in texels. The footprint on
    // the surface is footprint_m / cos along the view and footprint_m across it: the isotropic
    // mean is footprint_m / sqrt(cos). Texels per metre from the triangle's UV and world areas.
    // (texels / m)^2 per texel of a 1 x 1 texture
    const float texels_per_m2 =
        footprint_m > 0.0f && !af.texels_per_m2.empty() ? af.texels_per_m2[size_t(tri)] : 0.0f;
    const float cos_v = std::max(std::abs(ng.dot(wo)), 0.1f);
    const float fp = footprint_m / std::sqrt(cos_v);
    auto lod_of = [&](const TextureGroup::Level& level) {
        if (!(texels_per_m2 > 0.0f)) return 0.0f;
        const float texels =
            fp * std::sqrt(texels_per_m2 * float(level.width) * float(level.height));
        return texels > 1.0f ? std::log2(texels) : 0.0f;
    };
    // Every map's texels at this sample, one group (one size) at a time.
    Vec3f albedo_texel = Vec3f::Ones(), normal_texel = Vec3f(0.5f, 0.5f, 1.0f);
    float roughness_texel = 1.0f;
    for (const TextureGroup& g : af.textures) {
        float texel[kMaxTexelFloats];
        sample_texture_group(g, uv, lod_of(g.levels[0]), texel);
        if (g.albedo >= 0)
            albedo_texel = Vec3f(texel[g.albedo], texel[g.albedo + 1], texel[g.albedo + 2]);
        if (g.normal >= 0)
            normal_texel = Vec3f(texel[g.normal], texel[g.normal + 1], texel[g.normal + 2]);
        if (g.roughness >= 0) roughness_texel = texel[g.roughness];
    }

    // Shading normal: tangent-space normal map in the mesh's (t, b = w n x t, n) frame.
    Vec3f ns = n;
    if (asset.normal_map && mesh.tangents.size() == mesh.vertex_count()) {
        const Vec4f& t0 = r0.tangent;
        Vec3f tan = bary[0] * t0.head<3>() + bary[1] * r1.tangent.head<3>() +
                    bary[2] * r2.tangent.head<3>();
        tan -= n * n.dot(tan);  // Gram-Schmidt against the interpolated normal
        if (tan.squaredNorm() > 1e-12f) {
            tan.normalize();
            const Vec3f bit = (t0[3] < 0.0f ? -1.0f : 1.0f) * n.cross(tan);
            Vec3f m = 2.0f * normal_texel - Vec3f::Ones();
            if (mat.normal_map_directx) m[1] = -m[1];
            const Vec3f bent = m[0] * tan + m[1] * bit + m[2] * n;
            if (bent.squaredNorm() > 1e-12f && bent.dot(n) > 0.0f) ns = bent.normalized();
        }
    }
    // Keep n_s . wo >= kMinShadingCos so a normal-mapped silhouette is not shaded black.
    if (const float c = ns.dot(wo); c < kMinShadingCos) {
        ns = (ns + (kMinShadingCos - c) * wo).normalized();
        if (ns.dot(wo) < 0.5f * kMinShadingCos) ns = wo;  // ns ~ -wo: nothing sensible left
    }

    Vec3f albedo = mat.albedo;
    if (asset.albedo_map) albedo = albedo.cwiseProduct(albedo_texel);
    float roughness = mat.roughness;
    if (asset.metallic_roughness_map) roughness *= roughness_texel;

    auto put3 = [&](int at, const Vec3f& v) {
        out[at] = v[0];
        out[at + 1] = v[1];
        out[at + 2] = v[2];
    };
    put3(L.n_shading, ns);
    put3(L.n_geometric, ng);
    put3(L.albedo, albedo);
    out[L.uv] = uv[0];
    out[L.uv + 1] = uv[1];
    if (L.curvature >= 0)
        out[L.curvature] =
            std::asinh(interp1(&VertexRecord::curvature) * af.settings.curvature_scale_m);
    if (L.thickness >= 0) {
        const float t_mm = interp1(&VertexRecord::thickness) * 1e3f;
        out[L.thickness] = std::log1p(t_mm) / af.log1p_thickness_max;
    }
    if (L.ao >= 0) out[L.ao] = interp1(&VertexRecord::ao);
    for (int k = 0; k < L.vis_sh_count; ++k)
        out[L.vis_sh + k] = bary[0] * r0.vis_sh[size_t(k)] + bary[1] * r1.vis_sh[size_t(k)] +
                            bary[2] * r2.vis_sh[size_t(k)];
    for (int c = 0; c < 3; ++c) out[L.log_mfp + c] = af.log_mfp[size_t(c)];
    out[L.roughness] = roughness;
    out[L.ior] = mat.shading_ior();
    out[L.subsurface] = mat.has_subsurface() ? 1.0f : 0.0f;
    out[L.cos_o] = ns.dot(wo);
    put3(L.wo, wo);
    put3(L.position, af.normalize_position(p));
    out[L.inv_half_extent] = 1.0f / af.half_extent;
}

void sample_light_visibility(const VisibilityCache& cache, const Vec3i& tri, const Vec3f& bary,
                             std::span<const int> candidate_index, float* out) {
    for (size_t k = 0; k < candidate_index.size(); ++k)
        out[k] = cache.interpolated(tri, bary, candidate_index[k]);
}

}  // namespace lsf
