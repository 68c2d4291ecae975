#include "datasets-synthetic/marching_cubes.h"
#include "datasets-synthetic/noise.h"
#include "datasets-synthetic/sdf.h"

#include <gtest/gtest.h>

#include <map>
#include <set>

namespace lsf::data {
namespace {

// Vertices whose incident triangles do not form a single fan (a pinch point is a closed
// surface's other way of being non-manifold, invisible to edge counts).
int64_t non_manifold_vertices(const IsoMesh& mesh) {
    // For each vertex, the link: edges (b, c) opposite to it; a manifold vertex's link is one
    // cycle.
    std::vector<std::vector<std::pair<int, int>>> link(mesh.positions.size());
    for (const Vec3i& t : mesh.triangles)
        for (int k = 0; k < 3; ++k) link[t[k]].emplace_back(t[(k + 1) % 3], t[(k + 2) % 3]);
    int64_t bad = 0;
    for (const auto& l : link) {
        if (l.empty()) continue;
        std::map<int, int> next;
        for (const auto& [b, c] : l) next[b] = c;
        int v = l[0].first, steps = 0;
        do {
            auto it = next.find(v);
            if (it == next.end()) break;
            v = it->second;
            ++steps;
        } while (v != l[0].first && steps <= int(l.size()));
        if (steps != int(l.size()) || next.size() != l.size()) ++bad;
    }
    return bad;
}

void expect_closed_manifold(const IsoMesh& mesh) {
    const MeshTopology topo = mesh_topology(mesh.positions, mesh.triangles);
    EXPECT_GT(mesh.triangles.size(), 0u);
    EXPECT_EQ(topo.boundary_edges, 0);
    EXPECT_EQ(topo.non_manifold_edges, 0);
    EXPECT_EQ(topo.inconsistent_edges, 0);
    EXPECT_EQ(non_manifold_vertices(mesh), 0);
    EXPECT_GT(topo.signed_volume, 0.0) << "triangles must wind counter-clockwise from outside";
}

TEST(MarchingCubes, SphereIsClosedGenusZeroAndAccurate) {
    const float r = 0.05f, cell = 0.004f;
    const ScalarField f = [&](const Vec3f& p) { return sdf::sphere(p, Vec3f::Zero(), r); };
    const Eigen::AlignedBox3f box(Vec3f::Constant(-r), Vec3f::Constant(r));
    IsoMesh mesh = extract_isosurface(sample_field(f, box, cell));
    expect_closed_manifold(mesh);
    const MeshTopology topo = mesh_topology(mesh.positions, mesh.triangles);
    EXPECT_EQ(topo.components, 1);
    EXPECT_EQ(topo.euler_characteristic, 2);

    // Linear interpolation of an exact distance puts vertices within O(cell^2 / r) of the
    // surface; 5% of a cell is a generous bound for cell / r = 0.08.
    constexpr float kVertexTolerance = 0.05f;
    for (const Vec3f& p : mesh.positions) ASSERT_NEAR(p.norm(), r, kVertexTolerance * cell);

    // Inscribed facets lose volume ~ (edge^2 / 8r) / r: about 0.3% here; 1% bound.
    constexpr double kVolumeTolerance = 0.01;
    const double exact = 4.0 / 3.0 * kPi * r * r * r;
    EXPECT_NEAR(topo.signed_volume / exact, 1.0, kVolumeTolerance);

    // Relaxation keeps the topology and puts vertices onto the surface (Newton step on an
    // exact distance: float round-off only).
    relax_on_surface(mesh, f, 3, 0.5f, 0.1f * cell);
    expect_closed_manifold(mesh);
    constexpr float kOnSurface = 1e-5f;
    for (const Vec3f& p : mesh.positions) ASSERT_NEAR(p.norm(), r, kOnSurface);
}

TEST(MarchingCubes, TorusHasGenusOne) {
    const ScalarField f = [](const Vec3f& p) { return sdf::torus(p, 0.04f, 0.012f); };
    const Eigen::AlignedBox3f box(Vec3f(-0.06f, -0.02f, -0.06f), Vec3f(0.06f, 0.02f, 0.06f));
    const IsoMesh mesh = extract_isosurface(sample_field(f, box, 0.003f));
    expect_closed_manifold(mesh);
    const MeshTopology topo = mesh_topology(mesh.positions, mesh.triangles);
    EXPECT_EQ(topo.components, 1);
    EXPECT_EQ(topo.euler_characteristic, 0);
}

// A noise field at the grid's own frequency produces every ambiguous face and cell
// configuration; the extraction must stay crack-free anyway.
TEST(MarchingCubes, NoiseFieldWithAmbiguousCellsIsClosedManifold) {
    for (uint64_t seed : {1u, 2u, 3u}) {
        const ScalarField f = [seed](const Vec3f& p) {
            return gradient_noise(p * 0.9f, seed) + 0.05f;
        };
        const Eigen::AlignedBox3f box(Vec3f::Constant(0.0f), Vec3f::Constant(24.0f));
        const IsoMesh mesh = extract_isosurface(sample_field(f, box, 1.0f));
        SCOPED_TRACE(seed);
        expect_closed_manifold(mesh);
        const MeshTopology topo = mesh_topology(mesh.positions, mesh.triangles);
        EXPECT_EQ(topo.euler_characteristic % 2, 0) << "closed orientable surfaces have even chi";
    }
}

TEST(MarchingCubes, NarrowBandSamplingGivesTheDenseSurface) {
    // Two blended spheres and a carved hole: features inside and outside every coarse block.
    const ScalarField f = [](const Vec3f& p) {
        const float d = sdf::smin(sdf::sphere(p, Vec3f(-0.02f, 0, 0), 0.03f),
                                  sdf::sphere(p, Vec3f(0.03f, 0.01f, 0), 0.02f), 0.01f);
        return sdf::ssub(d, sdf::sphere(p, Vec3f(0, 0.03f, 0.01f), 0.012f), 0.004f);
    };
    const Eigen::AlignedBox3f box(Vec3f(-0.06f, -0.04f, -0.04f), Vec3f(0.06f, 0.04f, 0.04f));
    const IsoMesh dense = extract_isosurface(sample_field(f, box, 0.0015f));
    const IsoMesh band = extract_isosurface(sample_field(f, box, 0.0015f, 1.5f));
    ASSERT_EQ(dense.triangles.size(), band.triangles.size());
    ASSERT_EQ(dense.positions.size(), band.positions.size());
    EXPECT_EQ(dense.triangles, band.triangles);
    for (size_t i = 0; i < dense.positions.size(); ++i)
        ASSERT_EQ(dense.positions[i], band.positions[i]) << "vertex " << i;
}

TEST(MarchingCubes, ShapeCutByTheGridBorderIsStillClosed) {
    // A sphere larger than the sampled box: the border closes it.
    const ScalarField f = [](const Vec3f& p) { return sdf::sphere(p, Vec3f::Zero(), 1.0f); };
    const Eigen::AlignedBox3f box(Vec3f::Constant(-0.5f), Vec3f::Constant(0.5f));
    const IsoMesh mesh = extract_isosurface(sample_field(f, box, 0.1f));
    expect_closed_manifold(mesh);
    EXPECT_EQ(mesh_topology(mesh.positions, mesh.triangles).euler_characteristic, 2);
}

TEST(MarchingCubes, EmptyAndFullFieldsGiveNoTriangles) {
    const Eigen::AlignedBox3f box(Vec3f::Constant(-1.0f), Vec3f::Constant(1.0f));
    EXPECT_TRUE(extract_isosurface(sample_field([](const Vec3f&) { return 1.0f; }, box, 0.25f))
                    .triangles.empty());
    // All inside except the forced-outside border: a closed box-shaped surface, not nothing.
    const IsoMesh full =
        extract_isosurface(sample_field([](const Vec3f&) { return -1.0f; }, box, 0.25f));
    expect_closed_manifold(full);
}

TEST(MeshTopology, DetectsHolesAndFlips) {
    const std::vector<Vec3f> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    std::vector<Vec3i> tet = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    MeshTopology t = mesh_topology(p, tet);
    EXPECT_EQ(t.boundary_edges, 0);
    EXPECT_EQ(t.inconsistent_edges, 0);
    EXPECT_EQ(t.euler_characteristic, 2);
    EXPECT_NEAR(t.signed_volume, 1.0 / 6.0, 1e-12);
    tet[3] = Vec3i(1, 3, 2);  // one face flipped
    t = mesh_topology(p, tet);
    EXPECT_EQ(t.inconsistent_edges, 3);
    tet.pop_back();  // a hole
    t = mesh_topology(p, tet);
    EXPECT_EQ(t.boundary_edges, 3);
}

}  // namespace
}  // namespace lsf::data
