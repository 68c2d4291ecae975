#include "datasets-synthetic/texture_bake.h"

#include "core/error.h"
#include "core/parallel.h"

#include <algorithm>
#include <cmath>

namespace lsf::data {

void compute_tangents(Mesh& mesh) {
    const size_t n = mesh.positions.size();
    LSF_CHECK_EQ(mesh.normals.size(), n);
    LSF_CHECK_EQ(mesh.uvs.size(), n);
    std::vector<Vec3f> dpdu(n, Vec3f::Zero()), dpdv(n, Vec3f::Zero());
    for (const Vec3i& t : mesh.triangles) {
        const Vec3f &p0 = mesh.positions[t[0]], &p1 = mesh.positions[t[1]],
                    &p2 = mesh.positions[t[2]];
        const Vec2f d1 = mesh.uvs[t[1]] - mesh.uvs[t[0]], d2 = mesh.uvs[t[2]] - mesh.uvs[t[0]];
        const float det = d1.x() * d2.y() - d2.x() * d1.y();
        if (!(std::abs(det) > 0.0f)) continue;
        const Vec3f e1 = p1 - p0, e2 = p2 - p0;
        Vec3f su = (e1 * d2.y() - e2 * d1.y()) / det;
        Vec3f sv = (e2 * d1.x() - e1 * d2.x()) / det;
        if (!(su.norm() > 0.0f) || !(sv.norm() > 0.0f)) continue;
        su.normalize();
        sv.normalize();
        const Vec3f p[3] = {p0, p1, p2};
        for (int k = 0; k < 3; ++k) {
            const Vec3f a = p[(k + 1) % 3] - p[k], b = p[(k + 2) % 3] - p[k];
            const float angle = std::atan2(a.cross(b).norm(), a.dot(b));
            dpdu[t[k]] += angle * su;
            dpdv[t[k]] += angle * sv;
        }
    }
    mesh.tangents.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const Vec3f& nn = mesh.normals[i];
        Vec3f t = dpdu[i] - nn * nn.dot(dpdu[i]);
        Vec3f b;
        if (t.norm() > 1e-6f * std::max(dpdu[i].norm(), 1e-30f) && t.norm() > 0.0f)
            t.normalize();
        else
            orthonormal_basis(nn, t, b);
        const float w = nn.cross(t).dot(-dpdv[i]) < 0.0f ? -1.0f : 1.0f;
        mesh.tangents[i] = Vec4f(t.x(), t.y(), t.z(), w);
    }
}

TexelCoverage rasterize_uvs(const Mesh& mesh, int size) {
    LSF_CHECK_GT(size, 0);
    LSF_CHECK_EQ(mesh.uvs.size(), mesh.positions.size());
    TexelCoverage cov;
    cov.size = size;
    cov.triangle.assign(size_t(size) * size, -1);
    cov.bary.assign(size_t(size) * size, Vec3f::Zero());
    // Strictly inside: every barycentric above this (a texel on a shared edge is not overlap).
    constexpr float kInterior = 1e-4f;
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
        const Vec3i& tri = mesh.triangles[t];
        const Vec2f a = mesh.uvs[tri[0]] * float(size), b = mesh.uvs[tri[1]] * float(size),
                    c = mesh.uvs[tri[2]] * float(size);
        const float area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
        if (!(std::abs(area) > 0.0f)) continue;
        const Vec2f lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
        const int x0 = std::max(0, int(std::floor(lo.x() - 0.5f)));
        const int y0 = std::max(0, int(std::floor(lo.y() - 0.5f)));
        const int x1 = std::min(size - 1, int(std::ceil(hi.x() - 0.5f)));
        const int y1 = std::min(size - 1, int(std::ceil(hi.y() - 0.5f)));
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
                const Vec2f p(float(x) + 0.5f, float(y) + 0.5f);
                // Barycentrics from signed sub-areas (orientation-independent).
                const float w0 = ((b - p).x() * (c - p).y() - (b - p).y() * (c - p).x()) / area;
                const float w1 = ((c - p).x() * (a - p).y() - (c - p).y() * (a - p).x()) / area;
                const float w2 = 1.0f - w0 - w1;
                if (w0 < 0.0f || w1 < 0.0f || w2 < 0.0f) continue;
                const size_t i = size_t(y) * size + x;
                if (cov.triangle[i] >= 0) {
                    if (std::min({w0, w1, w2}) > kInterior && cov.bary[i].minCoeff() > kInterior)
                        ++cov.overlapped;
                } else {
                    ++cov.covered;
                }
                cov.triangle[i] = int32_t(t);
                cov.bary[i] = Vec3f(w0, w1, w2);
            }
    }
    return cov;
}

