#include "core/raycast.h"

#include "core/error.h"
#include "core/parallel.h"

#include <embree3/rtcore.h>
#include <spdlog/spdlog.h>

#include <cstring>
#include <vector>

namespace lsf {

namespace {

// Rays per parallel chunk / per Embree stream call: large enough to amortise the task and
// call overhead, small enough to balance 2 cores on small batches (measured in
// `lsf bench raycast`).
constexpr int64_t kChunk = 256;
constexpr int kStream = 64;

void embree_error(void*, RTCError code, const char* message) {
    spdlog::error("embree: error {}: {}", int(code), message ? message : "");
}

inline RTCRay to_rtc(const Ray& r) {
    RTCRay q;
    q.org_x = r.o.x();
    q.org_y = r.o.y();
    q.org_z = r.o.z();
    q.tnear = r.tmin;
    q.dir_x = r.d.x();
    q.dir_y = r.d.y();
    q.dir_z = r.d.z();
    q.time = 0.0f;
    q.tfar = r.tmax;
    q.mask = ~0u;
    q.id = 0;
    q.flags = 0;
    return q;
}

// Embree requires 0 <= tnear <= tfar; anything else (or NaN) is treated as an empty segment.
inline bool well_formed(const Ray& r) { return r.tmin >= 0.0f && r.tmax >= r.tmin; }

}  // namespace

struct RayScene::Impl {
    RTCDevice device = nullptr;
    RTCScene scene = nullptr;
    std::vector<Vec3f> positions;
    Eigen::AlignedBox3f bounds;
    std::vector<Vec3i> triangles;

    ~Impl() {
        if (scene) rtcReleaseScene(scene);
        if (device) rtcReleaseDevice(device);
    }

    Hit make_hit(const RTCRayHit& rh, bool geometric_normal = true) const {
        Hit h;
        if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return h;
        h.t = rh.ray.tfar;
        h.prim = int(rh.hit.primID);
        h.u = rh.hit.u;
        h.v = rh.hit.v;
        if (!geometric_normal) return h;
        // Our own winding convention rather than Embree's Ng: (p1 - p0) x (p2 - p0).
        const Vec3i& t = triangles[h.prim];
        const Vec3f& p0 = positions[t[0]];
        const Vec3f c = (positions[t[1]] - p0).cross(positions[t[2]] - p0);
        const float len = c.norm();
        h.ng = len > 0.0f ? Vec3f(c / len) : Vec3f(0.0f, 1.0f, 0.0f);
        return h;
    }

    void intersect_range(const Ray* rays, Hit* hits, int64_t n,
                         const RayScene::TraceOptions& options = {}) const {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        if (options.coherent) ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
        RTCRayHit rh[kStream];
        int idx[kStream];
        for (int64_t base = 0; base < n; base += kStream) {
            int m = 0;
            for (int64_t i = base; i < std::min(n, base + kStream); ++i) {
                if (!well_formed(rays[i])) {
                    hits[i] = Hit{};
                    continue;
                }
                rh[m].ray = to_rtc(rays[i]);
                rh[m].hit.geomID = RTC_INVALID_GEOMETRY_ID;
                rh[m].hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
                idx[m++] = int(i - base);
            }
            if (m > 0) rtcIntersect1M(scene, &ctx, rh, unsigned(m), sizeof(RTCRayHit));
            for (int k = 0; k < m; ++k)
                hits[base + idx[k]] = make_hit(rh[k], options.geometric_normal);
        }
    }

