// Writes the fuzz harnesses' seed corpora (tests/fuzz/corpus/README.md): small valid files of
// every format lsf reads, each made by the project's own writers and generators, so the
// fuzzers start from what lsf really reads and the seeds change when a format does.
//
//   build/tests/fuzz/lsf_fuzz_corpus tests/fuzz/corpus
//
// Only files named seed-* are written (and replaced); crash inputs kept beside them as
// regression cases are left alone.
#include "autodiff/optimizer.h"
#include "autodiff/serialize.h"
#include "core/asset.h"
#include "core/fs.h"
#include "core/image.h"
#include "core/procedural_mesh.h"
#include "core/scene.h"
#include "datasets-synthetic/procedural_hdri.h"
#include "model/prepare.h"
#include "base64.h"
#include "prepared_fixture.h"
#include "train/checkpoint.h"
#include "train/model.h"
#include "train/trainer.h"
#include "weights_fixtures.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace lsf;

fs::path g_root;

void seed(const std::string& format, const std::string& name, const void* data, size_t size) {
    const fs::path dir = g_root / format;
    fs::create_directories(dir);
    atomic_write_bytes(dir / ("seed-" + name), data, size);
    std::printf("%s/seed-%s: %zu bytes\n", format.c_str(), name.c_str(), size);
}
void seed(const std::string& format, const std::string& name, const std::string& text) {
    seed(format, name, text.data(), text.size());
}
void seed_file(const std::string& format, const std::string& name, const fs::path& file) {
    const std::vector<uint8_t> bytes = read_file_bytes(file);
    seed(format, name, bytes.data(), bytes.size());
}

// A small textured asset: an icosahedron with 2 x 2 maps and lsf material parameters.
Asset small_asset() {
    Asset a;
    a.mesh = make_icosphere(0.05f, 0);
    finalize_mesh(a.mesh, a.report, "corpus icosahedron");
    a.material.type = "jade";
    a.albedo_map = Image::rgb(2, 2, 0.5f);
    a.albedo_map->set_rgb(1, 0, Vec3f(0.9f, 0.2f, 0.1f));
    a.normal_map = Image::rgb(2, 2, 0.5f);
    a.normal_map->set_rgb(0, 1, Vec3f(0.5f, 0.5f, 1.0f));
    a.metallic_roughness_map = Image::rgb(2, 2, 0.3f);
    return a;
}

void gltf_seeds(const fs::path& tmp) {
    const Asset a = small_asset();
    write_gltf(tmp / "plain.glb", a);
    seed_file("gltf", "plain.glb", tmp / "plain.glb");
    write_gltf(tmp / "draco.glb", a, {.draco = true});
    seed_file("gltf", "draco.glb", tmp / "draco.glb");
    write_gltf(tmp / "quantized.glb", a, {.quantize = true});
    seed_file("gltf", "quantized.glb", tmp / "quantized.glb");
    // A .gltf with its buffer and images as data URIs, so that one input is the whole asset.
    write_gltf(tmp / "asset.gltf", a);
    json j = json::parse(read_file_text(tmp / "asset.gltf"));
    auto embed = [&](json& o, const char* mime) {
        o["uri"] = std::string("data:") + mime + ";base64," +
                   test::base64(read_file_bytes(tmp / o["uri"].get<std::string>()));
    };
    for (json& b : j["buffers"]) embed(b, "application/octet-stream");
    for (json& i : j["images"]) embed(i, "image/png");
    seed("gltf", "embedded.gltf", j.dump());
}

