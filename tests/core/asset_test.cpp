#include "core/asset.h"

#include "core/asset_internal.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/image.h"
#include "core/procedural_mesh.h"

#include "base64.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/stat.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>

namespace lsf {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Positions, UVs and tangents are stored as float32 in glTF: the round trip is exact up to
// the renormalisation finalize_mesh applies to normals / tangents (a few ULPs).
constexpr float kFloatTol = 1e-6f;
// Textures are stored as 8-bit: within half a code value, plus round-off of the sRGB curve.
constexpr float kQuantTol = 0.5f / 255.0f + 1e-5f;

void write_text(const fs::path& p, const std::string& s) {
    std::ofstream out(p, std::ios::binary);
    out << s;
}

using test::error_of;

#define EXPECT_CONTAINS(haystack, needle)                            \
    EXPECT_NE(std::string(haystack).find(needle), std::string::npos) \
        << "expected \"" << (needle) << "\" in: " << (haystack)

// A smooth linear-RGB pattern that uses the whole [0, 1] range.
Image pattern(int w, int h, int seed) {
    Image img = Image::rgb(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            img.set_rgb(x, y,
                        Vec3f(float(x) / (w - 1), float(y) / (h - 1),
                              0.5f + 0.5f * std::sin(0.7f * x + 1.3f * y + seed)));
    return img;
}

Asset textured_sphere() {
    Asset a;
    a.mesh = make_uv_sphere(0.1f, 24, 12);
    AssetReport r;
    finalize_mesh(a.mesh, r, "sphere");
    a.material.type = "jade";
    a.material.albedo = Vec3f(0.5f, 0.75f, 0.25f);
    a.material.roughness = 0.3f;
    a.material.ior = 1.55f;
    a.material.mfp_mm = Vec3f(8.0f, 12.0f, 6.5f);
    a.material.normal_map_directx = true;
    a.albedo_map = pattern(32, 16, 0);
    a.normal_map = pattern(16, 8, 1);
    a.metallic_roughness_map = pattern(8, 8, 2);
    return a;
}

void expect_same_asset(const Asset& in, const Asset& out) {
    ASSERT_EQ(out.mesh.vertex_count(), in.mesh.vertex_count());
    ASSERT_EQ(out.mesh.triangle_count(), in.mesh.triangle_count());
    for (size_t i = 0; i < in.mesh.vertex_count(); ++i) {
        EXPECT_LT((out.mesh.positions[i] - in.mesh.positions[i]).norm(), kFloatTol)
            << "vertex " << i;
        EXPECT_LT((out.mesh.uvs[i] - in.mesh.uvs[i]).norm(), kFloatTol) << "vertex " << i;
        EXPECT_LT((out.mesh.normals[i] - in.mesh.normals[i]).norm(), kFloatTol) << "vertex " << i;
        EXPECT_LT((out.mesh.tangents[i] - in.mesh.tangents[i]).norm(), kFloatTol) << "vertex " << i;
    }
    for (size_t t = 0; t < in.mesh.triangle_count(); ++t)
        EXPECT_EQ(out.mesh.triangles[t], in.mesh.triangles[t]);
    EXPECT_FALSE(out.report.generated_normals || out.report.generated_uvs ||
                 out.report.generated_tangents);
    EXPECT_EQ(out.material.type, in.material.type);
    EXPECT_EQ(out.material.albedo, in.material.albedo);
    EXPECT_EQ(out.material.roughness, in.material.roughness);
    EXPECT_EQ(out.material.ior, in.material.ior);
    EXPECT_EQ(out.material.mfp_mm, in.material.mfp_mm);
    EXPECT_EQ(out.material.normal_map_directx, in.material.normal_map_directx);

    auto expect_texture = [](const std::optional<Image>& a, const std::optional<Image>& b,
                             bool srgb, const char* name) {
        ASSERT_TRUE(a && b) << name;
        ASSERT_EQ(b->width, a->width) << name;
        ASSERT_EQ(b->height, a->height) << name;
        ASSERT_EQ(b->channels, 3) << name;
        for (size_t i = 0; i < a->pixels.size(); ++i) {
            // Compare in the stored (encoded) domain, where the quantisation step is uniform.
            const float x = srgb ? srgb_encode(a->pixels[i]) : a->pixels[i];
            const float y = srgb ? srgb_encode(b->pixels[i]) : b->pixels[i];
            ASSERT_NEAR(y, x, kQuantTol) << name << " value " << i;
        }
    };
    expect_texture(in.albedo_map, out.albedo_map, true, "albedo");
    expect_texture(in.normal_map, out.normal_map, false, "normal");
    expect_texture(in.metallic_roughness_map, out.metallic_roughness_map, false,
                   "metallicRoughness");
}

TEST(GltfRoundTrip, GlbKeepsGeometryUvsTexturesAndMaterial) {
    const fs::path dir = test::temp_dir();
    const Asset in = textured_sphere();
    write_gltf(dir / "sphere.glb", in);
    // One self-contained file: nothing else written beside it.
    EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
    const Asset out = load_asset(dir / "sphere.glb");
    expect_same_asset(in, out);
    EXPECT_TRUE(out.is_closed());
}

TEST(GltfRoundTrip, GltfWithSideFilesKeepsEverything) {
    const fs::path dir = test::temp_dir();
    const Asset in = textured_sphere();
    write_gltf(dir / "sphere.gltf", in);
    EXPECT_TRUE(fs::exists(dir / "sphere.bin"));
    EXPECT_TRUE(fs::exists(dir / "sphere_albedo.png"));
    EXPECT_TRUE(fs::exists(dir / "sphere_normal.png"));
    EXPECT_TRUE(fs::exists(dir / "sphere_metallic_roughness.png"));
    expect_same_asset(in, load_asset(dir / "sphere.gltf"));
    // The albedo PNG is sRGB-encoded: a linear 0.5 is stored as code 188, not 128.
    Asset grey = in;
    grey.albedo_map = Image::rgb(2, 2, 0.5f);
    write_gltf(dir / "grey.gltf", grey);
    ImageLoadOptions raw;
    raw.linearize_8bit = false;
    const Image stored = load_image(dir / "grey_albedo.png", raw);
    EXPECT_NEAR(stored.pixels[0] * 255.0f, 188.0f, 0.5f);
}

TEST(GltfRoundTrip, UntexturedAssetHasNoImages) {
    const fs::path dir = test::temp_dir();
    Asset in;
    in.mesh = make_slab(Vec3f(0.1f, 0.2f, 0.3f));
    write_gltf(dir / "slab.glb", in);
    const Asset out = load_asset(dir / "slab.glb");
    EXPECT_FALSE(out.albedo_map || out.normal_map || out.metallic_roughness_map);
    EXPECT_EQ(out.mesh.vertex_count(), 24u);
    EXPECT_EQ(out.material.type, "skin");
    EXPECT_TRUE(out.is_closed());
}

// A unit slab written as dir / name (a .gltf, for edit_gltf).
fs::path slab_gltf(const fs::path& dir, const std::string& name) {
    Asset in;
    in.mesh = make_slab(Vec3f(1, 1, 1));
    write_gltf(dir / name, in);
    return dir / name;
}

// Edits a written .gltf's JSON in place.
void edit_gltf(const fs::path& p, const std::function<void(json&)>& edit) {
    json j = json::parse(read_file_text(p));
    edit(j);
    write_text(p, j.dump(1));
}

// Each vertex of `out` has a vertex of `in` within `pos_tol` whose UV and normal agree within
// `attr_tol` (compressed files may reorder and merge vertices), and the surface areas agree.
void expect_same_surface(const Asset& in, const Asset& out, float pos_tol, float attr_tol) {
    ASSERT_EQ(out.mesh.triangle_count(), in.mesh.triangle_count());
    for (size_t i = 0; i < out.mesh.vertex_count(); ++i) {
        size_t best = 0;
        float d = std::numeric_limits<float>::infinity();
        for (size_t j = 0; j < in.mesh.vertex_count(); ++j) {
            const float e = (in.mesh.positions[j] - out.mesh.positions[i]).norm() +
                            (in.mesh.uvs[j] - out.mesh.uvs[i]).norm();
            if (e < d) d = e, best = j;
        }
        ASSERT_LT((in.mesh.positions[best] - out.mesh.positions[i]).norm(), pos_tol) << i;
        ASSERT_LT((in.mesh.uvs[best] - out.mesh.uvs[i]).norm(), attr_tol) << i;
        ASSERT_LT((in.mesh.normals[best] - out.mesh.normals[i]).norm(), attr_tol) << i;
    }
    auto area = [](const Mesh& m) {
        double a = 0.0;
        for (const Vec3i& t : m.triangles)
            a += 0.5 * (m.positions[t[1]] - m.positions[t[0]])
                           .cross(m.positions[t[2]] - m.positions[t[0]])
                           .norm();
        return a;
    };
    EXPECT_NEAR(area(out.mesh), area(in.mesh), 1e-4 * area(in.mesh));
    EXPECT_FALSE(out.report.generated_normals || out.report.generated_uvs ||
                 out.report.generated_tangents);
    EXPECT_EQ(out.material.mfp_mm, in.material.mfp_mm);
    ASSERT_TRUE(out.albedo_map.has_value());
    EXPECT_EQ(out.albedo_map->width, in.albedo_map->width);
}

TEST(GltfRoundTrip, DracoCompressedGlbReadsBackAsTheSameSurface) {
    // KHR_draco_mesh_compression, the common form of .glb on the web. Draco quantises
    // positions to 16 bits of the bounds (3 um here), normals to 12 and UVs to 14 bits.
    const fs::path dir = test::temp_dir();
    const Asset in = textured_sphere();
    write_gltf(dir / "draco.glb", in, {.draco = true});
    const std::vector<uint8_t> bytes = read_file_bytes(dir / "draco.glb");
    EXPECT_NE(std::string(bytes.begin(), bytes.end()).find("KHR_draco_mesh_compression"),
              std::string::npos);
    const Asset out = load_asset(dir / "draco.glb");
    expect_same_surface(in, out, 1e-5f, 5e-3f);
    EXPECT_EQ(out.material.type, "jade");
    // The geometry is what got smaller: the same mesh without textures, plain vs Draco.
    Asset bare;
    bare.mesh = make_icosphere(0.1f, 4);
    write_gltf(dir / "plain.glb", bare);
    write_gltf(dir / "bare_draco.glb", bare, {.draco = true});
    EXPECT_LT(fs::file_size(dir / "bare_draco.glb") * 4, fs::file_size(dir / "plain.glb"));
    EXPECT_EQ(load_asset(dir / "bare_draco.glb").mesh.triangle_count(), bare.mesh.triangle_count());
}

TEST(GltfRoundTrip, QuantizedAttributesAreDequantizedByTheNodeTransform) {
    // KHR_mesh_quantization (gltfpack's output): unsigned-short positions scaled back by the
    // node, normalized-byte normals and tangents, normalized-short UVs.
    const fs::path dir = test::temp_dir();
    const Asset in = textured_sphere();
    write_gltf(dir / "q.gltf", in, {.quantize = true});
    const json j = json::parse(read_file_text(dir / "q.gltf"));
    const int pos = j["meshes"][0]["primitives"][0]["attributes"]["POSITION"];
    EXPECT_EQ(j["accessors"][pos]["componentType"], 5123);
    EXPECT_TRUE(j["nodes"][0].contains("scale"));
    const Asset out = load_asset(dir / "q.gltf");
    ASSERT_EQ(out.mesh.vertex_count(), in.mesh.vertex_count());
    for (size_t i = 0; i < in.mesh.vertex_count(); ++i) {
        ASSERT_LT((out.mesh.positions[i] - in.mesh.positions[i]).norm(), 5e-6f) << i;
        ASSERT_LT((out.mesh.uvs[i] - in.mesh.uvs[i]).norm(), 5e-5f) << i;
        ASSERT_LT((out.mesh.normals[i] - in.mesh.normals[i]).norm(), 2e-2f) << i;
        ASSERT_LT((out.mesh.tangents[i].head<3>() - in.mesh.tangents[i].head<3>()).norm(), 2e-2f)
            << i;
        ASSERT_EQ(out.mesh.tangents[i].w(), in.mesh.tangents[i].w()) << i;
    }
    EXPECT_EQ(out.report.turned_components, 0);
}

TEST(GltfLoad, TextureTransformMovesTheUvs) {
    // KHR_texture_transform: uv' = T(offset) R(rotation) S(scale) uv, applied once to the UVs
    // so every texture lookup and every UV-space cache agrees.
    const fs::path dir = test::temp_dir();
    const Asset in = textured_sphere();
    write_gltf(dir / "t.gltf", in);
    const double r = 0.3;
    auto transform = json{{"offset", {0.25, 0.5}}, {"rotation", r}, {"scale", {2.0, 3.0}}};
    edit_gltf(dir / "t.gltf", [&](json& j) {
        j["extensionsUsed"] = {"KHR_texture_transform"};
        j["extensionsRequired"] = {"KHR_texture_transform"};
        for (const char* slot : {"baseColorTexture", "metallicRoughnessTexture"})
            j["materials"][0]["pbrMetallicRoughness"][slot]["extensions"] = {
                {"KHR_texture_transform", transform}};
        j["materials"][0]["normalTexture"]["extensions"] = {{"KHR_texture_transform", transform}};
    });
    const Asset out = load_asset(dir / "t.gltf");
    ASSERT_EQ(out.mesh.vertex_count(), in.mesh.vertex_count());
    for (size_t i = 0; i < in.mesh.vertex_count(); ++i) {
        const Vec2f uv = in.mesh.uvs[i];
        const float su = 2.0f * uv.x(), sv = 3.0f * uv.y();
        const Vec2f want(float(std::cos(r) * su + std::sin(r) * sv + 0.25),
                         float(-std::sin(r) * su + std::cos(r) * sv + 0.5));
        ASSERT_LT((out.mesh.uvs[i] - want).norm(), 1e-5f) << i;
    }
    // A malformed transform names its field.
    edit_gltf(dir / "t.gltf", [&](json& j) {
        j["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]
         ["KHR_texture_transform"]["scale"] = "big";
    });
    EXPECT_CONTAINS(error_of([&] { load_asset(dir / "t.gltf"); }),
                    "baseColorTexture.extensions.KHR_texture_transform.scale");
}

TEST(LoadAsset, UnitsScaleToMetresAndImplausibleSizesWarn) {
    const fs::path dir = test::temp_dir();
    Asset head;
    head.mesh = make_icosphere(12.0f, 2);  // a 24 cm head written in centimetres
    write_gltf(dir / "cm.glb", head);
    const Asset as_m = load_asset(dir / "cm.glb");
    ASSERT_FALSE(as_m.report.warnings.empty());
    EXPECT_CONTAINS(as_m.report.warnings.back(), "probably cm");
    const Asset as_cm = load_asset(dir / "cm.glb", {.units = LengthUnit::Centimeter});
    EXPECT_NEAR(as_cm.bounds().sizes().maxCoeff(), 0.24f, 1e-3f);
    for (const std::string& w : as_cm.report.warnings) EXPECT_EQ(w.find("m across"), w.npos);
    EXPECT_EQ(parse_length_unit("inches", "u"), LengthUnit::Inch);
    EXPECT_CONTAINS(error_of([] { parse_length_unit("feet", "scene.json:asset.units"); }),
                    "scene.json:asset.units: expected a length unit m, cm, mm or in, got 'feet'");
}

TEST(GltfLoad, AppliesNodeTransformsAndMergesPrimitives) {
    const fs::path dir = test::temp_dir();
    Asset in;
    in.mesh = make_icosphere(0.1f, 1);
    write_gltf(dir / "two.gltf", in);
    // Node 0: translated +1 in x. Node 1: the same mesh mirrored in x (scale -1) under a parent
    // translated -1: a negative-determinant transform must flip the winding.
    edit_gltf(dir / "two.gltf", [](json& j) {
        j["nodes"] = json::array({json{{"mesh", 0}, {"translation", {1.0, 0.0, 0.0}}},
                                  json{{"children", {2}}, {"translation", {-1.0, 0.0, 0.0}}},
                                  json{{"mesh", 0}, {"scale", {-1.0, 1.0, 1.0}}}});
        j["scenes"][0]["nodes"] = {0, 1};
    });
    const Asset out = load_asset(dir / "two.gltf");
    const size_t n = in.mesh.vertex_count();
    ASSERT_EQ(out.mesh.vertex_count(), 2 * n);
    ASSERT_EQ(out.mesh.triangle_count(), 2 * in.mesh.triangle_count());
    for (size_t i = 0; i < n; ++i) {
        const Vec3f& p = in.mesh.positions[i];
        EXPECT_LT((out.mesh.positions[i] - (p + Vec3f(1, 0, 0))).norm(), kFloatTol);
        EXPECT_LT((out.mesh.positions[n + i] - Vec3f(-p.x() - 1.0f, p.y(), p.z())).norm(),
                  kFloatTol);
        EXPECT_LT((out.mesh.normals[n + i] -
                   Vec3f(-in.mesh.normals[i].x(), in.mesh.normals[i].y(), in.mesh.normals[i].z()))
                      .norm(),
                  kFloatTol);
    }
    // Both copies still wind counter-clockwise seen from outside.
    for (const Vec3i& t : out.mesh.triangles) {
        const Vec3f& p0 = out.mesh.positions[t[0]];
        const Vec3f centre(p0.x() > 0 ? 1.0f : -1.0f, 0.0f, 0.0f);
        const Vec3f ng = (out.mesh.positions[t[1]] - p0).cross(out.mesh.positions[t[2]] - p0);
        EXPECT_GT(ng.dot(p0 - centre), 0.0f);
    }
    EXPECT_TRUE(out.is_closed());
}

TEST(GltfLoad, MissingAttributesAreGeneratedWithReport) {
    const fs::path dir = test::temp_dir();
    Asset in;
    in.mesh = make_icosphere(0.1f, 3);
    in.mesh.normals.clear();
    in.mesh.uvs.clear();
    in.mesh.tangents.clear();
    write_gltf(dir / "bare.glb", in);
    const Asset out = load_asset(dir / "bare.glb");
    EXPECT_TRUE(out.report.generated_normals);
    EXPECT_TRUE(out.report.generated_uvs);
    EXPECT_TRUE(out.report.generated_tangents);
    EXPECT_FALSE(out.report.warnings.empty());
    // Smooth area-weighted normals of a fine sphere are nearly radial (facets ~ 7.5 degrees
    // across; the average of a symmetric fan is within ~0.5 degree of the true normal).
    for (size_t i = 0; i < out.mesh.vertex_count(); ++i)
        EXPECT_GT(out.mesh.normals[i].dot(out.mesh.positions[i].normalized()), 0.9995f);
    // Spherical UVs about the centre are the equirect mapping of the direction.
    for (size_t i = 0; i < out.mesh.vertex_count(); ++i) {
        const Vec2f e = direction_to_equirect(out.mesh.positions[i].normalized());
        EXPECT_LT((out.mesh.uvs[i] - e).norm(), 1e-5f);
    }
}

using test::base64;

TEST(GltfLoad, HandWrittenGltfWithDataUrisSmallIndicesAndNormalizedUvs) {
    // Written by hand (not by write_gltf): data-URI buffer and image, uint16 indices,
    // normalized uint8 UVs, no normals, a LINES primitive to skip, no lsf extras.
    const fs::path dir = test::temp_dir();
    std::vector<uint8_t> bin;
    auto put = [&](const void* p, size_t n) {
        const auto* b = static_cast<const uint8_t*>(p);
        bin.insert(bin.end(), b, b + n);
        while (bin.size() % 4) bin.push_back(0);
    };
    const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint8_t uv[6] = {0, 255, 255, 255, 0, 0};
    const uint16_t idx[3] = {0, 1, 2};
    put(pos, sizeof pos);  // offset 0, 36 bytes
    put(uv, sizeof uv);    // offset 36, 6 bytes
    put(idx, sizeof idx);  // offset 44, 6 bytes
    Image tex = Image::rgb(2, 1);
    tex.set_rgb(0, 0, Vec3f(0.2f, 0.5f, 1.0f));
    write_png(dir / "t.png", tex);
    const json j = {
        {"asset", {{"version", "2.0"}}},
        {"buffers",
         json::array({{{"byteLength", bin.size()},
                       {"uri", "data:application/octet-stream;base64," + base64(bin)}}})},
        {"bufferViews", json::array({{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 36}},
                                     {{"buffer", 0}, {"byteOffset", 36}, {"byteLength", 6}},
                                     {{"buffer", 0}, {"byteOffset", 44}, {"byteLength", 6}}})},
        {"accessors",
         json::array(
             {{{"bufferView", 0},
               {"componentType", 5126},
               {"count", 3},
               {"type", "VEC3"},
               {"min", {0, 0, 0}},
               {"max", {1, 1, 0}}},
              {{"bufferView", 1},
               {"componentType", 5121},
               {"normalized", true},
               {"count", 3},
               {"type", "VEC2"}},
              {{"bufferView", 2}, {"componentType", 5123}, {"count", 3}, {"type", "SCALAR"}}})},
        {"meshes",
         json::array(
             {{{"primitives", json::array({{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 1}}},
                                            {"indices", 2},
                                            {"material", 0}},
                                           {{"attributes", {{"POSITION", 0}}}, {"mode", 1}}})}}})},
        {"materials", json::array({{{"pbrMetallicRoughness",
                                     {{"baseColorTexture", {{"index", 0}}},
                                      {"baseColorFactor", {0.5, 0.25, 1.0, 1.0}},
                                      {"roughnessFactor", 0.7}}}}})},
        {"textures", json::array({{{"source", 0}}})},
        {"images", json::array({{{"uri", "data:image/png;base64," +
                                             base64(read_file_bytes(dir / "t.png"))}}})},
        {"nodes", json::array({{{"mesh", 0}}})},
        {"scenes", json::array({{{"nodes", {0}}}})},
        {"scene", 0}};
    write_text(dir / "hand.gltf", j.dump());
    const Asset a = load_asset(dir / "hand.gltf");
    ASSERT_EQ(a.mesh.vertex_count(), 3u);
    ASSERT_EQ(a.mesh.triangle_count(), 1u);  // the LINES primitive is skipped
    EXPECT_EQ(a.mesh.uvs[0], Vec2f(0, 1));
    EXPECT_EQ(a.mesh.uvs[1], Vec2f(1, 1));
    EXPECT_EQ(a.mesh.uvs[2], Vec2f(0, 0));
    EXPECT_TRUE(a.report.generated_normals);
    EXPECT_LT((a.mesh.normals[0] - Vec3f(0, 0, 1)).norm(), kFloatTol);
    EXPECT_EQ(a.material.type, "skin");  // no extras: lsf defaults
    EXPECT_EQ(a.material.albedo, Vec3f(0.5f, 0.25f, 1.0f));
    EXPECT_FLOAT_EQ(a.material.roughness, 0.7f);
    ASSERT_TRUE(a.albedo_map);
    EXPECT_NEAR(srgb_encode(a.albedo_map->rgb_at(0, 0).x()), srgb_encode(0.2f), kQuantTol);
    EXPECT_NEAR(a.albedo_map->rgb_at(0, 0).z(), 1.0f, kQuantTol);
}

