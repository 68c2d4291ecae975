#include "datasets-synthetic/mesh_simplify.h"

#include <algorithm>
#include <cmath>
#include <queue>

namespace lsf::data {
namespace {

// Symmetric 4x4 quadric, upper triangle: xx xy xz xw yy yz yw zz zw ww.
struct Quadric {
    double m[10] = {};
    void add_plane(const Vec3d& n, double d, double w) {
        const double a = n.x(), b = n.y(), c = n.z();
        m[0] += w * a * a;
        m[1] += w * a * b;
        m[2] += w * a * c;
        m[3] += w * a * d;
        m[4] += w * b * b;
        m[5] += w * b * c;
        m[6] += w * b * d;
        m[7] += w * c * c;
        m[8] += w * c * d;
        m[9] += w * d * d;
    }
    Quadric& operator+=(const Quadric& o) {
        for (int i = 0; i < 10; ++i) m[i] += o.m[i];
        return *this;
    }
    double error(const Vec3f& vf) const {
        const double x = vf.x(), y = vf.y(), z = vf.z();
        return m[0] * x * x + 2 * m[1] * x * y + 2 * m[2] * x * z + 2 * m[3] * x + m[4] * y * y +
               2 * m[5] * y * z + 2 * m[6] * y + m[7] * z * z + 2 * m[8] * z + m[9];
    }
};

struct Candidate {
    double cost;
    int a, b;
    uint32_t version_a, version_b;
    Vec3f target;
    // Min-heap on cost; ties broken by indices so the order is deterministic.
    bool operator>(const Candidate& o) const {
        if (cost != o.cost) return cost > o.cost;
        if (a != o.a) return a > o.a;
        return b > o.b;
    }
};

float quality(const Vec3f& p0, const Vec3f& p1, const Vec3f& p2) {
    const float area2 = (p1 - p0).cross(p2 - p0).norm();  // 2 x area
    const float edges = (p1 - p0).squaredNorm() + (p2 - p1).squaredNorm() + (p0 - p2).squaredNorm();
    return edges > 0.0f ? 2.0f * std::sqrt(3.0f) * area2 / edges : 0.0f;
}

class Simplifier {
public:
    Simplifier(IsoMesh& mesh, const SimplifyOptions& options,
               const std::function<Vec3f(const Vec3f&)>& project)
        : mesh_(mesh), options_(options), project_(project) {
        const size_t nv = mesh.positions.size();
        faces_of_.resize(nv);
        quadric_.resize(nv);
        version_.assign(nv, 0);
        vertex_alive_.assign(nv, 1);
        face_alive_.assign(mesh.triangles.size(), 1);
        for (size_t f = 0; f < mesh.triangles.size(); ++f) {
            const Vec3i& t = mesh.triangles[f];
            for (int k = 0; k < 3; ++k) faces_of_[t[k]].push_back(int(f));
            const Vec3f& p0 = mesh.positions[t[0]];
            const Vec3f c = (mesh.positions[t[1]] - p0).cross(mesh.positions[t[2]] - p0);
            const float len = c.norm();
            if (!(len > 0.0f)) continue;
            const Vec3d n = (c / len).cast<double>();
            Quadric q;
            q.add_plane(n, -n.dot(p0.cast<double>()), 0.5 * len);  // area-weighted plane
            for (int k = 0; k < 3; ++k) quadric_[t[k]] += q;
        }
        alive_faces_ = int64_t(mesh.triangles.size());
    }

    SimplifyStats run() {
        for (size_t f = 0; f < mesh_.triangles.size(); ++f)
            for (int k = 0; k < 3; ++k) {
                const int a = mesh_.triangles[f][k], b = mesh_.triangles[f][(k + 1) % 3];
                if (a < b) push(a, b);  // each manifold edge once (the other side has b > a)
            }
        SimplifyStats stats;
        while (alive_faces_ > options_.target_triangles && !heap_.empty()) {
            const Candidate c = heap_.top();
            heap_.pop();
            if (!vertex_alive_[c.a] || !vertex_alive_[c.b] || version_[c.a] != c.version_a ||
                version_[c.b] != c.version_b)
                continue;
            if (collapse(c.a, c.b, c.target))
                ++stats.collapses;
            else
                ++stats.rejected;
        }
        compact();
        return stats;
    }

private:
    void push(int a, int b) {
        Quadric q = quadric_[a];
        q += quadric_[b];
        const Vec3f& pa = mesh_.positions[a];
        const Vec3f& pb = mesh_.positions[b];
        const Vec3f options[3] = {0.5f * (pa + pb), pa, pb};
        int best = 0;
        double best_cost = q.error(options[0]);
        for (int i = 1; i < 3; ++i) {
            const double e = q.error(options[i]);
            if (e < best_cost) {
                best_cost = e;
                best = i;
            }
        }
        heap_.push({std::max(best_cost, 0.0), a, b, version_[a], version_[b], options[best]});
    }

    void live_faces(int v, std::vector<int>& out) const {
        out.clear();
        for (int f : faces_of_[v])
            if (face_alive_[f]) out.push_back(f);
    }

