#include "core/procedural_mesh.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lsf {
namespace {

// Float round-off of r * (unit direction) and of the trig in the generators: a few ULPs.
constexpr float kPositionTol = 1e-6f;
// Tangent frames are built from exact formulas; unit length and orthogonality to ~1e-6.
constexpr float kFrameTol = 1e-5f;

Mesh finalized(Mesh m, AssetReport* out = nullptr) {
    AssetReport report;
    finalize_mesh(m, report, "test");
    if (out) *out = report;
    return m;
}

double surface_area(const Mesh& m) {
    double a = 0.0;
    for (const Vec3i& t : m.triangles) {
        const Vec3d p0 = m.positions[t[0]].cast<double>();
        a += 0.5 * (m.positions[t[1]].cast<double>() - p0)
                       .cross(m.positions[t[2]].cast<double>() - p0)
                       .norm();
    }
    return a;
}

// Divergence theorem: positive only if every face winds counter-clockwise seen from outside.
double signed_volume(const Mesh& m) {
    double v = 0.0;
    for (const Vec3i& t : m.triangles)
        v += m.positions[t[0]].cast<double>().dot(
                 m.positions[t[1]].cast<double>().cross(m.positions[t[2]].cast<double>())) /
             6.0;
    return v;
}

// The tangent convention of asset.h on every triangle: t along +dP/du, b = w n x t along
// -dP/dv (towards the image top).
void expect_tangent_convention(const Mesh& m, const char* name) {
    int checked = 0;
    for (const Vec3i& t : m.triangles) {
        const Vec3f e1 = m.positions[t[1]] - m.positions[t[0]],
                    e2 = m.positions[t[2]] - m.positions[t[0]];
        const Vec2f d1 = m.uvs[t[1]] - m.uvs[t[0]], d2 = m.uvs[t[2]] - m.uvs[t[0]];
        const float det = d1.x() * d2.y() - d2.x() * d1.y();
        if (std::abs(det) < 1e-12f) continue;
        const Vec3f dpdu = (e1 * d2.y() - e2 * d1.y()) / det;
        const Vec3f dpdv = (e2 * d1.x() - e1 * d2.x()) / det;
        const Vec3f tn = (m.normals[t[0]] + m.normals[t[1]] + m.normals[t[2]]).normalized();
        const Vec4f& tg = m.tangents[t[0]];
        const Vec3f b = tg.w() * tn.cross(tg.head<3>());
        EXPECT_GT(tg.head<3>().dot(dpdu), 0.0f) << name << ": tangent against dP/du";
        EXPECT_GT(b.dot(-dpdv), 0.0f) << name << ": bitangent against -dP/dv";
        ++checked;
    }
    EXPECT_GT(checked, 0) << name;
}

void expect_unit_frames(const Mesh& m, const char* name) {
    ASSERT_EQ(m.normals.size(), m.positions.size());
    ASSERT_EQ(m.uvs.size(), m.positions.size());
    ASSERT_EQ(m.tangents.size(), m.positions.size());
    for (size_t i = 0; i < m.positions.size(); ++i) {
        EXPECT_NEAR(m.normals[i].norm(), 1.0f, kFrameTol) << name << " vertex " << i;
        EXPECT_NEAR(m.tangents[i].head<3>().norm(), 1.0f, kFrameTol) << name << " vertex " << i;
        EXPECT_NEAR(m.tangents[i].head<3>().dot(m.normals[i]), 0.0f, kFrameTol)
            << name << " vertex " << i;
        EXPECT_EQ(m.tangents[i].w(), 1.0f) << name << " vertex " << i;
    }
}

TEST(UvSphere, VerticesOnSphereWithExactRadialNormals) {
    const float r = 0.1f;
    const Mesh m = make_uv_sphere(r, 48, 24);
    EXPECT_EQ(m.triangle_count(), size_t(2 * 48 * 23));
    for (size_t i = 0; i < m.positions.size(); ++i) {
        EXPECT_NEAR(m.positions[i].norm(), r, kPositionTol);
        EXPECT_LT((m.normals[i] - m.positions[i] / r).norm(), kPositionTol / r);
    }
    expect_unit_frames(m, "uv sphere");
}

TEST(UvSphere, UvsAreLongitudeLatitude) {
    const Mesh m = make_uv_sphere(1.0f, 32, 16);
    for (size_t i = 0; i < m.positions.size(); ++i) {
        const Vec3f& n = m.normals[i];
        const Vec2f& uv = m.uvs[i];
        EXPECT_NEAR(uv.y(), std::acos(std::clamp(n.y(), -1.0f, 1.0f)) / float(kPi), 1e-5f);
        if (std::abs(n.y()) > 0.9999f) continue;  // longitude undefined at the poles
        float u = 0.5f - std::atan2(n.x(), -n.z()) / float(kTwoPi);
        u -= std::floor(u);
        // The seam column carries u = 1 where the formula gives 0.
        const float du = std::abs(uv.x() - u);
        EXPECT_LT(std::min(du, std::abs(du - 1.0f)), 1e-5f) << "vertex " << i;
    }
}

TEST(ProceduralMesh, ClosedOutwardFacingAndNonDegenerate) {
    const float r = 0.1f;
    struct Case {
        const char* name;
        Mesh mesh;
        double volume;
    };
    const Vec3f size(0.2f, 0.05f, 0.1f);
    Case cases[] = {{"uv sphere", make_uv_sphere(r, 64, 32), 4.0 / 3.0 * kPi * r * r * r},
                    {"icosphere", make_icosphere(r, 4), 4.0 / 3.0 * kPi * r * r * r},
                    {"slab", make_slab(size), double(size.x()) * size.y() * size.z()}};
    for (auto& c : cases) {
        AssetReport report;
        const Mesh m = finalized(c.mesh, &report);
        EXPECT_EQ(m.triangle_count(), c.mesh.triangle_count()) << c.name;
        EXPECT_EQ(report.dropped_degenerate_triangles, 0) << c.name;
        EXPECT_EQ(report.open_boundary_edges, 0) << c.name << ": seams must weld shut";
        EXPECT_EQ(report.non_manifold_edges, 0) << c.name;
        EXPECT_FALSE(report.generated_normals || report.generated_uvs || report.generated_tangents)
            << c.name;
        // Inscribed polyhedra lose a little volume; 64 x 32 and 4 subdivisions lose < 0.5%.
        const double v = signed_volume(m);
        EXPECT_GT(v, 0.0) << c.name << ": faces must point outwards";
        EXPECT_LE(v, c.volume * (1.0 + 1e-6)) << c.name;
        EXPECT_GT(v, c.volume * 0.995) << c.name;
        for (const Vec3i& t : m.triangles) {
            const Vec3f ng = (m.positions[t[1]] - m.positions[t[0]])
                                 .cross(m.positions[t[2]] - m.positions[t[0]]);
            EXPECT_GT(ng.dot(m.normals[t[0]]), 0.0f) << c.name << ": winding agrees with normals";
        }
    }
}

TEST(ProceduralMesh, SlabAreaAndFlatNormals) {
    const Vec3f s(0.3f, 0.02f, 0.1f);
    const Mesh m = make_slab(s);
    EXPECT_EQ(m.vertex_count(), 24u);
    EXPECT_EQ(m.triangle_count(), 12u);
    EXPECT_NEAR(surface_area(m), 2.0 * (s.x() * s.y() + s.y() * s.z() + s.z() * s.x()), 1e-7);
    for (size_t i = 0; i < m.positions.size(); ++i) {
        // A flat face's vertices lie on the face plane its normal names.
        const Vec3f& n = m.normals[i];
        EXPECT_NEAR(n.dot(m.positions[i]), 0.5f * n.cwiseAbs().dot(s), kPositionTol);
    }
    expect_unit_frames(m, "slab");
}

TEST(ProceduralMesh, PlaneIsOpenWithBoundaryCount) {
    const int k = 5;
    AssetReport report;
    const Mesh m = finalized(make_plane(0.4f, 0.2f, k), &report);
    EXPECT_EQ(m.triangle_count(), size_t(2 * k * k));
    EXPECT_EQ(report.open_boundary_edges, 4 * k);
    EXPECT_NEAR(surface_area(m), 0.4 * 0.2, 1e-7);
    for (const Vec3i& t : m.triangles) {
        const Vec3f ng =
            (m.positions[t[1]] - m.positions[t[0]]).cross(m.positions[t[2]] - m.positions[t[0]]);
        EXPECT_GT(ng.y(), 0.0f);
    }
    expect_unit_frames(m, "plane");
}

TEST(ProceduralMesh, TangentsFollowTheAssetConvention) {
    expect_tangent_convention(make_uv_sphere(0.1f, 32, 16), "uv sphere");
    expect_tangent_convention(make_icosphere(0.1f, 2), "icosphere");
    expect_tangent_convention(make_slab(Vec3f(0.1f, 0.2f, 0.3f)), "slab");
    expect_tangent_convention(make_plane(1.0f, 2.0f, 3), "plane");
}

TEST(ProceduralMesh, GeneratedTangentsMatchAnalytic) {
    // finalize_mesh's UV-derivative tangents on the faceted sphere must agree with the exact
    // dP/du. Interior vertices average symmetric facets and agree closely; a vertex on the UV
    // seam sees its facets on one side only and is off by about half a facet's angular size
    // (2.8 degrees on a 64-segment sphere, ~2 on a 4-times subdivided icosphere). On the
    // icosphere, whose facets do not follow the parallels, a facet spans a longitude range
    // that grows as 1 / sin(theta): only |y| < 0.7 (within 45 degrees of the equator) is held
    // to these bounds.
    const float kInteriorCosTol = std::cos(1.0f * float(kPi) / 180.0f);
    const float kSeamCosTol = std::cos(3.5f * float(kPi) / 180.0f);
    for (const auto& [analytic, max_abs_y] : {std::pair{make_uv_sphere(0.1f, 64, 32), 0.999f},
                                              std::pair{make_icosphere(0.1f, 4), 0.7f}}) {
        Mesh generated = analytic;
        generated.tangents.clear();
        AssetReport report;
        finalize_mesh(generated, report, "test");
        ASSERT_TRUE(report.generated_tangents);
        for (size_t i = 0; i < analytic.positions.size(); ++i) {
            if (std::abs(analytic.normals[i].y()) > max_abs_y) continue;  // poles: u arbitrary
            const float u = analytic.uvs[i].x();
            const bool seam = u < 1e-6f || u > 1.0f - 1e-6f;
            EXPECT_GT(generated.tangents[i].head<3>().dot(analytic.tangents[i].head<3>()),
                      seam ? kSeamCosTol : kInteriorCosTol)
                << "vertex " << i << " u " << u;
            EXPECT_EQ(generated.tangents[i].w(), analytic.tangents[i].w()) << "vertex " << i;
        }
    }
}

TEST(Icosphere, TriangleCountAreaAndUvSeam) {
    const float r = 0.5f;
    for (int s = 0; s <= 4; ++s) {
        const Mesh m = make_icosphere(r, s);
        EXPECT_EQ(m.triangle_count(), size_t(20) << (2 * s));
        for (const Vec3f& p : m.positions) EXPECT_NEAR(p.norm(), r, kPositionTol);
        // Away from the poles (where longitude converges) no triangle may span more than a
        // quarter of the texture: one straddling the seam unsplit would span ~1.
        for (const Vec3i& t : m.triangles) {
            if (std::max({std::abs(m.normals[t[0]].y()), std::abs(m.normals[t[1]].y()),
                          std::abs(m.normals[t[2]].y())}) > 0.8f)
                continue;
            const float lo = std::min({m.uvs[t[0]].x(), m.uvs[t[1]].x(), m.uvs[t[2]].x()});
            const float hi = std::max({m.uvs[t[0]].x(), m.uvs[t[1]].x(), m.uvs[t[2]].x()});
            EXPECT_LT(hi - lo, 0.25f);
        }
    }
    // Area converges to 4 pi r^2 from below (inscribed).
    const double a = surface_area(make_icosphere(r, 5));
    EXPECT_LT(a, 4.0 * kPi * r * r);
    EXPECT_GT(a, 4.0 * kPi * r * r * 0.999);
}

TEST(ProceduralAsset, BuildsSceneKindsAndRejectsBadInput) {
    const Asset sphere = make_procedural_asset("sphere", 0.1f, Vec3f::Ones(), "scene.json:asset");
    EXPECT_TRUE(sphere.is_closed());
    EXPECT_NEAR(sphere.bounds().max().y(), 0.1f, kPositionTol);
    const Asset slab =
        make_procedural_asset("slab", 0.0f, Vec3f(0.1f, 0.02f, 0.1f), "scene.json:asset");
    EXPECT_NEAR(slab.bounds().sizes().y(), 0.02f, kPositionTol);
    EXPECT_FALSE(make_procedural_asset("plane", 0.0f, Vec3f(1, 0, 1), "s").is_closed());
    try {
        make_procedural_asset("teapot", 0.1f, Vec3f::Ones(), "scene.json:asset");
        FAIL() << "unknown kind accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("scene.json:asset"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("teapot"), std::string::npos) << e.what();
    }
    try {
        make_procedural_asset("sphere", -1.0f, Vec3f::Ones(), "scene.json:asset");
        FAIL() << "negative radius accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("scene.json:asset"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("radius"), std::string::npos) << e.what();
    }
    EXPECT_THROW(make_slab(Vec3f(0.1f, std::nanf(""), 0.1f)), Error);
}

}  // namespace
}  // namespace lsf