TEST(GltfLoad, MissingTextureFileNamesGltfAndUri) {
    const fs::path dir = test::temp_dir();
    write_gltf(dir / "head.gltf", textured_sphere());
    fs::remove(dir / "head_normal.png");
    const std::string msg = error_of([&] { load_asset(dir / "head.gltf"); });
    EXPECT_CONTAINS(msg, "head.gltf");
    EXPECT_CONTAINS(msg, "head_normal.png");
    EXPECT_CONTAINS(msg, "not found");
}

TEST(GltfLoad, NanVertexIsRemovedWithItsTrianglesAndNamed) {
    const fs::path dir = test::temp_dir();
    Asset in;
    in.mesh = make_slab(Vec3f(1, 1, 1));
    write_gltf(dir / "nan.gltf", in);
    // Vertex 3's x: positions are the first view of the .bin, 12 bytes per vertex.
    std::vector<uint8_t> bin = read_file_bytes(dir / "nan.bin");
    const float nan = std::nanf("");
    std::memcpy(bin.data() + 3 * 12, &nan, 4);
    atomic_write_bytes(dir / "nan.bin", bin.data(), bin.size());
    const Asset a = load_asset(dir / "nan.gltf");
    EXPECT_EQ(a.report.removed_nonfinite_vertices, 1);
    EXPECT_GT(a.report.dropped_nonfinite_triangles, 0);
    EXPECT_EQ(a.mesh.triangle_count() + size_t(a.report.dropped_nonfinite_triangles),
              in.mesh.triangle_count());
    EXPECT_EQ(a.mesh.vertex_count(), in.mesh.vertex_count() - 1);
    for (const Vec3f& p : a.mesh.positions) ASSERT_TRUE(p.allFinite());
    EXPECT_FALSE(a.is_closed());  // the hole
    bool named = false;
    for (const std::string& w : a.report.warnings) named |= w.find("vertex 3, NaN") != w.npos;
    EXPECT_TRUE(named);
}

