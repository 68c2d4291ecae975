// Primary visibility: the centre G-buffer, edge pixels and the antialiased sub-pixel samples.
#include "core/gbuffer.h"

#include "core/procedural_mesh.h"
#include "core/raycast.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

namespace lsf {
namespace {

// A sphere in front of a larger one, both in view: silhouettes against the background and a depth
// edge where the small one covers the large one.
Mesh two_spheres() {
    Mesh a = make_icosphere(0.1f, 3);
    Mesh b = make_icosphere(0.04f, 3);
    const int base = int(a.positions.size());
    for (const Vec3f& p : b.positions) a.positions.push_back(p + Vec3f(0.03f, 0.02f, 0.15f));
    for (const Vec3f& n : b.normals) a.normals.push_back(n);
    for (const Vec2f& uv : b.uvs) a.uvs.push_back(uv);
    for (const Vec4f& t : b.tangents) a.tangents.push_back(t);
    for (const Vec3i& t : b.triangles) a.triangles.push_back(t + Vec3i::Constant(base));
    return a;
}

Camera camera(int size) {
    Camera c;
    c.position = Vec3f(0.0f, 0.0f, 0.6f);
    c.fov_y_deg = 30.0f;
    c.width = c.height = size;
    return c;
}

// cast_primary traces only the pixels that can see the mesh's box, in tiles: it must return
// exactly what one ray per pixel through RayScene::intersect returns, wherever the mesh sits
// (centred, at a corner, around the camera, behind it, in front but out of view).
TEST(CastPrimary, EqualsOneRayPerPixelWhereverTheMeshIs) {
    // The slab fills its box, so its silhouette touches the box's projected rectangle.
    for (const Mesh& mesh : {two_spheres(), make_slab(Vec3f(0.2f, 0.15f, 0.01f))}) {
        const RayScene scene(mesh);
        struct View {
            Vec3f position, look_at;
            int width, height;
        };
        const View views[] = {
            {Vec3f(0.0f, 0.0f, 0.6f), Vec3f::Zero(), 37, 29},              // centred, odd sizes
            {Vec3f(0.0f, 0.0f, 0.6f), Vec3f(0.12f, 0.05f, 0.0f), 40, 40},  // mesh at a corner
            {Vec3f(0.0f, 0.0f, 0.05f), Vec3f(0.0f, 0.0f, -1.0f), 32, 32},  // camera in the box
            {Vec3f(0.0f, 0.0f, 0.6f), Vec3f(0.0f, 0.0f, 1.6f), 16, 16},    // looking away
            {Vec3f(0.0f, 0.0f, 0.6f), Vec3f(1.0f, 0.0f, 0.0f), 16, 16},    // in front, out of view
        };
        int64_t total = 0;
        for (const View& v : views) {
            Camera cam = camera(v.width);
            cam.position = v.position;
            cam.look_at = v.look_at;
            cam.height = v.height;
            const std::vector<GBufferSample> got = cast_primary(cam, scene);
            std::vector<GBufferSample> want;
            for (int y = 0; y < cam.height; ++y)
                for (int x = 0; x < cam.width; ++x) {
                    const Ray r = cam.generate_ray(float(x) + 0.5f, float(y) + 0.5f);
                    const Hit h = scene.intersect(r);
                    if (!h.valid()) continue;
                    GBufferSample g;
                    g.pixel = y * cam.width + x;
                    g.position = r.at(h.t);
                    want.push_back(g);
                }
            ASSERT_EQ(got.size(), want.size()) << v.width;
            for (size_t i = 0; i < got.size(); ++i) {
                EXPECT_EQ(got[i].pixel, want[i].pixel);
                // Not the triangle: a ray through an edge two triangles share may take either.
                EXPECT_LT((got[i].position - want[i].position).norm(), 1e-6f);
            }
            total += int64_t(got.size());
        }
        EXPECT_GT(total, 0);
    }
}

TEST(EdgePixels, SilhouettesAreWhereANeighbourHitDiffersAndDepthEdgesAddTheOverlap) {
    const Mesh mesh = two_spheres();
    const RayScene scene(mesh);
    const Camera cam = camera(32);
    const std::vector<GBufferSample> centre = cast_primary(cam, scene);
    std::vector<int> hit(size_t(cam.width) * size_t(cam.height), 0);
    for (const GBufferSample& g : centre) hit[size_t(g.pixel)] = 1;
    const std::vector<uint8_t> sil = edge_pixels(cam, centre, false);
    const std::vector<uint8_t> all = edge_pixels(cam, centre, true);
    int64_t n_sil = 0, n_all = 0;
    for (int y = 0; y < cam.height; ++y)
        for (int x = 0; x < cam.width; ++x) {
            bool differs = false;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int u = x + dx, v = y + dy;
                    if (u < 0 || v < 0 || u >= cam.width || v >= cam.height) continue;
                    differs =
                        differs || hit[size_t(v * cam.width + u)] != hit[size_t(y * cam.width + x)];
                }
            const size_t p = size_t(y * cam.width + x);
            EXPECT_EQ(bool(sil[p]), differs) << x << "," << y;
            if (sil[p]) EXPECT_TRUE(all[p]);
            n_sil += sil[p];
            n_all += all[p];
        }
    EXPECT_GT(n_sil, 0);
    EXPECT_GT(n_all, n_sil) << "the small sphere's outline over the large one is a depth edge";
}

TEST(CastPrimaryAntialiased, CentreOnlyIsCastPrimaryAndSubPixelWeightsSumToOne) {
    const Mesh mesh = two_spheres();
    const RayScene scene(mesh);
    const Camera cam = camera(24);
    const std::vector<GBufferSample> centre = cast_primary(cam, scene);
    const PrimarySamples one = cast_primary_antialiased(cam, scene, 1);
    ASSERT_EQ(one.hits.size(), centre.size());
    for (size_t i = 0; i < centre.size(); ++i) {
        EXPECT_EQ(one.hits[i].pixel, centre[i].pixel);
        EXPECT_EQ(one.hits[i].tri, centre[i].tri);
        EXPECT_EQ(one.weight[i], 1.0f);
    }
    EXPECT_EQ(one.edge_pixels, 0);

    for (int n : {2, 3, 4}) {
        SCOPED_TRACE(n);
        const PrimarySamples s = cast_primary_antialiased(cam, scene, n);
        EXPECT_EQ(s.masked_pixels, int64_t(centre.size()));
        const std::vector<uint8_t> edge = edge_pixels(cam, centre, true);
        int64_t n_edge = 0;
        for (uint8_t e : edge) n_edge += e;
        EXPECT_EQ(s.edge_pixels, n_edge);
        std::map<int, double> weight;
        std::map<int, int> rays;
        for (size_t i = 0; i < s.hits.size(); ++i) {
            if (i > 0) EXPECT_LE(s.hits[i - 1].pixel, s.hits[i].pixel) << "pixel order";
            weight[s.hits[i].pixel] += s.weight[i];
            ++rays[s.hits[i].pixel];
            EXPECT_NEAR(s.hits[i].wo.norm(), 1.0f, 1e-5f);
        }
        for (const PrimarySamples::Miss& m : s.misses) {
            EXPECT_TRUE(edge[size_t(m.pixel)]) << "only edge pixels cast sub-pixel rays";
            weight[m.pixel] += m.weight;
            ++rays[m.pixel];
        }
        int64_t partial = 0;
        for (const auto& [p, w] : weight) {
            EXPECT_NEAR(w, 1.0, 1e-6) << "pixel " << p;
            EXPECT_EQ(rays[p], edge[size_t(p)] ? n * n : 1) << "pixel " << p;
        }
        for (size_t i = 0; i < s.hits.size(); ++i)
            if (s.weight[i] < 1.0f && weight[s.hits[i].pixel] > 0) ++partial;
        EXPECT_GT(partial, 0);
        EXPECT_FALSE(s.misses.empty()) << "silhouette pixels have sub-pixel rays that miss";

        const PrimarySamples all = cast_primary_antialiased(cam, scene, n, /*all_pixels=*/true);
        std::map<int, int> all_rays;
        for (const GBufferSample& g : all.hits) ++all_rays[g.pixel];
        for (const PrimarySamples::Miss& m : all.misses) ++all_rays[m.pixel];
        for (const GBufferSample& g : centre) EXPECT_EQ(all_rays[g.pixel], n * n) << g.pixel;
        EXPECT_GT(all.hits.size(), s.hits.size());
    }
}

}  // namespace
}  // namespace lsf
