// The lsf runtime in a few lines: load a weights file, prepare an asset and an HDRI, render a
// camera framing the asset, write a linear EXR and print the render stats.
//
//   lsf_render_example model.lsfw asset.(glb|obj|off) env.(exr|hdr) out.exr [size]
#include "lsf/shader.h"

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

int main(int argc, char** argv) {
    if (argc < 5) {
        std::fprintf(stderr, "usage: %s model.lsfw asset env.exr out.exr [size]\n", argv[0]);
        return 2;
    }
    try {
        const lsf::Shader shader = lsf::Shader::load(argv[1]);
        const lsf::Asset asset = lsf::load_asset(argv[2]);
        const lsf::Environment env = lsf::Environment::load(argv[3]);
        const lsf::PreparedAsset prepared = shader.prepare(asset);    // visibility, features
        const lsf::PreparedEnvironment lights = shader.prepare(env);  // SkyDome, lighting code

        // Frame the asset: look at its centre from +Z, fitting its bounding sphere in the fov.
        const Eigen::AlignedBox3f box = asset.bounds();
        lsf::Camera camera;
        camera.look_at = box.center();
        const float radius = 0.5f * box.diagonal().norm();
        camera.fov_y_deg = 30.0f;
        camera.position = box.center() + lsf::Vec3f(0.0f, 0.0f, 2.2f * radius / 0.5f);
        camera.width = camera.height = argc > 5 ? std::atoi(argv[5]) : 128;

        const lsf::RenderResult r = shader.render(prepared, lights, camera);
        lsf::write_exr(argv[4], r.image);
        std::printf("%s\n", r.stats.to_json().dump().c_str());
        return r.stats.samples_shaded > 0 ? 0 : 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
    }
}