TEST(GltfLoad, IndexOutOfRangeNamesFileAndTriangle) {
    const fs::path dir = test::temp_dir();
    Asset in;
    in.mesh = make_slab(Vec3f(1, 1, 1));
    write_gltf(dir / "x.gltf", in);
    const json j = json::parse(read_file_text(dir / "x.gltf"));
    const int accessor = j["meshes"][0]["primitives"][0]["indices"];
    const int view = j["accessors"][accessor]["bufferView"];
    const size_t offset = j["bufferViews"][view]["byteOffset"];
    std::vector<uint8_t> bin = read_file_bytes(dir / "x.bin");
    const uint32_t bad = 9001;
    std::memcpy(bin.data() + offset + (5 * 3 + 1) * 4, &bad, 4);  // triangle 5, corner 1
    atomic_write_bytes(dir / "x.bin", bin.data(), bin.size());
    const std::string msg = error_of([&] { load_asset(dir / "x.gltf"); });
    EXPECT_CONTAINS(msg, "x.gltf");
    EXPECT_CONTAINS(msg, "triangle 5: index 9001 out of range (24 vertices)");
}

TEST(GltfLoad, InvalidLsfMaterialNamesTheField) {
    const fs::path dir = test::temp_dir();
    Asset in;
    in.mesh = make_slab(Vec3f(1, 1, 1));
    write_gltf(dir / "m.gltf", in);
    edit_gltf(dir / "m.gltf", [](json& j) {
        j["materials"][0]["extras"]["lsf"]["mfp_mm"] = {1.0, -2.0, 3.0};
    });
    std::string msg = error_of([&] { load_asset(dir / "m.gltf"); });
    EXPECT_CONTAINS(msg, "m.gltf:materials[0].extras.lsf.mfp_mm");
    EXPECT_CONTAINS(msg, "positive");
    edit_gltf(dir / "m.gltf", [](json& j) {
        j["materials"][0]["extras"]["lsf"]["mfp_mm"] = {1.0, 2.0, 3.0};
        j["materials"][0]["extras"]["lsf"]["type"] = "velvet";
    });
    msg = error_of([&] { load_asset(dir / "m.gltf"); });
    EXPECT_CONTAINS(msg, "extras.lsf.type");
    EXPECT_CONTAINS(msg, "velvet");
}