void mesh_text_seeds() {
    const Mesh m = make_icosphere(0.05f, 0);
    // OBJ and MTL statements in one input (obj_fuzz.cpp writes it as both in.obj and in.mtl).
    std::string obj = "mtllib in.mtl\nnewmtl skin\nKd 0.8 0.6 0.5\nmap_Kd t.png\nusemtl skin\n";
    for (const Vec3f& p : m.positions) obj += fmt::format("v {} {} {}\n", p.x(), p.y(), p.z());
    for (const Vec2f& t : m.uvs) obj += fmt::format("vt {} {}\n", t.x(), 1.0f - t.y());
    for (const Vec3f& n : m.normals) obj += fmt::format("vn {} {} {}\n", n.x(), n.y(), n.z());
    for (const Vec3i& t : m.triangles)
        obj += fmt::format("f {0}/{0}/{0} {1}/{1}/{1} {2}/{2}/{2}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    seed("obj", "icosahedron.obj", obj);
    // Positions only, a quad and negative (relative) indices.
    seed("obj", "quad.obj", "v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nf 1 2 3 4\nf -4 -2 -1\n");

    std::string off = fmt::format("OFF\n{} {} 0\n", m.positions.size(), m.triangles.size());
    for (const Vec3f& p : m.positions) off += fmt::format("{} {} {}\n", p.x(), p.y(), p.z());
    for (const Vec3i& t : m.triangles) off += fmt::format("3 {} {} {}\n", t[0], t[1], t[2]);
    seed("off", "icosahedron.off", off);
    seed("off", "cube.coff",
         "COFF 8 6 12\n# a cube with colours\n0 0 0 1 0 0\n1 0 0 0 1 0\n1 1 0 0 0 1\n0 1 0 1 1 "
         "1\n0 0 1 1 0 0\n1 0 1 0 1 0\n1 1 1 0 0 1\n0 1 1 1 1 1\n4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 "
         "4\n4 2 3 7 6\n4 1 2 6 5\n4 0 4 7 3 255 0 0\n");
}

void image_seeds(const fs::path& tmp) {
    data::HdriOptions o;
    o.width = 16;
    const Image sky = data::make_procedural_hdri(o).image;
    write_exr(tmp / "half.exr", sky, /*half=*/true);
    seed_file("image", "sky-half.exr", tmp / "half.exr");
    write_exr(tmp / "float.exr", sky);
    seed_file("image", "sky-float.exr", tmp / "float.exr");
    write_hdr(tmp / "sky.hdr", sky);
    seed_file("image", "sky.hdr", tmp / "sky.hdr");
    write_png(tmp / "sky.png", sky, -2.0f);
    seed_file("image", "sky.png", tmp / "sky.png");
    write_png(tmp / "sky.jpg", sky, -2.0f);
    seed_file("image", "sky.jpg", tmp / "sky.jpg");
}

void scene_seeds() {
    SceneDesc s;
    s.asset.procedural = "slab";
    s.material.type = "skin";
    s.material.albedo = Vec3f(0.7f, 0.5f, 0.4f);
    s.material.mfp_mm = Vec3f(3.67f, 1.37f, 0.68f);
    s.hdri.constant = Vec3f(1.0f, 0.9f, 0.8f);
    s.hdri.rotation_deg = 30.0f;
    s.camera = orbit_camera(Vec3f::Zero(), 0.6f, 20.0f, 10.0f, 30.0f, 64, 48);
    seed("scene", "procedural.json", scene_to_json(s).dump(2));
    SceneDesc f;
    f.asset.path = "head.glb";
    f.hdri.path = "env.exr";
    f.hdri.scale = 2.0f;
    f.camera = s.camera;
    json j = scene_to_json(f);
    j["asset"] = {{"path", "scan.obj"}, {"units", "mm"}};
    seed("scene", "files.json", j.dump(2));
}

void train_seeds(const fs::path& tmp) {
    train::TrainConfig cfg;
    seed("train_config", "default.json", cfg.to_json().dump(2));
    seed("train_config", "flat.json", R"({"steps": 10, "optimizer": "adam", "lr": 1e-3,
 "schedule": "step", "step_size": 5, "gamma": 0.5, "loss": "log_l2"})");

    // A checkpoint of a tiny model with its Adam state, as the trainer writes it.
    cfg.model = test::tiny_weights_config();
    cfg.steps = 3;
    train::Model model(cfg.model);
    auto optimizer = ad::make_optimizer(model.parameters(), cfg.optimizer);
    train::TrainCheckpoint c;
    c.train_config = cfg.to_json();
    c.step = 3;
    c.extra = {{"loss_sum", 0.5}, {"loss_count", 3}};
    c.state = ad::save_checkpoint(model.parameters(), optimizer.get());
    const std::string ckpt = train::encode_train_checkpoint(c);
    seed("checkpoint", "tiny.bin", ckpt);
    seed("train_config", "tiny.json", cfg.to_json().dump());

    const std::vector<uint8_t> weights = test::encode_weights(test::tiny_weights_config());
    seed("weights", "tiny.lsfw", weights.data(), weights.size());

    const fs::path prep = tmp / "prep";
    prepare_model_asset(fuzz::prepared_fixture_asset(), fuzz::prepared_fixture_settings(), prep);
    seed_file("prepared", "icosphere.lsfprep", fs::directory_iterator(prep)->path());
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: %s CORPUS_DIR (tests/fuzz/corpus)\n", argv[0]);
        return 2;
    }
    g_root = argv[1];
    const fs::path tmp = fs::temp_directory_path() / "lsf-fuzz-corpus";
    fs::remove_all(tmp);
    fs::create_directories(tmp);
    try {
        gltf_seeds(tmp);
        mesh_text_seeds();
        image_seeds(tmp);
        scene_seeds();
        train_seeds(tmp);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%s\n", e.what());
        return 1;
    }
    fs::remove_all(tmp);
    return 0;
}