    void occluded_range(const Ray* rays, uint8_t* out, int64_t n) const {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        RTCRay q[kStream];
        int idx[kStream];
        for (int64_t base = 0; base < n; base += kStream) {
            int m = 0;
            for (int64_t i = base; i < std::min(n, base + kStream); ++i) {
                if (!well_formed(rays[i])) {
                    out[i] = 0;
                    continue;
                }
                q[m] = to_rtc(rays[i]);
                idx[m++] = int(i - base);
            }
            if (m > 0) rtcOccluded1M(scene, &ctx, q, unsigned(m), sizeof(RTCRay));
            // Embree marks an occluded ray by setting tfar to -inf.
            for (int k = 0; k < m; ++k) out[base + idx[k]] = q[k].tfar < 0.0f ? 1 : 0;
        }
    }
};

RayScene::RayScene(const Mesh& mesh, Traversal traversal) : impl_(std::make_unique<Impl>()) {
    Impl& s = *impl_;
    s.positions = mesh.positions;
    for (const Vec3f& p : s.positions) s.bounds.extend(p);
    s.triangles = mesh.triangles;
    const size_t nv = s.positions.size();
    for (size_t t = 0; t < s.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k)
            if (s.triangles[t][k] < 0 || size_t(s.triangles[t][k]) >= nv)
                fail("RayScene", "triangle {}: index {} out of range ({} vertices)", t,
                     s.triangles[t][k], nv);

    s.device = rtcNewDevice(nullptr);
    if (!s.device)
        fail("embree", "cannot create device (error {})", int(rtcGetDeviceError(nullptr)));
    rtcSetDeviceErrorFunction(s.device, embree_error, nullptr);
    s.scene = rtcNewScene(s.device);
    const bool robust = traversal == Traversal::Robust;
    const RTCBuildQuality quality = robust ? RTC_BUILD_QUALITY_HIGH : RTC_BUILD_QUALITY_MEDIUM;
    rtcSetSceneFlags(s.scene, robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE);
    rtcSetSceneBuildQuality(s.scene, quality);
    if (!s.triangles.empty()) {
        RTCGeometry geom = rtcNewGeometry(s.device, RTC_GEOMETRY_TYPE_TRIANGLE);
        rtcSetGeometryBuildQuality(geom, quality);
        // Embree-allocated buffers: it reads 16 bytes past the last float3, which a shared
        // std::vector<Vec3f> does not guarantee.
        auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
            geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv));
        auto* ib = static_cast<unsigned*>(
            rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                    3 * sizeof(unsigned), s.triangles.size()));
        if (!vb || !ib) {
            rtcReleaseGeometry(geom);
            fail("embree", "cannot allocate geometry buffers for {} vertices, {} triangles", nv,
                 s.triangles.size());
        }
        for (size_t i = 0; i < nv; ++i)
            for (int k = 0; k < 3; ++k) vb[3 * i + k] = s.positions[i][k];
        for (size_t t = 0; t < s.triangles.size(); ++t)
            for (int k = 0; k < 3; ++k) ib[3 * t + k] = unsigned(s.triangles[t][k]);
        rtcCommitGeometry(geom);
        rtcAttachGeometry(s.scene, geom);
        rtcReleaseGeometry(geom);
    }
    rtcCommitScene(s.scene);
    const RTCError err = rtcGetDeviceError(s.device);
    if (err != RTC_ERROR_NONE) fail("embree", "scene build failed (error {})", int(err));
}

RayScene::~RayScene() = default;
RayScene::RayScene(RayScene&&) noexcept = default;
RayScene& RayScene::operator=(RayScene&&) noexcept = default;

size_t RayScene::triangle_count() const { return impl_->triangles.size(); }
size_t RayScene::vertex_count() const { return impl_->positions.size(); }
const Eigen::AlignedBox3f& RayScene::bounds() const { return impl_->bounds; }

Hit RayScene::intersect(const Ray& ray) const {
    if (!well_formed(ray)) return Hit{};
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh;
    rh.ray = to_rtc(ray);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(impl_->scene, &ctx, &rh);
    return impl_->make_hit(rh);
}

bool RayScene::occluded(const Ray& ray) const {
    if (!well_formed(ray)) return false;
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRay q = to_rtc(ray);
    rtcOccluded1(impl_->scene, &ctx, &q);
    return q.tfar < 0.0f;
}

void RayScene::intersect(std::span<const Ray> rays, std::span<Hit> hits) const {
    LSF_CHECK_EQ(rays.size(), hits.size());
    parallel_chunks(int64_t(rays.size()), kChunk, [&](int64_t, int64_t b, int64_t e) {
        impl_->intersect_range(rays.data() + b, hits.data() + b, e - b);
    });
}

void RayScene::occluded(std::span<const Ray> rays, std::span<uint8_t> out) const {
    LSF_CHECK_EQ(rays.size(), out.size());
    parallel_chunks(int64_t(rays.size()), kChunk, [&](int64_t, int64_t b, int64_t e) {
        impl_->occluded_range(rays.data() + b, out.data() + b, e - b);
    });
}

