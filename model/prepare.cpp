#include "model/prepare.h"

#include "core/bytes.h"
#include "core/clock.h"
#include "core/error.h"
#include "core/fs.h"
#include "model/transmission.h"

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstring>
#include <limits>
#include <span>
#include <system_error>

namespace lsf {

AssetPrepareSettings AssetPrepareSettings::for_model(const ModelConfig& config) {
    AssetPrepareSettings s;
    s.candidates = config.skydome.candidates;
    s.features = config.features;
    s.back_visibility = config.terms.transmission;
    if (config.terms.diffusion) s.diffusion = config.diffusion;
    return s;
}

VertexLighting ModelAsset::lighting(const LightSet& lights, bool transmission,
                                    bool diffusion) const {
    return vertex_lighting(cache, transmission && back.vertex_count() > 0 ? &back : nullptr,
                           diffusion && !this->diffusion.empty() ? &this->diffusion : nullptr,
                           lights);
}

namespace {

// What a prepare traces and projects per vertex: the part a prepared-asset file holds.
struct TracedParts {
    VisibilityCache cache, back;
    VertexFeatures features;
    DiffusionKernel diffusion;
};

// ---- prepared-asset files (the layout is in prepare.h) ------------------------------------------

constexpr char kMagic[8] = {'L', 'S', 'F', 'P', 'R', 'E', 'P', '\0'};
constexpr uint32_t kFileVersion = 2;

std::optional<Vec3f> diffusion_widths(const Asset& asset, const AssetPrepareSettings& s) {
    if (!s.diffusion || !asset.material.has_subsurface()) return std::nullopt;
    return asset_diffusion_widths_m(asset, s.diffusion->width_scale, s.diffusion->albedo_width,
                                    s.diffusion->max_width_mm);
}

uint64_t content_key(const Asset& asset, const AssetPrepareSettings& s) {
    const Mesh& m = asset.mesh;
    uint64_t h = fnv1a64(kMagic, sizeof(kMagic));
    const auto add = [&h](const void* p, size_t n) { h = fnv1a64(p, n, h); };
    add(&kFileVersion, sizeof(kFileVersion));
    add(&s.candidates, sizeof(s.candidates));
    const std::string features = s.features.to_json().dump();
    add(features.data(), features.size());
    const uint8_t back = s.back_visibility;
    add(&back, 1);
    const std::optional<Vec3f> widths = diffusion_widths(asset, s);
    const uint8_t has_widths = widths.has_value();
    add(&has_widths, 1);
    if (widths) add(widths->data(), sizeof(float) * 3);
    const uint64_t counts[3] = {m.positions.size(), m.normals.size(), m.triangles.size()};
    add(counts, sizeof(counts));
    add(m.positions.data(), m.positions.size() * sizeof(Vec3f));
    add(m.normals.data(), m.normals.size() * sizeof(Vec3f));
    add(m.triangles.data(), m.triangles.size() * sizeof(Vec3i));
    return h;
}

std::string encode_traced(const TracedParts& t, uint64_t key) {
    const DiffusionKernel& k = t.diffusion;
    ByteWriter w;
    w.put_bytes(kMagic, sizeof(kMagic));
    w.put(kFileVersion);
    w.put(key);
    w.put<uint64_t>(uint64_t(t.cache.vertex_count()));
    w.put<uint32_t>(uint32_t(t.cache.candidates()));
    w.put_array(t.cache.words());
    w.put_array(t.back.words());
    w.put_array(t.features.curvature);
    w.put_array(t.features.thickness);
    w.put_array(t.features.ao);
    w.put_array(t.features.vis_sh);
    w.put<uint8_t>(!k.empty());
    if (!k.empty()) {
        w.put_array(k.offsets);
        w.put_array(k.neighbours);
        w.put_array(k.weights);
        w.put_array(k.node_of);
        w.put_array(k.vertex_share);
        w.put<int64_t>(k.vertices);
    }
    w.put(fnv1a64_words(w.bytes().data(), w.size()));
    return std::move(w.bytes());
}

// The kernel's indices must stay inside its arrays: a file is untrusted input.
void check_kernel(const DiffusionKernel& k, int vertices, const std::string& where) {
    const int64_t nodes = int64_t(k.offsets.size()) - 1;
    if (nodes < 1 || k.offsets.front() != 0 || k.offsets.back() != int64_t(k.neighbours.size()))
        fail(where, "diffusion kernel: offsets do not span its {} entries", k.neighbours.size());
    for (int64_t i = 0; i < nodes; ++i)
        if (k.offsets[size_t(i + 1)] < k.offsets[size_t(i)])
            fail(where, "diffusion kernel: offsets decrease at node {}", i);
    if (k.weights.size() != k.neighbours.size())
        fail(where, "diffusion kernel: {} weights for {} entries", k.weights.size(),
             k.neighbours.size());
    for (int32_t n : k.neighbours)
        if (n < 0 || n >= nodes)
            fail(where, "diffusion kernel: neighbour {} of {} nodes", n, nodes);
    if (k.vertices != vertices)
        fail(where, "diffusion kernel: {} vertices, the mesh has {}", k.vertices, vertices);
    if (k.node_of.empty()) {
        if (nodes != vertices)
            fail(where, "diffusion kernel: {} nodes for {} vertices", nodes, vertices);
        if (!k.vertex_share.empty()) fail(where, "diffusion kernel: shares without clusters");
        return;
    }
    if (k.node_of.size() != size_t(vertices) || k.vertex_share.size() != size_t(vertices))
        fail(where, "diffusion kernel: clusters for {} vertices, the mesh has {}", k.node_of.size(),
             vertices);
    for (int32_t n : k.node_of)
        if (n < 0 || n >= nodes) fail(where, "diffusion kernel: cluster {} of {} nodes", n, nodes);
}

TracedParts decode_traced(std::span<const uint8_t> bytes, uint64_t key, const Mesh& mesh,
                          const AssetPrepareSettings& s, bool want_kernel,
                          const std::string& where) {
    if (bytes.size() < sizeof(kMagic) + 4 + 8) fail(where, "truncated ({} bytes)", bytes.size());
    if (std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
        fail(where, "not a prepared-asset file (magic)");
    const std::span<const uint8_t> all(bytes);
    ByteReader r(all.first(bytes.size() - 8), where);
    r.get_bytes(sizeof(kMagic), "magic");
    // The version before the checksum: another version's file may be checksummed another way
    // (version 1 by bytes), and is then reported as what it is, not as damaged.
    if (const uint32_t v = r.get<uint32_t>("version"); v != kFileVersion)
        fail(where, "version {}, this lsf reads {}", v, kFileVersion);
    if (ByteReader(all.last(8), where).get<uint64_t>("checksum") !=
        fnv1a64_words(bytes.data(), bytes.size() - 8))
        fail(where, "checksum mismatch (a damaged or partial file)");
    if (r.get<uint64_t>("key") != key) fail(where, "key: written for another asset or settings");
    const uint64_t V = mesh.vertex_count();
    if (const uint64_t v = r.get<uint64_t>("vertices"); v != V)
        fail(where, "vertices: {}, the mesh has {}", v, V);
    if (const uint32_t c = r.get<uint32_t>("candidates"); c != uint32_t(s.candidates))
        fail(where, "candidates: {}, expected {}", c, s.candidates);
    const uint64_t words = V * uint64_t((s.candidates + 63) / 64);
    TracedParts t;
    t.cache = VisibilityCache::from_words(
        mesh.normals, s.candidates, r.get_array_exactly<uint64_t>("visibility", words), where);
    std::vector<uint64_t> back =
        r.get_array_exactly<uint64_t>("back", s.back_visibility ? words : 0);
    if (s.back_visibility) {
        std::vector<Vec3f> back_normals(mesh.normals.size());
        for (size_t v = 0; v < back_normals.size(); ++v) back_normals[v] = -mesh.normals[v];
        t.back = VisibilityCache::from_words(std::move(back_normals), s.candidates, std::move(back),
                                             where);
    }
    t.features.curvature = r.get_array_exactly<float>("curvature", V);
    t.features.thickness = r.get_array_exactly<float>("thickness", V);
    t.features.ao = r.get_array_exactly<float>("ao", V);
    t.features.vis_sh = r.get_array_exactly<std::array<float, 9>>("vis_sh", V);
    const bool has_kernel = r.get<uint8_t>("kernel") != 0;
    if (has_kernel != want_kernel)
        fail(where, "kernel: {}, expected {}", has_kernel ? "present" : "absent",
             want_kernel ? "one" : "none");
    if (has_kernel) {
        // A kernel has at most a node per vertex; its entries are bounded by the bytes left.
        constexpr uint64_t kAny = std::numeric_limits<uint64_t>::max();
        DiffusionKernel& k = t.diffusion;
        k.offsets = r.get_array<int64_t>("kernel offsets", V + 1);
        k.neighbours = r.get_array<int32_t>("kernel neighbours", kAny);
        k.weights = r.get_array_exactly<Vec3f>("kernel weights", k.neighbours.size());
        k.node_of = r.get_array<int32_t>("kernel clusters", V);
        k.vertex_share = r.get_array_exactly<float>("kernel shares", k.node_of.size());
        const int64_t kernel_vertices = r.get<int64_t>("kernel vertices");
        if (kernel_vertices != int64_t(V))
            fail(where, "diffusion kernel: {} vertices, the mesh has {}", kernel_vertices, V);
        k.vertices = int(kernel_vertices);
        check_kernel(k, int(V), where);
    }
    if (!r.done()) fail(where, "bytes after the last array");
    return t;
}

TracedParts trace_parts(const ModelAsset& a, const AssetPrepareSettings& settings,
                        ModelAsset::Timings& ms) {
    const Mesh& mesh = a.asset->mesh;
    TracedParts t;
    auto c = Clock::now();
    t.cache = build_visibility_cache(*a.scene, mesh, settings.candidates);
    ms.visibility = ms_since(c);
    c = Clock::now();
    t.features = compute_vertex_features(*a.asset, *a.scene, t.cache, settings.features);
    ms.features = ms_since(c);
    if (settings.back_visibility) {
        c = Clock::now();
        t.back = build_back_visibility_cache(*a.scene, mesh, settings.candidates);
        ms.back = ms_since(c);
    }
    if (const std::optional<Vec3f> widths = diffusion_widths(*a.asset, settings)) {
        c = Clock::now();
        t.diffusion = build_diffusion_kernel(mesh, *widths);
        ms.diffusion = ms_since(c);
    }
    return t;
}

}  // namespace

std::shared_ptr<const ModelAsset> prepare_model_asset(std::shared_ptr<const Asset> asset,
                                                      const AssetPrepareSettings& settings) {
    return prepare_model_asset(std::move(asset), settings, {});
}

std::shared_ptr<const ModelAsset> prepare_model_asset(std::shared_ptr<const Asset> asset,
                                                      const AssetPrepareSettings& settings,
                                                      const std::filesystem::path& cache_dir) {
    if (!asset) fail("prepare_model_asset", "null asset");
    const std::string where = asset->source.empty() ? "asset" : asset->source.string();
    if (asset->mesh.triangle_count() == 0) fail(where, "the asset has no triangles");
    if (settings.candidates < 1)
        fail(where, "visibility candidates: expected >= 1, got {}", settings.candidates);
    auto a = std::make_shared<ModelAsset>();
    a->asset = std::move(asset);
    a->opaque = !a->asset->material.has_subsurface();
    const Mesh& mesh = a->asset->mesh;
    auto t = Clock::now();
    a->scene = std::make_unique<RayScene>(mesh);
    a->ms.scene = ms_since(t);

    std::optional<TracedParts> parts;
    uint64_t key = 0;
    const bool want_kernel = diffusion_widths(*a->asset, settings).has_value();
    if (!cache_dir.empty()) {
        key = content_key(*a->asset, settings);
        a->cache_file = cache_dir / fmt::format("{:016x}.lsfprep", key);
        std::error_code ec;
        if (std::filesystem::exists(a->cache_file, ec)) {
            t = Clock::now();
            try {
                parts = decode_traced(MappedFile(a->cache_file).bytes(), key, mesh, settings,
                                      want_kernel, a->cache_file.string());
                a->from_cache = true;
            } catch (const Error& e) {
                spdlog::warn("{}; preparing {} again", e.what(), where);
            }
            a->ms.cache_read = ms_since(t);
        }
    }
    if (!parts) {
        parts = trace_parts(*a, settings, a->ms);
        if (!cache_dir.empty()) {
            t = Clock::now();
            try {
                std::filesystem::create_directories(cache_dir);
                const std::string bytes = encode_traced(*parts, key);
                atomic_write_bytes(a->cache_file, bytes.data(), bytes.size(),
                                   Durability::Unsynced);  // checksummed, rebuilt if broken
            } catch (const std::exception& e) {
                spdlog::warn("{}: cannot write the prepared asset ({}); continuing without it",
                             a->cache_file.string(), e.what());
                a->cache_file.clear();
            }
            a->ms.cache_write = ms_since(t);
        }
    }
    a->cache = std::move(parts->cache);
    a->back = std::move(parts->back);
    a->diffusion = std::move(parts->diffusion);
    t = Clock::now();
    a->features =
        assemble_asset_features(*a->asset, a->cache, settings.features, std::move(parts->features));
    a->ms.features += ms_since(t);
    return a;
}

}  // namespace lsf
