#include "core/distribution.h"

#include "core/error.h"
#include "core/parallel.h"

#include <algorithm>
#include <cmath>

namespace lsf {

namespace {

// Largest double / float below 1, so that sampled positions stay inside [0, 1).
constexpr double kOneMinusEpsilon = 0x1.fffffffffffffp-1;
constexpr float kOneMinusEpsilonF = 0x1.fffffep-1f;

// Index k with cdf[k] <= u < cdf[k + 1] (cdf non-decreasing, cdf.front() = 0, cdf.back() = 1,
// u in [0, 1)), and the fraction of u within that bin. The bin always has cdf[k + 1] > cdf[k],
// so a bin whose f is 0 is never returned.
std::pair<int, double> invert_cdf(std::span<const double> cdf, double u) {
    const auto it = std::upper_bound(cdf.begin(), cdf.end(), u);
    const int n = int(cdf.size()) - 1;
    const int k = std::clamp(int(it - cdf.begin()) - 1, 0, n - 1);
    const double width = cdf[size_t(k) + 1] - cdf[size_t(k)];
    const double du = width > 0.0 ? (u - cdf[size_t(k)]) / width : 0.0;
    return {k, std::clamp(du, 0.0, kOneMinusEpsilon)};
}

// Fills cdf (size n + 1) from non-negative f with positive finite sum.
template <typename T>
void build_cdf(std::span<const T> f, double sum, double* cdf) {
    const size_t n = f.size();
    double running = 0.0;
    cdf[0] = 0.0;
    for (size_t i = 0; i < n; ++i) {
        running += double(f[i]);
        cdf[i + 1] = running / sum;
    }
    cdf[n] = 1.0;
}

double clamp_u(float u) { return std::clamp(double(u), 0.0, kOneMinusEpsilon); }

}  // namespace

// ---------------------------------------------------------------------------------------------
// Distribution1D

Distribution1D::Distribution1D(std::span<const double> f) : f_(f.begin(), f.end()) {
    if (f_.empty()) fail("Distribution1D", "f is empty; expected at least one value");
    double sum = 0.0;
    for (size_t i = 0; i < f_.size(); ++i) {
        if (!std::isfinite(f_[i]) || f_[i] < 0.0)
            fail("Distribution1D", "f[{}] is {}; expected finite and >= 0", i, f_[i]);
        sum += f_[i];
    }
    if (!std::isfinite(sum)) fail("Distribution1D", "sum of f overflows double");
    if (sum == 0.0) {
        fallback_ = true;
        std::fill(f_.begin(), f_.end(), 1.0);
        sum = double(f_.size());
    }
    integral_ = sum / double(f_.size());
    cdf_.resize(f_.size() + 1);
    build_cdf<double>(f_, sum, cdf_.data());
}

Distribution1D::Sample Distribution1D::sample(float u) const {
    const auto [k, du] = invert_cdf(cdf_, clamp_u(u));
    const float x = std::min(float((k + du) / double(f_.size())), kOneMinusEpsilonF);
    return {x, float(f_[size_t(k)] / integral_), k};
}

int Distribution1D::sample_discrete(float u, double* pmf_out) const {
    const int k = invert_cdf(cdf_, clamp_u(u)).first;
    if (pmf_out) *pmf_out = pmf(k);
    return k;
}

float Distribution1D::pdf(float x) const {
    if (!(x >= 0.0f && x < 1.0f) || f_.empty()) return 0.0f;
    const int k = std::min(int(x * float(f_.size())), int(f_.size()) - 1);
    return float(f_[size_t(k)] / integral_);
}

double Distribution1D::pmf(int index) const {
    if (index < 0 || index >= size()) return 0.0;
    return f_[size_t(index)] / (integral_ * double(f_.size()));
}

// ---------------------------------------------------------------------------------------------
// Distribution2D

Distribution2D::Distribution2D(std::span<const float> f, int nu, int nv) : nu_(nu), nv_(nv) {
    if (nu < 1 || nv < 1) fail("Distribution2D", "size {} x {}; expected >= 1 x 1", nu, nv);
    if (f.size() != size_t(nu) * size_t(nv))
        fail("Distribution2D", "f has {} values; expected nu * nv = {}", f.size(),
             size_t(nu) * size_t(nv));
    f_.assign(f.begin(), f.end());
    bool any_positive = false;
    for (size_t i = 0; i < f_.size(); ++i) {
        if (!std::isfinite(f_[i]) || f_[i] < 0.0f)
            fail("Distribution2D", "f[{}] (row {}, column {}) is {}; expected finite and >= 0", i,
                 i / size_t(nu), i % size_t(nu), f_[i]);
        any_positive |= f_[i] > 0.0f;
    }
    if (!any_positive) std::fill(f_.begin(), f_.end(), 1.0f);

    conditional_cdf_.resize(size_t(nv) * size_t(nu + 1));
    row_integral_.resize(static_cast<size_t>(nv));
    parallel_for(0, nv, 16, [&](int64_t j) {
        std::span<const float> row(f_.data() + j * nu, size_t(nu));
        double sum = 0.0;
        for (float x : row) sum += double(x);
        double* cdf = conditional_cdf_.data() + j * (nu + 1);
        if (sum > 0.0) {
            build_cdf<float>(row, sum, cdf);
        } else {  // never sampled (marginal 0); uniform keeps the table well formed
            for (int i = 0; i <= nu; ++i) cdf[i] = double(i) / nu;
        }
        row_integral_[size_t(j)] = sum / nu;
    });
    marginal_ = Distribution1D(row_integral_);
}

Distribution2D::Sample Distribution2D::sample(const Vec2f& u) const {
    const Distribution1D::Sample row = marginal_.sample(u.y());
    const std::span<const double> cdf(conditional_cdf_.data() + size_t(row.index) * (nu_ + 1),
                                      size_t(nu_) + 1);
    const auto [col, du] = invert_cdf(cdf, clamp_u(u.x()));
    const float x = std::min(float((col + du) / double(nu_)), kOneMinusEpsilonF);
    const double f = f_[size_t(row.index) * nu_ + col];
    return {Vec2f(x, row.x), float(f / marginal_.integral())};
}

float Distribution2D::pdf(const Vec2f& uv) const {
    if (!(uv.x() >= 0.0f && uv.x() < 1.0f && uv.y() >= 0.0f && uv.y() < 1.0f) || f_.empty())
        return 0.0f;
    const int i = std::min(int(uv.x() * float(nu_)), nu_ - 1);
    const int j = std::min(int(uv.y() * float(nv_)), nv_ - 1);
    return float(double(f_[size_t(j) * nu_ + i]) / marginal_.integral());
}

// ---------------------------------------------------------------------------------------------
// EnvSampler

EnvSampler::EnvSampler(const EnvMap& env) : env_(&env) {
    if (env.empty()) fail("EnvSampler", "environment map is empty");
    const int W = env.width(), H = env.height();
    const Image& image = env.image();

    // Luminance, then the pixel-area mean of the bilinear interpolant: [1/8, 3/4, 1/8] along u
    // (wrapping) and along v (clamped, as eval clamps). Unscaled: the scale cancels in the pdf.
    // Each row recomputes its three source rows' u-filtered luminance, so no full-size
    // temporaries are needed (an 8192 x 4096 map would need 0.5 GB of them).
    auto filtered_row = [&](int j, std::vector<double>& lum, std::vector<double>& out) {
        for (int i = 0; i < W; ++i)
            lum[size_t(i)] = luminance(Vec3d(image.rgb_at(i, j).cast<double>()));
        for (int i = 0; i < W; ++i) {
            const int il = i == 0 ? W - 1 : i - 1, ir = i + 1 == W ? 0 : i + 1;
            out[size_t(i)] =
                0.125 * lum[size_t(il)] + 0.75 * lum[size_t(i)] + 0.125 * lum[size_t(ir)];
        }
    };
    std::vector<float> weight(size_t(W) * H);
    std::vector<double> row_sum(static_cast<size_t>(H));
    parallel_for(0, H, 16, [&](int64_t j) {
        const int jt = std::max(int(j) - 1, 0), jb = std::min(int(j) + 1, H - 1);
        std::vector<double> lum(static_cast<size_t>(W)), top(static_cast<size_t>(W)),
            mid(static_cast<size_t>(W)), bottom(static_cast<size_t>(W));
        filtered_row(jt, lum, top);
        filtered_row(int(j), lum, mid);
        filtered_row(jb, lum, bottom);
        const double sin_theta = std::sin(kPi * (double(j) + 0.5) / H);
        double sum = 0.0;
        for (int i = 0; i < W; ++i) {
            const double l =
                0.125 * top[size_t(i)] + 0.75 * mid[size_t(i)] + 0.125 * bottom[size_t(i)];
            weight[size_t(j) * W + i] = float(l * sin_theta);
            sum += l;
        }
        row_sum[size_t(j)] = sum;
    });
    double total = 0.0;
    for (double s : row_sum) total += s;
    uniform_fallback_ = !(total > 0.0) || env.scale() == 0.0f;
    if (uniform_fallback_) {
        // Black map: weight sin(theta) makes the solid-angle density uniform, 1 / (4 pi).
        for (int j = 0; j < H; ++j) {
            const float sin_theta = float(std::sin(kPi * (double(j) + 0.5) / H));
            std::fill(weight.begin() + size_t(j) * W, weight.begin() + size_t(j + 1) * W,
                      sin_theta);
        }
    }
    distribution_ = Distribution2D(weight, W, H);
}

EnvSampler::Sample EnvSampler::sample(const Vec2f& u) const {
    LSF_CHECK(env_ != nullptr);
    const Distribution2D::Sample s = distribution_.sample(u);
    const Vec3f wi = env_->to_world(equirect_to_direction(s.uv.x(), s.uv.y()));
    // d omega = 2 pi^2 sin(theta) du dv.
    const double sin_theta = std::sin(kPi * double(s.uv.y()));
    const float pdf = sin_theta > 0.0 ? float(s.pdf / (2.0 * kPi * kPi * sin_theta)) : 0.0f;
    return {wi, pdf, env_->eval(wi)};
}

float EnvSampler::pdf(const Vec3f& wi) const {
    LSF_CHECK(env_ != nullptr);
    if (!wi.allFinite()) return 0.0f;
    const Vec2f uv = direction_to_equirect(env_->to_map(wi));
    // sin(theta) from x and z rather than sqrt(1 - y^2): near the poles a float y rounds to 1
    // while x and z still carry the true (tiny) distance from the axis.
    const Vec3d w = wi.cast<double>();
    const double norm = w.norm();
    const double sin_theta = norm > 0.0 ? std::hypot(w.x(), w.z()) / norm : 0.0;
    if (!(sin_theta > 0.0)) return 0.0f;
    return float(distribution_.pdf(uv) / (2.0 * kPi * kPi * sin_theta));
}

}  // namespace lsf