    bool collapse(int a, int b, Vec3f x) {
        live_faces(a, fa_);
        live_faces(b, fb_);
        // Link condition: the 1-rings of a and b share exactly the two vertices opposite ab.
        ring_a_.clear();
        ring_b_.clear();
        int shared_faces = 0;
        for (int f : fa_) {
            const Vec3i& t = mesh_.triangles[f];
            bool has_b = false;
            for (int k = 0; k < 3; ++k) {
                if (t[k] != a) ring_a_.push_back(t[k]);
                has_b |= t[k] == b;
            }
            shared_faces += has_b;
        }
        if (shared_faces != 2) return false;
        for (int f : fb_)
            for (int k = 0; k < 3; ++k)
                if (mesh_.triangles[f][k] != b) ring_b_.push_back(mesh_.triangles[f][k]);
        std::sort(ring_a_.begin(), ring_a_.end());
        ring_a_.erase(std::unique(ring_a_.begin(), ring_a_.end()), ring_a_.end());
        std::sort(ring_b_.begin(), ring_b_.end());
        ring_b_.erase(std::unique(ring_b_.begin(), ring_b_.end()), ring_b_.end());
        int common = 0;
        for (size_t i = 0, j = 0; i < ring_a_.size() && j < ring_b_.size();) {
            if (ring_a_[i] < ring_b_[j])
                ++i;
            else if (ring_b_[j] < ring_a_[i])
                ++j;
            else {
                ++common;
                ++i;
                ++j;
            }
        }
        // (a and b are in each other's ring; the shared ones exclude them.)
        if (common != 2) return false;

        if (project_) x = project_(x);
        if (!x.allFinite()) return false;

        // Geometry checks on every surviving face around a or b.
        for (const std::vector<int>* faces : {&fa_, &fb_})
            for (int f : *faces) {
                const Vec3i& t = mesh_.triangles[f];
                const bool has_a = t[0] == a || t[1] == a || t[2] == a;
                const bool has_b = t[0] == b || t[1] == b || t[2] == b;
                if (has_a && has_b) continue;  // removed by the collapse
                Vec3f p[3], q[3];
                for (int k = 0; k < 3; ++k) {
                    p[k] = mesh_.positions[t[k]];
                    q[k] = (t[k] == a || t[k] == b) ? x : p[k];
                }
                const Vec3f n_old = (p[1] - p[0]).cross(p[2] - p[0]);
                const Vec3f n_new = (q[1] - q[0]).cross(q[2] - q[0]);
                const float lo = n_old.norm(), ln = n_new.norm();
                if (!(ln > 0.0f)) return false;
                if (lo > 0.0f && n_old.dot(n_new) < options_.min_normal_cosine * lo * ln)
                    return false;
                const float q_new = quality(q[0], q[1], q[2]);
                if (q_new < std::min(options_.min_quality, quality(p[0], p[1], p[2]))) return false;
                if (options_.max_edge_length > 0.0f) {
                    const float l2 = options_.max_edge_length * options_.max_edge_length;
                    for (int k = 0; k < 3; ++k)
                        if ((q[(k + 1) % 3] - q[k]).squaredNorm() > l2 &&
                            (t[k] == a || t[k] == b || t[(k + 1) % 3] == a || t[(k + 1) % 3] == b))
                            return false;
                }
            }

        // Apply: faces with both die; b's faces now use a.
        for (int f : fa_) {
            const Vec3i& t = mesh_.triangles[f];
            if (t[0] == b || t[1] == b || t[2] == b) {
                face_alive_[f] = 0;
                --alive_faces_;
            }
        }
        std::vector<int>& keep = faces_of_[a];
        keep.clear();
        for (int f : fa_)
            if (face_alive_[f]) keep.push_back(f);
        for (int f : fb_) {
            if (!face_alive_[f]) continue;
            Vec3i& t = mesh_.triangles[f];
            for (int k = 0; k < 3; ++k)
                if (t[k] == b) t[k] = a;
            keep.push_back(f);
        }
        faces_of_[b].clear();
        vertex_alive_[b] = 0;
        mesh_.positions[a] = x;
        quadric_[a] += quadric_[b];
        ++version_[a];
        // New candidates for a's edges.
        ring_a_.clear();
        for (int f : keep)
            for (int k = 0; k < 3; ++k)
                if (mesh_.triangles[f][k] != a) ring_a_.push_back(mesh_.triangles[f][k]);
        std::sort(ring_a_.begin(), ring_a_.end());
        ring_a_.erase(std::unique(ring_a_.begin(), ring_a_.end()), ring_a_.end());
        for (int n : ring_a_) push(std::min(a, n), std::max(a, n));
        return true;
    }

    void compact() {
        std::vector<int> remap(mesh_.positions.size(), -1);
        std::vector<Vec3f> positions;
        std::vector<Vec3i> triangles;
        for (size_t f = 0; f < mesh_.triangles.size(); ++f) {
            if (!face_alive_[f]) continue;
            Vec3i t = mesh_.triangles[f];
            for (int k = 0; k < 3; ++k) {
                int& r = remap[t[k]];
                if (r < 0) {
                    r = int(positions.size());
                    positions.push_back(mesh_.positions[t[k]]);
                }
                t[k] = r;
            }
            triangles.push_back(t);
        }
        mesh_.positions.swap(positions);
        mesh_.triangles.swap(triangles);
    }

    IsoMesh& mesh_;
    SimplifyOptions options_;
    const std::function<Vec3f(const Vec3f&)>& project_;
    std::vector<std::vector<int>> faces_of_;
    std::vector<Quadric> quadric_;
    std::vector<uint32_t> version_;
    std::vector<uint8_t> vertex_alive_, face_alive_;
    int64_t alive_faces_ = 0;
    std::priority_queue<Candidate, std::vector<Candidate>, std::greater<Candidate>> heap_;
    std::vector<int> fa_, fb_, ring_a_, ring_b_;
};

}  // namespace

SimplifyStats simplify_mesh(IsoMesh& mesh, const SimplifyOptions& options,
                            const std::function<Vec3f(const Vec3f&)>& project) {
    if (int64_t(mesh.triangles.size()) <= options.target_triangles) return {};
    Simplifier s(mesh, options, project);
    return s.run();
}

}  // namespace lsf::data