TEST(GltfLoad, UnsupportedRequiredExtensionIsAnError) {
    const fs::path dir = test::temp_dir();
    Asset in;
    in.mesh = make_slab(Vec3f(1, 1, 1));
    write_gltf(dir / "e.gltf", in);
    edit_gltf(dir / "e.gltf", [](json& j) {
        j["extensionsUsed"] = {"EXT_meshopt_compression"};
        j["extensionsRequired"] = {"EXT_meshopt_compression"};
    });
    const std::string msg = error_of([&] { load_asset(dir / "e.gltf"); });
    EXPECT_CONTAINS(msg, "e.gltf:extensionsRequired");
    EXPECT_CONTAINS(msg, "EXT_meshopt_compression is not supported");
}

TEST(GltfLoad, TruncatedGlbIsAnError) {
    const fs::path dir = test::temp_dir();
    write_gltf(dir / "t.glb", textured_sphere());
    std::vector<uint8_t> bytes = read_file_bytes(dir / "t.glb");
    bytes.resize(bytes.size() / 2);
    atomic_write_bytes(dir / "t.glb", bytes.data(), bytes.size());
    EXPECT_CONTAINS(error_of([&] { load_asset(dir / "t.glb"); }), "t.glb");
}

// Sizes an untrusted file gives are checked without overflow (core/limits.h): a bufferView
// whose offset + length wraps around to a small number used to pass, and the accessor then
// read 2^63 bytes past its buffer.
TEST(GltfLoad, HugeOffsetsAndCountsAreRejectedNotWrapped) {
    const fs::path dir = test::temp_dir();
    const fs::path w = slab_gltf(dir, "w.gltf");
    const json j = json::parse(read_file_text(w));
    const int accessor = j["meshes"][0]["primitives"][0]["attributes"]["POSITION"];
    const int view = j["accessors"][accessor]["bufferView"];
    edit_gltf(w, [&](json& g) {
        g["bufferViews"][view]["byteOffset"] = uint64_t(1) << 63;
        g["bufferViews"][view]["byteLength"] = uint64_t(1) << 63;
    });
    EXPECT_CONTAINS(error_of([&] { load_asset(w); }), "w.gltf");
    const fs::path c = slab_gltf(dir, "c.gltf");
    edit_gltf(c, [&](json& g) { g["accessors"][accessor]["count"] = 1u << 30; });
    EXPECT_CONTAINS(error_of([&] { load_asset(c); }), "exceed the limit");
}

// A node listed twice (as a DAG: each node's children [n+1, n+1]) was walked 2^depth times, and
// a long chain recursed once per node: both hung or overflowed the stack on a small file.
TEST(GltfLoad, NodesReachedTwiceAreAnError) {
    const fs::path dir = test::temp_dir();
    // `count` nodes, node n with children(n), then one holding the mesh; the scene's root: 0.
    auto nodes = [&](const std::string& name, int count, const std::function<json(int)>& children) {
        const fs::path p = slab_gltf(dir, name);
        edit_gltf(p, [&](json& g) {
            g["nodes"] = json::array();
            for (int n = 0; n < count; ++n) g["nodes"].push_back({{"children", children(n)}});
            g["nodes"].push_back({{"mesh", 0}});
            g["scenes"] = json::array({{{"nodes", {0}}}});
        });
        return p;
    };
    const fs::path dag = nodes("dag.gltf", 60, [](int n) { return json{n + 1, n + 1}; });
    EXPECT_CONTAINS(error_of([&] { load_asset(dag); }), "node 1 is reached twice");
    const fs::path chain = nodes("chain.gltf", 20000, [](int n) { return json{n + 1}; });
    EXPECT_EQ(load_asset(chain).mesh.triangle_count(), 12u);
}