Image bake(const Mesh& mesh, const TexelCoverage& cov, int channels, const TexelFn& fn) {
    LSF_CHECK_EQ(mesh.tangents.size(), mesh.positions.size());
    LSF_CHECK_EQ(mesh.normals.size(), mesh.positions.size());
    const int size = cov.size;
    // Meters per texel, per triangle: sqrt(surface area / texel area).
    std::vector<float> footprint(mesh.triangles.size(), 0.0f);
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
        const Vec3i& tri = mesh.triangles[t];
        const float area3 = 0.5f * (mesh.positions[tri[1]] - mesh.positions[tri[0]])
                                       .cross(mesh.positions[tri[2]] - mesh.positions[tri[0]])
                                       .norm();
        const Vec2f e1 = (mesh.uvs[tri[1]] - mesh.uvs[tri[0]]) * float(size);
        const Vec2f e2 = (mesh.uvs[tri[2]] - mesh.uvs[tri[0]]) * float(size);
        const float area2 = 0.5f * std::abs(e1.x() * e2.y() - e1.y() * e2.x());
        footprint[t] = area2 > 0.0f ? std::sqrt(area3 / area2) : 0.0f;
    }
    Image image(size, size, channels, 0.0f);
    parallel_for(0, size, 4, [&](int64_t y) {
        for (int x = 0; x < size; ++x) {
            const size_t i = size_t(y) * size + x;
            const int t = cov.triangle[i];
            if (t < 0) continue;
            const Vec3i& tri = mesh.triangles[t];
            const Vec3f& w = cov.bary[i];
            TexelSample s;
            s.triangle = t;
            s.footprint = footprint[t];
            s.position = w[0] * mesh.positions[tri[0]] + w[1] * mesh.positions[tri[1]] +
                         w[2] * mesh.positions[tri[2]];
            Vec3f n = w[0] * mesh.normals[tri[0]] + w[1] * mesh.normals[tri[1]] +
                      w[2] * mesh.normals[tri[2]];
            n.normalize();
            Vec3f tg = w[0] * mesh.tangents[tri[0]].head<3>() +
                       w[1] * mesh.tangents[tri[1]].head<3>() +
                       w[2] * mesh.tangents[tri[2]].head<3>();
            tg -= n * n.dot(tg);
            Vec3f b;
            if (tg.norm() > 1e-6f)
                tg.normalize();
            else
                orthonormal_basis(n, tg, b);
            // A chart never mixes handedness inside a triangle; the first corner's w is the
            // triangle's.
            const float hand = mesh.tangents[tri[0]].w() < 0.0f ? -1.0f : 1.0f;
            s.normal = n;
            s.tangent = tg;
            s.bitangent = hand * n.cross(tg);
            fn(s, image.at(x, int(y)));
        }
    });
    return image;
}

void dilate_gutter(Image& image, const TexelCoverage& cov, int passes) {
    const int size = cov.size, ch = image.channels;
    LSF_CHECK_EQ(image.width, size);
    LSF_CHECK_EQ(image.height, size);
    std::vector<uint8_t> filled(size_t(size) * size);
    for (size_t i = 0; i < filled.size(); ++i) filled[i] = cov.triangle[i] >= 0;
    for (int pass = 0; pass < passes; ++pass) {
        std::vector<uint8_t> next = filled;
        Image out = image;
        parallel_for(0, size, 16, [&](int64_t y) {
            std::vector<float> sum(ch);
            for (int x = 0; x < size; ++x) {
                if (filled[size_t(y) * size + x]) continue;
                std::fill(sum.begin(), sum.end(), 0.0f);
                int n = 0;
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        const int xx = x + dx, yy = int(y) + dy;
                        if (xx < 0 || yy < 0 || xx >= size || yy >= size) continue;
                        if (!filled[size_t(yy) * size + xx]) continue;
                        const float* p = image.at(xx, yy);
                        for (int c = 0; c < ch; ++c) sum[c] += p[c];
                        ++n;
                    }
                if (n == 0) continue;
                float* o = out.at(x, int(y));
                for (int c = 0; c < ch; ++c) o[c] = sum[c] / float(n);
                next[size_t(y) * size + x] = 1;
            }
        });
        image = std::move(out);
        filled.swap(next);
    }
    // Remaining texels: the mean of the covered ones (harmless under any mip level).
    std::vector<double> mean(ch, 0.0);
    int64_t n = 0;
    for (size_t i = 0; i < filled.size(); ++i)
        if (cov.triangle[i] >= 0) {
            const float* p = image.pixels.data() + i * ch;
            for (int c = 0; c < ch; ++c) mean[c] += p[c];
            ++n;
        }
    for (size_t i = 0; i < filled.size(); ++i)
        if (!filled[i]) {
            float* p = image.pixels.data() + i * ch;
            for (int c = 0; c < ch; ++c) p[c] = n > 0 ? float(mean[c] / double(n)) : 0.0f;
        }
}

Vec3f encode_tangent_normal(const TexelSample& s, const Vec3f& grad_s) {
    // Displacing P by h n tilts the normal to n - grad_s h (first order).
    const Vec3f perturbed = (s.normal - grad_s).normalized();
    const Vec3f ts(perturbed.dot(s.tangent), perturbed.dot(s.bitangent), perturbed.dot(s.normal));
    return (ts * 0.5f + Vec3f::Constant(0.5f)).cwiseMax(0.0f).cwiseMin(1.0f);
}

}  // namespace lsf::data
