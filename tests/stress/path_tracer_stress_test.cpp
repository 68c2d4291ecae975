// The reference path tracer on every stress case (bench/stress_cases.h): finite images with no
// dropped samples, and the Lambert probe (the mean radiance leaving an albedo-1 Lambert sphere
// over uniform normals equals the map's mean radiance) on every HDRI; furnaces for the extreme
// materials; bad meshes and grazing cameras.
#include "bench/stress_cases.h"
#include "core/error.h"
#include "datasets-synthetic/path_tracer.h"
#include "stress_fixtures.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lsf::stress {
namespace {

using fixtures::expect_clean;
using fixtures::kH;
using fixtures::kSize;
using fixtures::kW;
using fixtures::sun_env;

constexpr int kSpp = 2;
constexpr int kProbeSamples = 2048;

void expect_probe(const ProbeResult& p, const std::string& what) {
    EXPECT_EQ(p.nonfinite, 0) << what;
    EXPECT_LE(p.worst_ratio, 1.0) << what << ": mean (" << p.mean.transpose() << ") expected ("
                                  << p.expected.transpose() << ") standard error ("
                                  << p.standard_error.transpose() << ")";
}

TEST(PathTracerStress, EveryHdriRendersFiniteWithoutDroppedSamples) {
    const Asset skin = sphere_asset();
    for (const HdriCase& c : hdri_cases(kW, kH)) {
        if (c.unusable) continue;
        const EnvMap env = load_hdri_case(c, test::temp_dir());
        expect_clean(path_tracer_check(skin, env, front_camera(kSize), kSpp), c.name);
    }
}

TEST(PathTracerStress, LambertProbeSeesTheMapsMeanRadianceOnEveryHdri) {
    for (const HdriCase& c : hdri_cases(kW, kH)) {
        if (c.unusable) continue;
        const EnvMap env = load_hdri_case(c, test::temp_dir());
        expect_probe(lambert_probe(env, kProbeSamples), c.name);
    }
}

TEST(PathTracerStress, BlackMapIsExactlyBlack) {
    const EnvMap black = EnvMap::constant(Vec3f::Zero());
    const RenderCheck c = path_tracer_check(sphere_asset(), black, front_camera(kSize), kSpp);
    expect_clean(c, "black");
    EXPECT_EQ(c.max_value, 0.0);
}

TEST(PathTracerStress, MaterialFurnaces) {
    // A uniform white environment: non-absorbing materials return exactly 1, albedo-0 lambert
    // exactly 0, everything else at most 1 (stress::furnace_expectation).
    const EnvMap white = EnvMap::constant(Vec3f::Ones());
    int exact = 0;
    for (const MaterialCase& mc : material_cases()) {
        SCOPED_TRACE(mc.name);
        const FurnaceExpectation e = furnace_expectation(mc.material);
        exact += e != FurnaceExpectation::AtMostOne;
        const ProbeResult p = surface_probe(
            mc.material, white, e == FurnaceExpectation::Zero ? Vec3d::Zero() : Vec3d::Ones(),
            kProbeSamples);
        EXPECT_TRUE(furnace_ok(p, e)) << "mean (" << p.mean.transpose() << ") standard error ("
                                      << p.standard_error.transpose() << ")";
        expect_clean(
            path_tracer_check(sphere_asset(mc.material), sun_env(), front_camera(kSize), kSpp),
            mc.name + " under the sun");
    }
    EXPECT_EQ(exact, 3);  // lambert albedo 0 and 1, skin albedo 1
}

TEST(PathTracerStress, BadMeshesRenderFiniteOrAreRefused) {
    for (const MeshCase& mc : mesh_cases()) {
        SCOPED_TRACE(mc.name);
        const Asset a = mesh_asset(mc.mesh, mc.name);
        if (mc.unusable) {
            EXPECT_THROW(path_tracer_check(a, sun_env(), front_camera(kSize), kSpp), Error);
            continue;
        }
        expect_clean(path_tracer_check(a, sun_env(), front_camera(kSize), kSpp), mc.name);
    }
}

TEST(PathTracerStress, DroppedDegenerateTrianglesChangeNothing) {
    MeshCase degenerate;
    for (const MeshCase& mc : mesh_cases())
        if (mc.name == "degenerate_triangles") degenerate = mc;
    const Asset a = mesh_asset(degenerate.mesh, "degenerate");
    const Asset clean = mesh_asset(stress_sphere(), "clean");
    data::RenderSettings s;
    s.spp = kSpp;
    s.progress = false;
    const Image x = data::render_reference(a, sun_env(), front_camera(kSize), s).beauty;
    const Image y = data::render_reference(clean, sun_env(), front_camera(kSize), s).beauty;
    EXPECT_TRUE(x.pixels == y.pixels);
}

TEST(PathTracerStress, GrazingAndInsideCamerasRenderFinite) {
    for (const char* type : {"lambert", "ggx", "skin"}) {
        SCOPED_TRACE(type);
        Material m;
        m.type = type;
        m.roughness = 0.0f;
        const Asset plane = stress_plane(m);
        const RenderCheck g =
            path_tracer_check(plane, sun_env(), grazing_plane_camera(kSize), kSpp);
        expect_clean(g, "grazing plane");
        EXPECT_GT(g.shaded, 0);
        const RenderCheck s =
            path_tracer_check(sphere_asset(m), sun_env(), silhouette_camera(kSize), kSpp);
        expect_clean(s, "silhouette");
        EXPECT_GT(s.shaded, 0);
        EXPECT_LT(s.shaded, kSize * kSize);
        const RenderCheck i =
            path_tracer_check(sphere_asset(m), sun_env(), inside_camera(kSize), kSpp);
        expect_clean(i, "inside");
        EXPECT_EQ(i.shaded, kSize * kSize);
    }
}

}  // namespace
}  // namespace lsf::stress