void RayScene::intersect_serial(std::span<const Ray> rays, std::span<Hit> hits,
                                const TraceOptions& options) const {
    LSF_CHECK_EQ(rays.size(), hits.size());
    impl_->intersect_range(rays.data(), hits.data(), int64_t(rays.size()), options);
}

void RayScene::occluded_serial(std::span<const Ray> rays, std::span<uint8_t> out) const {
    LSF_CHECK_EQ(rays.size(), out.size());
    impl_->occluded_range(rays.data(), out.data(), int64_t(rays.size()));
}

// ---- self-intersection offset [1] ----

Vec3f offset_ray_origin(const Vec3f& p, const Vec3f& n) {
    // Constants of [1]: below |p| = 1/32 a fixed 2^-16 step (float ULPs vanish near 0),
    // above it 256 ULPs of p per unit of n.
    constexpr float kOrigin = 1.0f / 32.0f;
    constexpr float kFloatScale = 1.0f / 65536.0f;
    constexpr float kIntScale = 256.0f;
    Vec3f out;
    for (int k = 0; k < 3; ++k) {
        const int32_t of = int32_t(kIntScale * n[k]);
        int32_t bits;
        std::memcpy(&bits, &p[k], 4);
        // Integer steps move away from zero for either sign, so negative p steps the other way.
        bits += p[k] < 0.0f ? -of : of;
        float pi;
        std::memcpy(&pi, &bits, 4);
        out[k] = std::abs(p[k]) < kOrigin ? p[k] + kFloatScale * n[k] : pi;
    }
    return out;
}

Vec3f offset_ray_origin(const Vec3f& p, const Vec3f& ng, const Vec3f& d) {
    return offset_ray_origin(p, ng.dot(d) < 0.0f ? Vec3f(-ng) : ng);
}

// ---- interpolation ----

Vec3f hit_position(const Mesh& mesh, const Hit& hit) {
    LSF_DCHECK(hit.valid() && size_t(hit.prim) < mesh.triangles.size());
    const Vec3i& t = mesh.triangles[hit.prim];
    const Vec3f b = hit.barycentrics();
    return b[0] * mesh.positions[t[0]] + b[1] * mesh.positions[t[1]] + b[2] * mesh.positions[t[2]];
}

Vec3f hit_shading_normal(const Mesh& mesh, const Hit& hit) {
    LSF_DCHECK(hit.valid() && size_t(hit.prim) < mesh.triangles.size());
    if (mesh.normals.empty()) return hit.ng;
    const Vec3i& t = mesh.triangles[hit.prim];
    const Vec3f b = hit.barycentrics();
    const Vec3f n =
        b[0] * mesh.normals[t[0]] + b[1] * mesh.normals[t[1]] + b[2] * mesh.normals[t[2]];
    const float len = n.norm();
    return len > 0.0f ? Vec3f(n / len) : hit.ng;
}

Vec2f hit_uv(const Mesh& mesh, const Hit& hit) {
    LSF_DCHECK(hit.valid() && size_t(hit.prim) < mesh.triangles.size());
    if (mesh.uvs.empty()) return Vec2f::Zero();
    const Vec3i& t = mesh.triangles[hit.prim];
    const Vec3f b = hit.barycentrics();
    return b[0] * mesh.uvs[t[0]] + b[1] * mesh.uvs[t[1]] + b[2] * mesh.uvs[t[2]];
}

Vec4f hit_tangent(const Mesh& mesh, const Hit& hit) {
    LSF_DCHECK(hit.valid() && size_t(hit.prim) < mesh.triangles.size());
    if (mesh.tangents.empty()) return Vec4f(1.0f, 0.0f, 0.0f, 1.0f);
    const Vec3i& t = mesh.triangles[hit.prim];
    const Vec3f b = hit.barycentrics();
    Vec3f x = b[0] * mesh.tangents[t[0]].head<3>() + b[1] * mesh.tangents[t[1]].head<3>() +
              b[2] * mesh.tangents[t[2]].head<3>();
    const float len = x.norm();
    if (len > 0.0f) x /= len;
    return Vec4f(x.x(), x.y(), x.z(), mesh.tangents[t[0]].w());
}

}  // namespace lsf
