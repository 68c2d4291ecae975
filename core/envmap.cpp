#include "core/envmap.h"

#include "core/error.h"
#include "core/parallel.h"

#include <cmath>
#include <vector>

namespace lsf {

namespace {

// Converts to 3-channel RGB and checks every value is finite and >= 0.
Image to_checked_rgb(Image image) {
    if (image.empty()) return Image();
    const int c = image.channels;
    if (c != 1 && c != 3 && c != 4)
        fail("EnvMap", "image has {} channels; expected 1 (grey), 3 (RGB) or 4 (RGBA)", c);
    if (int64_t(image.pixels.size()) != image.pixel_count() * c)
        fail("EnvMap", "image holds {} values; expected width * height * channels = {}",
             image.pixels.size(), image.pixel_count() * c);
    for (int64_t p = 0; p < image.pixel_count(); ++p) {
        for (int k = 0; k < c; ++k) {
            const float x = image.pixels[size_t(p * c + k)];
            if (!std::isfinite(x) || x < 0.0f || x > kMaxImageValue)
                fail("EnvMap",
                     "pixel ({}, {}) channel {} is {}; expected finite, >= 0 and <= {} "
                     "(lsf::sanitize_pixels applies the loaders' policy to such values)",
                     p % image.width, p / image.width, k, x, kMaxImageValue);
        }
    }
    if (c == 3) return image;
    Image rgb = Image::rgb(image.width, image.height);
    for (int64_t p = 0; p < image.pixel_count(); ++p) {
        const float* src = image.pixels.data() + p * c;
        float* dst = rgb.pixels.data() + p * 3;
        for (int k = 0; k < 3; ++k) dst[k] = c == 1 ? src[0] : src[k];
    }
    return rgb;
}

void check_rotation(const std::string& where, float deg) {
    if (!std::isfinite(deg)) fail(where, "rotation_deg is {}; expected a finite angle", deg);
}

// The scaled radiance must stay within kMaxImageValue, like every stored pixel.
void check_scale(const std::string& where, float scale, float max_pixel) {
    if (!std::isfinite(scale) || scale < 0.0f)
        fail(where, "scale is {}; expected finite and >= 0", scale);
    if (double(scale) * double(max_pixel) > double(kMaxImageValue))
        fail(where,
             "scale {} x brightest pixel value {} = {:g} exceeds the largest radiance lsf "
             "renders ({:g}); expected a smaller scale",
             scale, max_pixel, double(scale) * double(max_pixel), double(kMaxImageValue));
}

float max_value(const Image& image) {
    float m = 0.0f;
    for (float x : image.pixels) m = std::max(m, x);
    return m;
}

// 2 sin((a + b) / 2) sin((b - a) / 2) = cos a - cos b without the cancellation near the poles.
double band_area(double theta_a, double theta_b) {
    return 2.0 * std::sin(0.5 * (theta_a + theta_b)) * std::sin(0.5 * (theta_b - theta_a));
}

}  // namespace

EnvMap::EnvMap(Image image, float rotation_deg, float scale)
    : image_(to_checked_rgb(std::move(image))),
      max_pixel_(max_value(image_)),
      rotation_deg_(rotation_deg),
      to_world_(rotation_deg),
      to_map_(-rotation_deg),
      scale_(scale) {
    check_rotation("EnvMap", rotation_deg);
    check_scale("EnvMap", scale, max_pixel_);
}

EnvMap EnvMap::constant(const Vec3f& L) {
    Image image = Image::rgb(1, 1);
    image.set_rgb(0, 0, L);
    return EnvMap(std::move(image));
}

EnvMap EnvMap::load(const std::filesystem::path& path, float rotation_deg, float scale,
                    const ImageLoadOptions& options, ImageLoadReport* report) {
    const std::string where = path.string();
    check_rotation(where, rotation_deg);
    check_scale(where, scale, 0.0f);
    ImageLoadOptions opts = options;
    opts.keep_alpha = false;  // radiance only
    Image image = load_image(path, opts, report);
    if (image.empty()) fail(where, "image is empty; expected at least 1 x 1 pixels");
    check_scale(where, scale, max_value(image));
    return EnvMap(std::move(image), rotation_deg, scale);
}

void EnvMap::set_rotation_deg(float deg) {
    check_rotation("EnvMap", deg);
    rotation_deg_ = deg;
    to_world_ = RotationY(deg);
    to_map_ = RotationY(-deg);
}

void EnvMap::set_scale(float scale) {
    check_scale("EnvMap", scale, max_pixel_);
    scale_ = scale;
}

Vec3f EnvMap::eval(const Vec3f& dir) const {
    if (image_.empty()) return Vec3f::Zero();
    return eval_uv(map_uv(dir));
}

Vec3f EnvMap::eval_uv(const Vec2f& uv) const {
    if (image_.empty()) return Vec3f::Zero();
    if (!std::isfinite(uv.x()) || !std::isfinite(uv.y())) return Vec3f::Zero();
    return eval_row(row_of(uv.y()), uv.x());
}

// Pixel centres sit at half-integers: coordinates are shifted so that integers are centres.
EnvMap::Row EnvMap::row_of(float v) const {
    const int H = image_.height;
    const float y = v * float(H) - 0.5f;
    const float y0f = std::floor(y);
    return {std::clamp(int(y0f), 0, H - 1), std::clamp(int(y0f) + 1, 0, H - 1), y - y0f};
}

Vec3f EnvMap::eval_row(const Row& row, float u) const {
    const int W = image_.width;
    const float x = u * float(W) - 0.5f;
    const float x0f = std::floor(x);
    const float fx = x - x0f;
    // Wrapped column: one step covers the uvs in [-1, 2) (a lookup's, or a turned one's)
    // without the division of %.
    int i0 = int(x0f);
    if (i0 < 0) i0 += W;
    if (i0 >= W) i0 -= W;
    if (i0 < 0 || i0 >= W) {
        i0 = int(x0f) % W;
        if (i0 < 0) i0 += W;
    }
    const int i1 = i0 + 1 == W ? 0 : i0 + 1;
    const Vec3f top = (1.0f - fx) * image_.rgb_at(i0, row.j0) + fx * image_.rgb_at(i1, row.j0);
    const Vec3f bottom = (1.0f - fx) * image_.rgb_at(i0, row.j1) + fx * image_.rgb_at(i1, row.j1);
    return scale_ * ((1.0f - row.fy) * top + row.fy * bottom);
}

Vec3f EnvMap::pixel_direction(int i, int j) const {
    return to_world(equirect_to_direction((float(i) + 0.5f) / float(width()),
                                          (float(j) + 0.5f) / float(height())));
}

double EnvMap::pixel_solid_angle(int j, int width, int height) {
    const double dtheta = kPi / height;
    return (kTwoPi / width) * band_area(j * dtheta, (j + 1) * dtheta);
}

Vec3d EnvMap::energy() const {
    if (image_.empty()) return Vec3d::Zero();
    const int W = image_.width, H = image_.height;
    // Per-row sums in parallel, then reduced in row order: bit-identical for any thread count.
    std::vector<Vec3d> rows(static_cast<size_t>(H), Vec3d::Zero());
    parallel_for(0, H, 8, [&](int64_t j) {
        Vec3d sum = Vec3d::Zero();
        const float* p = image_.at(0, int(j));
        for (int i = 0; i < W; ++i, p += 3) sum += Vec3d(p[0], p[1], p[2]);
        rows[size_t(j)] = sum * pixel_solid_angle(int(j), W, H);
    });
    Vec3d total = Vec3d::Zero();
    for (const Vec3d& r : rows) total += r;
    return double(scale_) * total;
}

EnvMap EnvMap::downsample(int h, int w) const {
    if (h < 1 || w < 1)
        fail("EnvMap::downsample", "target size {} x {} (h x w); expected >= 1", h, w);
    if (image_.empty()) fail("EnvMap::downsample", "source map is empty");
    const int W = image_.width, H = image_.height;

    // Overlaps are computed in integer units so the weights are exact rationals: along u the
    // circle is W * w units (source pixel = w units, target pixel = W units); along theta the
    // half-circle is H * h units.
    struct Tap {
        int index;
        double weight;
    };
    auto overlaps = [](int64_t n_src, int64_t n_dst, int64_t k) {
        // A source pixel is n_dst units long and a target pixel n_src units, so both tile
        // [0, n_src n_dst). Returns the source pixels s whose [s n_dst, (s+1) n_dst) meets
        // target k's [k n_src, (k+1) n_src), with the overlap length.
        std::vector<std::pair<int, int64_t>> taps;  // (source index, overlap length)
        const int64_t lo = k * n_src, hi = (k + 1) * n_src;
        for (int64_t s = lo / n_dst; s * n_dst < hi && s < n_src; ++s) {
            const int64_t a = std::max(lo, s * n_dst), b = std::min(hi, (s + 1) * n_dst);
            if (b > a) taps.emplace_back(int(s), b - a);
        }
        return taps;
    };

    // u: overlap length / target length (box filter; the solid angle factor is 1 along u).
    std::vector<std::vector<Tap>> u_taps(static_cast<size_t>(w));
    for (int I = 0; I < w; ++I)
        for (auto [i, len] : overlaps(W, w, I)) u_taps[size_t(I)].push_back({i, double(len) / W});

    // theta: band area of the overlap / band area of the target row.
    const double unit = kPi / (double(H) * double(h));
    std::vector<std::vector<Tap>> v_taps(static_cast<size_t>(h));
    for (int J = 0; J < h; ++J) {
        const double target = band_area(double(J) * H * unit, double(J + 1) * H * unit);
        const int64_t lo = int64_t(J) * H;
        for (auto [j, len] : overlaps(H, h, J)) {
            const int64_t a = std::max(lo, int64_t(j) * h);
            const double area = band_area(double(a) * unit, double(a + len) * unit);
            v_taps[size_t(J)].push_back({j, target > 0.0 ? area / target : double(len) / H});
        }
    }

    Image out = Image::rgb(w, h);
    parallel_for(0, h, 1, [&](int64_t J) {
        std::vector<Vec3d> row(static_cast<size_t>(w), Vec3d::Zero());
        for (const Tap& tv : v_taps[size_t(J)]) {
            for (int I = 0; I < w; ++I) {
                Vec3d sum = Vec3d::Zero();
                for (const Tap& tu : u_taps[size_t(I)])
                    sum += tu.weight * image_.rgb_at(tu.index, tv.index).cast<double>();
                row[size_t(I)] += tv.weight * sum;
            }
        }
        for (int I = 0; I < w; ++I) out.set_rgb(I, int(J), row[size_t(I)].cast<float>());
    });
    return EnvMap(std::move(out), rotation_deg_, scale_);
}

}  // namespace lsf
