#include "datasets-synthetic/mesh_simplify.h"

#include "datasets-synthetic/marching_cubes.h"
#include "datasets-synthetic/sdf.h"

#include <gtest/gtest.h>

namespace lsf::data {
namespace {

IsoMesh torus_mesh() {
    const ScalarField f = [](const Vec3f& p) { return sdf::torus(p, 0.04f, 0.012f); };
    const Eigen::AlignedBox3f box(Vec3f(-0.06f, -0.02f, -0.06f), Vec3f(0.06f, 0.02f, 0.06f));
    return extract_isosurface(sample_field(f, box, 0.0015f));
}

TEST(MeshSimplify, KeepsAClosedManifoldOfTheSameGenus) {
    IsoMesh mesh = torus_mesh();
    const int64_t before = int64_t(mesh.triangles.size());
    ASSERT_GT(before, 20000);
    SimplifyOptions o;
    o.target_triangles = 3000;
    const SimplifyStats stats = simplify_mesh(mesh, o);
    EXPECT_GT(stats.collapses, 0);
    // Each collapse removes exactly two triangles.
    EXPECT_EQ(int64_t(mesh.triangles.size()), before - 2 * stats.collapses);
    EXPECT_LE(int64_t(mesh.triangles.size()), o.target_triangles + 1);
    const MeshTopology topo = mesh_topology(mesh.positions, mesh.triangles);
    EXPECT_EQ(topo.boundary_edges, 0);
    EXPECT_EQ(topo.non_manifold_edges, 0);
    EXPECT_EQ(topo.inconsistent_edges, 0);
    EXPECT_EQ(topo.components, 1);
    EXPECT_EQ(topo.euler_characteristic, 0) << "still a torus";
    EXPECT_GT(topo.signed_volume, 0.0);
}

TEST(MeshSimplify, ProjectionKeepsVerticesOnTheSurface) {
    const float R = 0.04f, r = 0.012f;
    IsoMesh mesh = torus_mesh();
    const ScalarField f = [&](const Vec3f& p) { return sdf::torus(p, R, r); };
    SimplifyOptions o;
    o.target_triangles = 4000;
    simplify_mesh(mesh, o, [&](Vec3f x) {
        for (int it = 0; it < 3; ++it) {
            const Vec3f g = field_gradient(f, x, 1e-5f);
            x -= g * (f(x) / g.squaredNorm());
        }
        return x;
    });
    // Marching-cubes vertices start within ~cell^2/r of the surface; collapsed ones are
    // projected: a torus is an exact distance, so Newton converges to round-off.
    constexpr float kOnSurface = 2e-4f;
    for (const Vec3f& p : mesh.positions) ASSERT_LT(std::abs(f(p)), kOnSurface);
    // Volume of the torus 2 pi^2 R r^2, within the chordal loss of 4000 triangles.
    constexpr double kVolumeTolerance = 0.03;
    const double exact = 2.0 * kPi * kPi * R * r * r;
    EXPECT_NEAR(mesh_topology(mesh.positions, mesh.triangles).signed_volume / exact, 1.0,
                kVolumeTolerance);
}

TEST(MeshSimplify, RespectsTheEdgeLengthBound) {
    IsoMesh mesh = torus_mesh();
    SimplifyOptions o;
    o.target_triangles = 100;  // unreachable: the bound stops it first
    o.max_edge_length = 0.006f;
    simplify_mesh(mesh, o);
    EXPECT_GT(int64_t(mesh.triangles.size()), o.target_triangles);
    for (const Vec3i& t : mesh.triangles)
        for (int k = 0; k < 3; ++k)
            ASSERT_LE((mesh.positions[t[(k + 1) % 3]] - mesh.positions[t[k]]).norm(),
                      o.max_edge_length * 1.0001f);
    const MeshTopology topo = mesh_topology(mesh.positions, mesh.triangles);
    EXPECT_EQ(topo.boundary_edges, 0);
    EXPECT_EQ(topo.euler_characteristic, 0);
}

TEST(MeshSimplify, IsDeterministic) {
    IsoMesh a = torus_mesh(), b = torus_mesh();
    SimplifyOptions o;
    o.target_triangles = 5000;
    simplify_mesh(a, o);
    simplify_mesh(b, o);
    EXPECT_TRUE(a.triangles == b.triangles);
    EXPECT_TRUE(a.positions == b.positions);
}

}  // namespace
}  // namespace lsf::data
