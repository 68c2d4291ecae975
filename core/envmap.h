// Environment maps: an equirectangular RGB radiance image plus a rotation about +Y and a scale.
//
// Conventions (DESIGN.md section 3):
//   - map direction d -> u = 0.5 + atan2(d.x, -d.z) / (2 pi), v = acos(d.y) / pi; row 0 is the
//     zenith, pixel (i, j) has centre ((i + 0.5) / W, (j + 0.5) / H).
//   - rotation: the world radiance is L_world(w) = scale * L_map(rotate_y(w, -rotation_deg)),
//     i.e. a feature at map direction d appears in the world at rotate_y(d, +rotation_deg).
//   - radiance is linear Rec.709 RGB, W sr^-1 m^-2 per channel (arbitrary absolute units).
//
// Pixel solid angle. DESIGN.md gives Omega_j = (2 pi / W)(pi / H) sin(theta_j), the midpoint
// rule for the row's band. We use the exact band area instead,
//   Omega_j = (2 pi / W)(cos theta_top - cos theta_bottom) = (2 pi / W) 2 sin(theta_j) sin(pi/2H),
// which is the DESIGN value times the row-independent factor sin(pi/2H) / (pi/2H) (1 - 4e-7 at
// H = 1024). Relative weights are therefore identical, but the rows sum to exactly 4 pi for any
// H, so a 1 x 1 constant map has energy 4 pi L (the midpoint rule would give 2 pi^2 L) and
// area-correct downsampling conserves energy exactly.
//
// Every pixel of an EnvMap is finite, >= 0 and, times the scale, <= kMaxImageValue (1e18;
// checked on construction and by set_scale); eval never returns NaN. Any size from 1 x 1
// upward works. Loading applies the bad pixel policy of core/image.h first (NaN / Inf /
// negative / overflowing pixels), so every renderer sees the same map.
#pragma once

#include "core/image.h"
#include "core/math.h"

#include <filesystem>

namespace lsf {

class EnvMap {
public:
    EnvMap() = default;  // empty: eval() returns 0, energy() is 0

    // `image` must have 1 (grey), 3 (RGB) or 4 (RGBA, alpha dropped) channels and only finite
    // values in [0, kMaxImageValue]; throws lsf::Error("EnvMap", ...) otherwise. `scale` must be
    // finite and >= 0 with scale x the brightest value <= kMaxImageValue, `rotation_deg` finite.
    explicit EnvMap(Image image, float rotation_deg = 0.0f, float scale = 1.0f);

    // A uniform environment: radiance L from every direction (a 1 x 1 map).
    static EnvMap constant(const Vec3f& L);

    // Loads an HDRI (EXR, HDR, or any format lsf::load_image reads) as RGB. Bad pixels are
    // sanitised by the policy of core/image.h and counted in `report` (or rejected with
    // options.strict). Throws lsf::Error naming the file for unreadable files, a file with no
    // finite pixel, or a bad rotation / scale.
    static EnvMap load(const std::filesystem::path& path, float rotation_deg = 0.0f,
                       float scale = 1.0f, const ImageLoadOptions& options = {},
                       ImageLoadReport* report = nullptr);

    bool empty() const { return image_.empty(); }
    int width() const { return image_.width; }
    int height() const { return image_.height; }
    const Image& image() const { return image_; }  // unscaled map-space pixels, RGB
    float rotation_deg() const { return rotation_deg_; }
    float scale() const { return scale_; }
    void set_rotation_deg(float deg);
    void set_scale(float scale);

    // Radiance arriving from world direction `dir` (unit length): bilinear between pixel centres,
    // wrapping in u and clamping in v, times scale. Non-finite directions give 0.
    Vec3f eval(const Vec3f& dir) const;
    // eval in two steps, for reading several maps of one rotation in one direction (the
    // prefilter's pyramid): the direction's map coordinates (NaN for a non-finite direction),
    // then the bilinear read there (0 at non-finite coordinates). eval(d) = eval_uv(map_uv(d)).
    Vec2f map_uv(const Vec3f& dir) const { return direction_to_equirect(to_map(dir)); }
    Vec3f eval_uv(const Vec2f& uv) const;
    // eval_uv with its row part taken once, for many reads at one v (the prefilter reads a
    // row's lobe at every column): eval_uv(uv) = eval_row(row_of(uv.y()), uv.x()) for finite uv.
    struct Row {
        int j0 = 0, j1 = 0;
        float fy = 0.0f;
    };
    Row row_of(float v) const;
    Vec3f eval_row(const Row& row, float u) const;

    // Scaled radiance of pixel (i, j) (column i, row j), no filtering.
    Vec3f pixel(int i, int j) const { return scale_ * image_.rgb_at(i, j); }

    // World direction through the centre of pixel (i, j).
    Vec3f pixel_direction(int i, int j) const;

    // World <-> map frame.
    Vec3f to_world(const Vec3f& map_dir) const { return to_world_(map_dir); }
    Vec3f to_map(const Vec3f& world_dir) const { return to_map_(world_dir); }

    // Exact solid angle (sr) of a pixel in row j of a width x height map (see the header note).
    static double pixel_solid_angle(int j, int width, int height);
    double pixel_solid_angle(int j) const { return pixel_solid_angle(j, width(), height()); }

    // Integral of L over the sphere, sum_ij L_ij Omega_j, accumulated in double (RGB). Rotation
    // does not change it; scale multiplies it. Deterministic for any thread count.
    Vec3d energy() const;

    // Area-correct resampling to h x w (down or up): each target pixel is the solid-angle
    // weighted mean of the source pixels it overlaps, fractional overlaps weighted by their exact
    // area. Conserves energy() up to float rounding of the result. Rotation and scale are kept.
    // Throws lsf::Error for h < 1 or w < 1.
    EnvMap downsample(int h, int w) const;

private:
    Image image_;             // RGB, map frame, unscaled
    float max_pixel_ = 0.0f;  // largest channel value of image_
    float rotation_deg_ = 0.0f;
    RotationY to_world_, to_map_;  // by rotation_deg_ and by -rotation_deg_
    float scale_ = 1.0f;
};

}  // namespace lsf