// tinygltf passes an image's bufferView to lsf's image callback without checking it against its
// buffer: a heap overflow when the view reached past it (fuzzing,
// tests/fuzz/corpus/gltf/crash-image-bufferview-overflow).
TEST(GltfLoad, ImageBufferViewsPastTheirBufferAreAnError) {
    const fs::path dir = test::temp_dir();
    Asset in = textured_sphere();
    write_gltf(dir / "i.gltf", in);
    edit_gltf(dir / "i.gltf", [](json& g) {
        g["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", 16}, {"byteLength", 1 << 24}});
        g["images"][0] = {{"bufferView", g["bufferViews"].size() - 1}, {"mimeType", "image/png"}};
    });
    EXPECT_CONTAINS(error_of([&] { load_asset(dir / "i.gltf"); }), "exceeds its buffer");
    fs::copy_file(
        fs::path(LSF_SOURCE_DIR) / "tests/fuzz/corpus/gltf/crash-image-bufferview-overflow",
        dir / "crash.glb");
    EXPECT_CONTAINS(error_of([&] { load_asset(dir / "crash.glb"); }), "exceeds its buffer");
}

// tinygltf checks a GLB's BIN chunk against the file without the chunk's 8-byte header, so a chunk
// up to 8 bytes longer than the file was read past its end (fuzzing,
// tests/fuzz/corpus/gltf/crash-glb-bin-chunk-past-end).
TEST(GltfLoad, AGlbChunkPastTheFileIsAnError) {
    const fs::path dir = test::temp_dir();
    write_gltf(dir / "s.glb", textured_sphere());
    std::vector<uint8_t> glb = read_file_bytes(dir / "s.glb");
    uint32_t json_length = 0, bin_length = 0;
    std::memcpy(&json_length, glb.data() + 12, 4);
    std::memcpy(&bin_length, glb.data() + 20 + json_length, 4);
    ASSERT_EQ(20 + json_length + 8 + bin_length, glb.size());
    bin_length += 8;  // what tinygltf let through: the chunk's end 8 bytes past the file's
    std::memcpy(glb.data() + 20 + json_length, &bin_length, 4);
    atomic_write_bytes(dir / "long.glb", glb.data(), glb.size());
    EXPECT_CONTAINS(error_of([&] { load_asset(dir / "long.glb"); }), "past the GLB length");
    fs::copy_file(fs::path(LSF_SOURCE_DIR) / "tests/fuzz/corpus/gltf/crash-glb-bin-chunk-past-end",
                  dir / "crash.glb");
    EXPECT_CONTAINS(error_of([&] { load_asset(dir / "crash.glb"); }), "GLB length");
}

// An OBJ saved as UTF-16 (assimp-testmodels' box_UTF16BE.obj, the UTF-8 box.obj re-encoded) is
// the same mesh: read_file_text decodes it before tinyobjloader parses (it found no faces).
TEST(ObjLoad, AUtf16FileIsTheSameMeshAsItsUtf8Twin) {
    const fs::path dir = "/usr/share/assimp/models/OBJ";
    if (!fs::exists(dir / "box_UTF16BE.obj")) GTEST_SKIP() << "Debian's assimp-testmodels missing";
    const Asset utf16 = load_asset(dir / "box_UTF16BE.obj"), utf8 = load_asset(dir / "box.obj");
    ASSERT_EQ(utf16.mesh.triangles.size(), 12u);
    EXPECT_EQ(utf16.mesh.triangles, utf8.mesh.triangles);
    EXPECT_EQ(utf16.mesh.positions, utf8.mesh.positions);
}

// The three triangle topologies of glTF 2.0, in files from outside lsf (the glTF-Asset-Generator
// set of Debian's assimp-testmodels, which scripts/setup.sh installs): the same quad as a list, a
// strip and a fan, with and without indices. The strip and the list split the quad alike; the fan
// along the other diagonal. Each must be the list's surface with the list's winding: the same
// oriented area sum_t (p1 - p0) x (p2 - p0) / 2, read raw (detail::load_gltf: finalize_mesh
// would make a flipped winding consistent again and hide it).
TEST(GltfLoad, TriangleStripsAndFansAreReadAsTheirTriangles) {
    const fs::path dir = "/usr/share/assimp/models/glTF2/glTF-Asset-Generator/Mesh_PrimitiveMode";
    if (!fs::exists(dir)) GTEST_SKIP() << dir << " is missing (Debian's assimp-testmodels)";
    const auto oriented_area = [](const Mesh& m) {
        Vec3d a = Vec3d::Zero();
        for (const Vec3i& t : m.triangles) {
            const Vec3d p0 = m.positions[size_t(t[0])].cast<double>();
            a += 0.5 * (m.positions[size_t(t[1])].cast<double>() - p0)
                           .cross(m.positions[size_t(t[2])].cast<double>() - p0);
        }
        return a;
    };
    const Asset list = detail::load_gltf(dir / "Mesh_PrimitiveMode_06.gltf");  // no indices
    const Asset indexed = detail::load_gltf(dir / "Mesh_PrimitiveMode_13.gltf");
    const Vec3d want = oriented_area(list.mesh);
    ASSERT_GT(want.norm(), 0.5);  // the generator's unit quad
    ASSERT_NEAR((oriented_area(indexed.mesh) - want).norm(), 0.0, 1e-6);
    for (const char* name : {"04", "05", "11", "12"}) {  // strip, fan; without, with indices
        const Asset a =
            detail::load_gltf(dir / (std::string("Mesh_PrimitiveMode_") + name + ".gltf"));
        EXPECT_EQ(a.mesh.triangles.size(), 2u) << name;
        EXPECT_NEAR((oriented_area(a.mesh) - want).norm(), 0.0, 1e-6) << name;
    }
    // Points and lines have no surface: refused by name.
    EXPECT_CONTAINS(error_of([&] { load_asset(dir / "Mesh_PrimitiveMode_01.gltf"); }),
                    "no triangle primitives (1 non-triangle primitives skipped)");
}

// glTF 1.0 (Debian's assimp-testmodels hold both forms) is another format: the error says so
// rather than what tinygltf or the GLB layout check trip on first.
TEST(GltfLoad, AGltf1FileIsNamedAsSuch) {
    const fs::path dir = test::temp_dir();
    const std::string v1 = R"({"asset": {"version": "1.0"}, "accessors": {"a": {"count": 3}}})";
    const std::string none = R"({"accessors": {"a": {"count": 3}}, "scene": "defaultScene"})";
    atomic_write_bytes(dir / "v1.gltf", v1.data(), v1.size());
    atomic_write_bytes(dir / "none.gltf", none.data(), none.size());
    std::string msg = error_of([&] { load_asset(dir / "v1.gltf"); });
    EXPECT_CONTAINS(msg, "v1.gltf");
    EXPECT_CONTAINS(msg, "asset.version: \"1.0\"; lsf reads glTF 2.0");
    msg = error_of([&] { load_asset(dir / "none.gltf"); });
    EXPECT_CONTAINS(msg, "asset.version: missing");
    EXPECT_CONTAINS(msg, "glTF 1.0");
    // KHR_binary_glTF: magic, version 1, length, content length, content format 0, JSON.
    std::vector<uint8_t> glb = {'g', 'l', 'T', 'F', 1, 0, 0, 0};
    const uint32_t length = uint32_t(20 + v1.size() + 33), content = uint32_t(v1.size());
    for (uint32_t x : {length, content, 0u})
        for (int b = 0; b < 4; ++b) glb.push_back(uint8_t(x >> (8 * b)));
    glb.insert(glb.end(), v1.begin(), v1.end());
    atomic_write_bytes(dir / "v1.glb", glb.data(), glb.size());
    msg = error_of([&] { load_asset(dir / "v1.glb"); });
    EXPECT_CONTAINS(msg, "v1.glb");
    EXPECT_CONTAINS(msg, "GLB version 1: lsf reads glTF 2.0");
    // A glTF 2.0 file that tinygltf refuses for another reason keeps tinygltf's message.
    const std::string bad =
        R"({"asset": {"version": "2.0"}, "buffers": [{"byteLength": 8, "uri": "gone.bin"}]})";
    atomic_write_bytes(dir / "bad.gltf", bad.data(), bad.size());
    msg = error_of([&] { load_asset(dir / "bad.gltf"); });
    EXPECT_CONTAINS(msg, "cannot parse glTF");
}

