// The neural runtime (lsf::Shader) on every stress case (bench/stress_cases.h), with the
// runtime tests' small exported model: finite images, no sample zeroed for being non-finite
// (the runtime writes such samples as 0: a silent loss we count as a failure), and
// render(k x HDRI) = k x render(HDRI) on every HDRI.
#include "bench/stress_cases.h"
#include "core/error.h"
#include "stress_fixtures.h"
#include "test_util.h"
#include "tests/runtime/runtime_fixtures.h"

#include <gtest/gtest.h>

namespace lsf::stress {
namespace {

using fixtures::expect_clean;
using fixtures::kH;
using fixtures::kSize;
using fixtures::kW;
using fixtures::sun_env;

struct Rig {
    test::ExportedModel em = test::export_tiny_model(test::tiny_config());
    Shader shader = Shader::from_bytes(em.bytes, "stress rig");
};

const Rig& rig() {
    static const Rig r;
    return r;
}

Asset skin_sphere(const Material& m = {}) { return mesh_asset(stress_sphere(), "sphere", m); }

TEST(RuntimeStress, EveryHdriRendersFiniteAndScaleEquivariant) {
    const PreparedAsset sphere = rig().shader.prepare(skin_sphere());
    for (const HdriCase& c : hdri_cases(kW, kH)) {
        if (c.unusable) continue;
        const EnvMap env = load_hdri_case(c, test::temp_dir());
        const RenderCheck r = runtime_check(rig().shader, sphere, env, front_camera(kSize));
        expect_clean(r, c.name);
        EXPECT_GT(r.shaded, 0) << c.name;
    }
}

TEST(RuntimeStress, PreparedLightingKeepsTheMapsEnergy) {
    for (const HdriCase& c : hdri_cases(kW, kH)) {
        if (c.unusable) continue;
        SCOPED_TRACE(c.name);
        const EnvMap env = load_hdri_case(c, test::temp_dir());
        const PreparedEnvironment pe = rig().shader.prepare(env);
        EXPECT_DOUBLE_EQ(pe.lighting().energy, luminance(env.energy()));
        const LightSetCheck check = check_light_set(env, pe.lighting().lights);
        EXPECT_TRUE(check.ok()) << check.problem << " energy error " << check.energy_rel_error;
        for (float z : pe.lighting_code()) ASSERT_TRUE(std::isfinite(z));
        for (float z : pe.direct_code()) ASSERT_TRUE(std::isfinite(z));
    }
}

TEST(RuntimeStress, BadMeshesRenderFiniteOrAreRefused) {
    for (const MeshCase& mc : mesh_cases()) {
        SCOPED_TRACE(mc.name);
        const Asset a = mesh_asset(mc.mesh, mc.name);
        if (mc.unusable) {
            EXPECT_THROW(rig().shader.prepare(a), Error);
            continue;
        }
        expect_clean(runtime_check(rig().shader, a, sun_env(), front_camera(kSize), false),
                     mc.name);
    }
}

TEST(RuntimeStress, DroppedDegenerateTrianglesChangeNothing) {
    MeshCase degenerate;
    for (const MeshCase& mc : mesh_cases())
        if (mc.name == "degenerate_triangles") degenerate = mc;
    const Shader& s = rig().shader;
    const PreparedEnvironment env = s.prepare(sun_env());
    const Image a =
        s.render(s.prepare(mesh_asset(degenerate.mesh, "degenerate")), env, front_camera(kSize))
            .image;
    const Image b = s.render(s.prepare(skin_sphere()), env, front_camera(kSize)).image;
    EXPECT_TRUE(a.pixels == b.pixels);
}

TEST(RuntimeStress, ExtremeMaterialsRenderFinite) {
    for (const MaterialCase& mc : material_cases())
        expect_clean(runtime_check(rig().shader, skin_sphere(mc.material), sun_env(),
                                   front_camera(kSize), false),
                     mc.name);
}

TEST(RuntimeStress, GrazingAndInsideCamerasRenderFinite) {
    for (const char* type : {"lambert", "ggx", "skin"}) {
        SCOPED_TRACE(type);
        Material m;
        m.type = type;
        m.roughness = 0.0f;
        const Asset plane = stress_plane(m);
        const RenderCheck g =
            runtime_check(rig().shader, plane, sun_env(), grazing_plane_camera(kSize), false);
        expect_clean(g, "grazing plane");
        EXPECT_GT(g.shaded, 0);
        const PreparedAsset sphere = rig().shader.prepare(skin_sphere(m));
        expect_clean(
            runtime_check(rig().shader, sphere, sun_env(), silhouette_camera(kSize), false),
            "silhouette");
        const RenderCheck i =
            runtime_check(rig().shader, sphere, sun_env(), inside_camera(kSize), false);
        expect_clean(i, "inside");
        EXPECT_EQ(i.shaded, kSize * kSize);
    }
}

}  // namespace
}  // namespace lsf::stress
