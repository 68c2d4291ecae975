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
    // A uniform white environment: albedo-1 lambert and skin (a non-absorbing medium) return
    // exactly 1, albedo-0 lambert exactly 0, everything else at most 1.
    const EnvMap white = EnvMap::constant(Vec3f::Ones());
    for (MaterialCase mc : material_cases()) {
        SCOPED_TRACE(mc.name);
        Material& m = mc.material;
        const bool one = (m.type == "lambert" || m.type == "skin") && m.albedo.minCoeff() == 1.0f;
        const bool zero = m.type == "lambert" && m.albedo.maxCoeff() == 0.0f;
        // Long enough mean free paths that a non-absorbing walk in the 0.1 m sphere ends well
        // inside max_walk_steps (a truncated walk loses energy by design).
        if (m.has_subsurface()) m.mfp_mm = Vec3f::Constant(20.0f);
        const ProbeResult p =
            surface_probe(m, white, zero ? Vec3d::Zero() : Vec3d::Ones(), kProbeSamples);
        if (one || zero) {
            expect_probe(p, mc.name);
        } else {
            EXPECT_EQ(p.nonfinite, 0);
            for (int k = 0; k < 3; ++k)
                EXPECT_LE(p.mean[k], 1.0 + kProbeSigmas * p.standard_error[k] + kProbeRelFloor)
                    << "channel " << k;
        }
        expect_clean(path_tracer_check(sphere_asset(m), sun_env(), front_camera(kSize), kSpp),
                     mc.name + " under the sun");
    }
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
        const RenderCheck g = path_tracer_check(plane, sun_env(), grazing_plane_camera(kSize), kSpp);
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