// tinygltf converts extras recursively: deep nesting is refused before it parses.
TEST(GltfLoad, DeeplyNestedJsonIsAnError) {
    const fs::path dir = test::temp_dir();
    const fs::path deep = slab_gltf(dir, "deep.gltf");
    std::string text = read_file_text(deep);
    text.insert(text.rfind('}'),
                ",\"extras\": " + std::string(100000, '[') + std::string(100000, ']'));
    write_text(deep, text);
    EXPECT_CONTAINS(error_of([&] { load_asset(deep); }), "nested deeper than");
}

// tinygltf's Draco decoder dereferenced a missing Draco attribute and indexed the file's
// bufferView unchecked; lsf decodes Draco itself and names both.
TEST(GltfLoad, BadDracoReferencesAreNamed) {
    const fs::path dir = test::temp_dir();
    write_gltf(dir / "d.gltf", textured_sphere(), {.draco = true});
    const json j = json::parse(read_file_text(dir / "d.gltf"));
    auto edit_draco = [&](const std::function<void(json&)>& edit) {
        json g = j;
        edit(g["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]);
        write_text(dir / "d.gltf", g.dump());
        return error_of([&] { load_asset(dir / "d.gltf"); });
    };
    EXPECT_CONTAINS(edit_draco([](json& e) { e["attributes"]["POSITION"] = 99; }),
                    "the Draco mesh has no attribute 99");
    EXPECT_CONTAINS(edit_draco([](json& e) { e["bufferView"] = 99; }),
                    "bufferView 99 does not exist");
    EXPECT_CONTAINS(edit_draco([](json& e) { e["attributes"]["POSITION"] = "a"; }),
                    "attributes.POSITION");
}

TEST(ImageLoad, TruncatedExrIsAnErrorNamingTheFile) {
    const fs::path dir = test::temp_dir();
    write_exr(dir / "env.exr", pattern(64, 32, 3));
    std::vector<uint8_t> bytes = read_file_bytes(dir / "env.exr");
    ASSERT_GT(bytes.size(), 400u);
    bytes.resize(bytes.size() - 300);
    atomic_write_bytes(dir / "env.exr", bytes.data(), bytes.size());
    EXPECT_CONTAINS(error_of([&] { load_image(dir / "env.exr"); }), "env.exr");
}

TEST(ObjLoad, DeindexesCornersFlipsVAndLoadsMapKd) {
    const fs::path dir = test::temp_dir();
    Image tex = pattern(4, 4, 5);
    write_png(dir / "skin.png", tex);
    write_text(dir / "quad.mtl", "newmtl skin\nKd 0.5 0.25 1.0\nmap_Kd skin.png\n");
    // A quad (fan-triangulated) and a triangle sharing positions but with other UVs.
    write_text(dir / "quad.obj",
               "mtllib quad.mtl\n"
               "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
               "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\n"
               "vn 0 0 1\n"
               "usemtl skin\n"
               "f 1/1/1 2/2/1 3/3/1 4/4/1\n"
               "f 1/5/1 2/2/1 3/3/1\n");
    const Asset a = load_asset(dir / "quad.obj");
    // Unique (v, vt, vn): 4 from the quad + (1, 5, 1) from the triangle.
    EXPECT_EQ(a.mesh.vertex_count(), 5u);
    EXPECT_EQ(a.mesh.triangle_count(), 3u);
    EXPECT_FALSE(a.report.generated_normals);
    EXPECT_FALSE(a.report.generated_uvs);
    for (size_t i = 0; i < a.mesh.vertex_count(); ++i) {
        const Vec3f& p = a.mesh.positions[i];
        if (a.mesh.uvs[i] == Vec2f(0.5f, 0.5f)) continue;
        // OBJ vt (x, y) with y up -> glTF (u, 1 - v).
        EXPECT_EQ(a.mesh.uvs[i], Vec2f(p.x(), 1.0f - p.y())) << "vertex " << i;
        EXPECT_EQ(a.mesh.normals[i], Vec3f(0, 0, 1));
    }
    EXPECT_EQ(a.material.albedo, Vec3f(0.5f, 0.25f, 1.0f));
    ASSERT_TRUE(a.albedo_map);
    EXPECT_EQ(a.albedo_map->width, 4);
    EXPECT_NEAR(srgb_encode(a.albedo_map->pixels[5]), srgb_encode(tex.pixels[5]), kQuantTol);
}

TEST(ObjLoad, BadIndicesAndMissingTextureAreNamed) {
    const fs::path dir = test::temp_dir();
    write_text(dir / "head.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9001\n");
    std::string msg = error_of([&] { load_asset(dir / "head.obj"); });
    EXPECT_CONTAINS(msg, "head.obj");
    EXPECT_CONTAINS(msg, "9001 out of range (3 vertices)");
    write_text(dir / "m.mtl", "newmtl a\nmap_Kd gone.png\n");
    write_text(dir / "tex.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n");
    msg = error_of([&] { load_asset(dir / "tex.obj"); });
    EXPECT_CONTAINS(msg, "tex.obj");
    EXPECT_CONTAINS(msg, "gone.png");
}

// mtllib may name anything: tinyobjloader's own reader blocked on a FIFO (or read a device
// forever); lsf reads material files as regular files only and warns about the rest.
TEST(ObjLoad, MaterialFilesThatAreNotFilesAreSkipped) {
    const fs::path dir = test::temp_dir();
    ASSERT_EQ(::mkfifo((dir / "fifo.mtl").c_str(), 0600), 0);
    fs::create_directories(dir / "folder.mtl");
    write_text(dir / "m.obj", "mtllib fifo.mtl folder.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const Asset a = load_asset(dir / "m.obj");
    EXPECT_EQ(a.mesh.triangle_count(), 1u);
    EXPECT_EQ(a.material.albedo, Material().albedo);
}

TEST(OffLoad, ReadsPolygonsAndComments) {
    const fs::path dir = test::temp_dir();
    // A unit cube: 8 vertices, 6 quads -> 12 triangles, closed.
    write_text(dir / "cube.off",
               "OFF\n# a cube\n8 6 12\n"
               "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
               "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 2 3 7 6\n4 1 2 6 5\n4 0 4 7 3  # left\n");
    const Asset a = load_asset(dir / "cube.off");
    EXPECT_EQ(a.mesh.vertex_count(), 8u);
    EXPECT_EQ(a.mesh.triangle_count(), 12u);
    EXPECT_TRUE(a.is_closed());
    EXPECT_EQ(a.report.non_manifold_edges, 0);
    EXPECT_TRUE(a.report.generated_normals);
    // Outward winding: generated normals point away from the centre.
    for (size_t i = 0; i < 8; ++i)
        EXPECT_GT(a.mesh.normals[i].dot(a.mesh.positions[i] - Vec3f::Constant(0.5f)), 0.0f);
}

TEST(OffLoad, MalformedFilesNameTheLine) {
    const fs::path dir = test::temp_dir();
    write_text(dir / "trunc.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n");
    std::string msg = error_of([&] { load_asset(dir / "trunc.off"); });
    EXPECT_CONTAINS(msg, "trunc.off:");
    EXPECT_CONTAINS(msg, "expected 4 vertices, found 2");
    write_text(dir / "bad.off", "OFF\n3 1 0\n0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n");
    msg = error_of([&] { load_asset(dir / "bad.off"); });
    EXPECT_CONTAINS(msg, "bad.off:4");
    EXPECT_CONTAINS(msg, "'x' is not a number");
    write_text(dir / "idx.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
    msg = error_of([&] { load_asset(dir / "idx.off"); });
    EXPECT_CONTAINS(msg, "idx.off:6");
    EXPECT_CONTAINS(msg, "index 7 out of range (3 vertices)");
    write_text(dir / "nan.off", "OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n");
    msg = error_of([&] { load_asset(dir / "nan.off"); });
    EXPECT_CONTAINS(msg, "nan.off");  // its only triangle used the NaN vertex
    EXPECT_CONTAINS(msg, "no triangles left");
    EXPECT_CONTAINS(msg, "first: vertex 1, NaN");
    write_text(dir / "hdr.off", "PLY\n3 1 0\n");
    EXPECT_CONTAINS(error_of([&] { load_asset(dir / "hdr.off"); }), "hdr.off:1");
}

// A 20-byte OFF that claims a billion vertices used to reserve 12 GB before reading one; the
// caps reject it, and below them what is reserved is what the file's bytes can hold.
TEST(OffLoad, CountsBeyondTheCapsOrTheFileAllocateNothing) {
    const fs::path dir = test::temp_dir();
    write_text(dir / "big.off", "OFF\n1000000000 1 0\n0 0 0\n");
    EXPECT_CONTAINS(error_of([&] { load_asset(dir / "big.off"); }), "exceed the limits");
    write_text(dir / "long.off", "OFF\n30000000 60000000 0\n0 0 0\n");
    EXPECT_CONTAINS(error_of([&] { load_asset(dir / "long.off"); }),
                    "expected 30000000 vertices, found 1");
}

TEST(LoadAsset, RejectsUnknownExtensionAndMissingFile) {
    const fs::path dir = test::temp_dir();
    EXPECT_CONTAINS(error_of([&] { load_asset(dir / "nope.glb"); }), "nope.glb");
    write_text(dir / "mesh.stl", "solid");
    EXPECT_CONTAINS(error_of([&] { load_asset(dir / "mesh.stl"); }), "unknown asset extension");
}

// ---- finalize_mesh ----

Mesh two_triangle_quad() {
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    return m;
}

TEST(FinalizeMesh, DropsAndCountsDegenerateTriangles) {
    Mesh m = two_triangle_quad();
    m.positions.push_back({2, 0, 0});  // collinear with 0 and 1
    m.triangles.push_back({0, 1, 4});  // zero area
    m.triangles.push_back({2, 2, 3});  // repeated index
    m.positions.push_back({0, 0, 0});  // duplicate of vertex 0
    m.triangles.push_back({0, 5, 1});  // zero area through a coincident vertex
    AssetReport r;
    finalize_mesh(m, r, "q");
    EXPECT_EQ(r.dropped_degenerate_triangles, 3);
    EXPECT_EQ(m.triangle_count(), 2u);
    EXPECT_EQ(r.open_boundary_edges, 4);  // the quad's outline
    EXPECT_EQ(r.non_manifold_edges, 0);
}

TEST(FinalizeMesh, TurnsAnInsideOutClosedMeshRightSideOut) {
    // The renderers take the wound normal as the outside: an inverted sphere would see every
    // light as occluded. Generated normals must point away from the centre after the fix, and
    // given normals that followed the inverted winding are negated with it.
    for (const bool with_normals : {false, true}) {
        Mesh m = make_icosphere(0.1f, 2);
        m.normals.clear();
        m.uvs.clear();
        m.tangents.clear();
        for (Vec3i& t : m.triangles) std::swap(t[1], t[2]);  // inside out
        if (with_normals)
            for (const Vec3f& p : m.positions) m.normals.push_back(-p.normalized());  // inward too
        AssetReport r;
        finalize_mesh(m, r, "inverted");
        EXPECT_EQ(r.turned_components, 1);
        EXPECT_EQ(r.mended_triangles, 0);
        EXPECT_EQ(r.negated_normals, with_normals ? int64_t(m.positions.size()) : 0);
        for (size_t i = 0; i < m.positions.size(); ++i)
            ASSERT_GT(m.normals[i].dot(m.positions[i]), 0.0f) << "vertex " << i;
        for (const Vec3i& t : m.triangles) {
            const Vec3f ng = (m.positions[t[1]] - m.positions[t[0]])
                                 .cross(m.positions[t[2]] - m.positions[t[0]]);
            ASSERT_GT(ng.dot(m.positions[t[0]] + m.positions[t[1]] + m.positions[t[2]]), 0.0f);
        }
    }
    // A correctly wound sphere is left alone.
    Mesh ok = make_icosphere(0.1f, 2);
    AssetReport r;
    finalize_mesh(ok, r, "ok");
    EXPECT_EQ(r.turned_components, 0);
    EXPECT_EQ(r.components, 1);
}

// Every face of `m` points away from `centre` (the meshes below are star-shaped about it).
void expect_outward(const Mesh& m, const Vec3f& centre, const std::string& what) {
    for (size_t i = 0; i < m.triangles.size(); ++i) {
        const Vec3i& t = m.triangles[i];
        const Vec3f ng =
            (m.positions[t[1]] - m.positions[t[0]]).cross(m.positions[t[2]] - m.positions[t[0]]);
        const Vec3f c = (m.positions[t[0]] + m.positions[t[1]] + m.positions[t[2]]) / 3.0f;
        ASSERT_GT(ng.dot(c - centre), 0.0f) << what << ": triangle " << i;
    }
    for (const Vec3i& t : m.triangles)  // the vertices in use (a cut leaves some unused)
        for (int k = 0; k < 3; ++k)
            ASSERT_GT(m.normals[t[k]].dot(m.positions[t[k]] - centre), 0.0f)
                << what << ": vertex " << t[k];
}

Mesh bare_sphere(const Vec3f& centre) {
    Mesh m = make_icosphere(0.1f, 3);
    for (Vec3f& p : m.positions) p += centre;
    m.normals.clear();
    m.uvs.clear();
    m.tangents.clear();
    return m;
}

TEST(FinalizeMesh, MendsMixedWinding) {
    // Every third triangle wound the other way (a scan merged from patches): each is turned to
    // agree with its neighbours, and the sphere is still outward.
    Mesh m = bare_sphere(Vec3f::Zero());
    int64_t wrong = 0;
    for (size_t i = 0; i < m.triangles.size(); i += 3, ++wrong)
        std::swap(m.triangles[i][1], m.triangles[i][2]);
    AssetReport r;
    finalize_mesh(m, r, "mixed");
    EXPECT_EQ(r.mended_triangles, wrong);
    EXPECT_EQ(r.turned_components, 0);
    EXPECT_EQ(r.components, 1);
    expect_outward(m, Vec3f::Zero(), "mixed");
}

TEST(FinalizeMesh, TurnsAnOpenInsideOutMeshByRayParity) {
    // A head scan's shape: closed but for an open neck, wound clockwise (inside out), with
    // given normals that follow the wrong winding. No signed volume exists; the parity rays
    // must find the outside anyway, and the normals follow.
    for (const bool with_normals : {false, true}) {
        Mesh m = bare_sphere(Vec3f::Zero());
        std::erase_if(m.triangles, [&](const Vec3i& t) {
            return m.positions[t[0]].y() + m.positions[t[1]].y() + m.positions[t[2]].y() <
                   -0.21f;  // the neck: a cap below y = -0.07
        });
        for (Vec3i& t : m.triangles) std::swap(t[1], t[2]);
        if (with_normals)
            for (const Vec3f& p : m.positions) m.normals.push_back(-p.normalized());
        AssetReport r;
        finalize_mesh(m, r, "open neck");
        EXPECT_GT(r.open_boundary_edges, 0);
        EXPECT_EQ(r.turned_components, 1);
        EXPECT_EQ(r.mended_triangles, 0);
        EXPECT_EQ(r.negated_normals > 0, with_normals);
        expect_outward(m, Vec3f::Zero(), "open neck");
    }
}

TEST(FinalizeMesh, OrientsEachComponentOnItsOwn) {
    // Two heads in one file, one wound right and one inside out; and the inverted one stored
    // unwelded (every triangle its own corners, rounded differently in the last bits, as some
    // exporters write them). Welding makes it one closed component, not 320 open ones.
    Mesh a = bare_sphere(Vec3f(-0.5f, 0, 0)), b = bare_sphere(Vec3f(0.5f, 0, 0));
    Mesh m = a;
    for (const Vec3i& t : b.triangles) {
        const int base = int(m.positions.size());
        for (int k = 2; k >= 0; --k) {  // inside out
            Vec3f p = b.positions[t[k]];
            p.x() = std::nextafter(p.x(), k == 1 ? 1.0f : -1.0f);
            m.positions.push_back(p);
        }
        m.triangles.push_back({base, base + 1, base + 2});
    }
    AssetReport r;
    finalize_mesh(m, r, "two heads");
    EXPECT_EQ(r.components, 2);
    EXPECT_EQ(r.open_boundary_edges, 0);
    EXPECT_EQ(r.turned_components, 1);
    Mesh left = m, right = m;
    std::erase_if(left.triangles, [&](const Vec3i& t) { return m.positions[t[0]].x() > 0; });
    std::erase_if(right.triangles, [&](const Vec3i& t) { return m.positions[t[0]].x() < 0; });
    expect_outward(left, Vec3f(-0.5f, 0, 0), "left");
    expect_outward(right, Vec3f(0.5f, 0, 0), "right");
}

// All positions at one point away from the origin: the weld's cells were 1e-30 wide and
// counted from the origin, so the cell index (4e30) overflowed int64 (UBSan, OFF fuzz input).
TEST(FinalizeMesh, AMeshAtOnePointWeldsWithoutOverflow) {
    EXPECT_EQ(detail::weld_positions({Vec3f(4, 1, 0), Vec3f(4, 1, 0)}), (std::vector<int>{0, 0}));
    const fs::path dir = test::temp_dir();
    write_text(dir / "point.off", "OFF 1 0\n4 1 0 1 2 3\n");
    EXPECT_CONTAINS(error_of([&] { load_asset(dir / "point.off"); }), "no triangles left");
}

TEST(FinalizeMesh, ACavityFacesIntoItself) {
    // A hollow shell (a bubble in jade): the inner sphere's outside is the cavity, so its
    // normals point inwards and its signed volume is negative by right. Kept as it is; and an
    // inner sphere wound outward (an exporter's mistake) is turned to face the cavity.
    for (const bool inner_wrong : {false, true}) {
        Mesh m = bare_sphere(Vec3f::Zero());
        Mesh inner = make_icosphere(0.05f, 2);
        const int base = int(m.positions.size());
        for (const Vec3f& p : inner.positions) m.positions.push_back(p);
        for (Vec3i t : inner.triangles) {
            if (!inner_wrong) std::swap(t[1], t[2]);  // facing the centre: right
            m.triangles.push_back(t + Vec3i::Constant(base));
        }
        const size_t outer_triangles = m.triangles.size() - inner.triangles.size();
        AssetReport r;
        finalize_mesh(m, r, "hollow");
        EXPECT_EQ(r.components, 2);
        EXPECT_EQ(r.turned_components, inner_wrong ? 1 : 0);
        EXPECT_EQ(r.cavities, 1);
        for (size_t i = 0; i < m.triangles.size(); ++i) {
            const Vec3i& t = m.triangles[i];
            const Vec3f ng = (m.positions[t[1]] - m.positions[t[0]])
                                 .cross(m.positions[t[2]] - m.positions[t[0]]);
            const float outward = ng.dot(m.positions[t[0]]);
            if (i < outer_triangles)
                ASSERT_GT(outward, 0.0f) << "outer " << i;
            else
                ASSERT_LT(outward, 0.0f) << "inner " << i;
        }
    }
}

TEST(FinalizeMesh, KeepsTheWindingOfMeshesWithoutAnInside) {
    // A sheet and a bowl have no inside: whichever way they came is kept.
    for (const bool flipped : {false, true}) {
        Mesh bowl = bare_sphere(Vec3f::Zero());
        std::erase_if(bowl.triangles, [&](const Vec3i& t) { return bowl.positions[t[0]].y() > 0; });
        if (flipped)
            for (Vec3i& t : bowl.triangles) std::swap(t[1], t[2]);
        auto outward_faces = [](const Mesh& m) {  // faces whose normal points away from 0
            int64_t n = 0;
            for (const Vec3i& t : m.triangles)
                n += (m.positions[t[1]] - m.positions[t[0]])
                         .cross(m.positions[t[2]] - m.positions[t[0]])
                         .dot(m.positions[t[0]]) > 0.0f;
            return n;
        };
        const int64_t before = outward_faces(bowl);
        AssetReport r;
        finalize_mesh(bowl, r, "bowl");
        EXPECT_EQ(r.turned_components, 0) << flipped;
        EXPECT_EQ(outward_faces(bowl), before);
        EXPECT_EQ(before, flipped ? 0 : int64_t(bowl.triangle_count()));
    }
}

TEST(FinalizeMesh, CountsNonManifoldEdgesOnWeldedPositions) {
    Mesh m = two_triangle_quad();
    // A fin on the diagonal 0-2 built from duplicated vertices: welded, the edge has 3 faces.
    m.positions.push_back({0, 0, 0});
    m.positions.push_back({1, 1, 0});
    m.positions.push_back({0.5f, 0.5f, 1});
    m.triangles.push_back({4, 5, 6});
    AssetReport r;
    finalize_mesh(m, r, "fin");
    EXPECT_EQ(r.non_manifold_edges, 1);
    EXPECT_EQ(r.open_boundary_edges, 4 + 2);
}

TEST(FinalizeMesh, ValidationNamesFileAndElement) {
    Mesh m = two_triangle_quad();
    AssetReport r;
    m.triangles[1][2] = 9001;
    EXPECT_CONTAINS(error_of([&] { finalize_mesh(m, r, "x.gltf"); }),
                    "x.gltf: triangle 1: index 9001 out of range (4 vertices)");
    m = two_triangle_quad();
    m.normals.resize(3, Vec3f(0, 0, 1));
    EXPECT_CONTAINS(error_of([&] { finalize_mesh(m, r, "n.obj"); }), "3 normals for 4 vertices");
}

TEST(FinalizeMesh, DegenerateUvsFallBackToOrthonormalTangents) {
    Mesh m = two_triangle_quad();
    m.uvs.assign(4, Vec2f(0.3f, 0.3f));
    AssetReport r;
    finalize_mesh(m, r, "flat");
    ASSERT_EQ(m.tangents.size(), 4u);
    for (size_t i = 0; i < 4; ++i) {
        EXPECT_NEAR(m.tangents[i].head<3>().norm(), 1.0f, kFloatTol);
        EXPECT_NEAR(m.tangents[i].head<3>().dot(m.normals[i]), 0.0f, kFloatTol);
    }
    EXPECT_FALSE(r.warnings.empty());
}

TEST(MaterialJson, RoundTripsAndKeepsAbsentFields) {
    Material m;
    m.type = "ggx";
    m.roughness = 0.1f;
    const Material back = material_from_json(material_to_json(m), Material{}, "t");
    EXPECT_EQ(back.type, "ggx");
    EXPECT_EQ(back.roughness, 0.1f);
    const Material partial = material_from_json(json{{"ior", 1.33}}, m, "t");
    EXPECT_EQ(partial.type, "ggx");
    EXPECT_FLOAT_EQ(partial.ior, 1.33f);
    EXPECT_CONTAINS(error_of([&] {
                        material_from_json(json{{"roughness", 2}}, m, "s.json:material");
                    }),
                    "s.json:material.roughness");
    EXPECT_CONTAINS(error_of([&] {
                        material_from_json(json{{"albedo", {1, 2}}}, m, "w");
                    }),
                    "w.albedo");
}

}  // namespace
}  // namespace lsf
