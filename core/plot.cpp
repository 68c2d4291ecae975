#include "core/plot.h"

#include "core/error.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <filesystem>

namespace lsf {

namespace {

namespace OIIO = OIIO_NAMESPACE;

const std::string& font_path() {
    static const std::string path = [] {
        for (const char* p :
             {"/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
              "/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf",
              "/usr/share/fonts/TTF/DejaVuSans.ttf", "/usr/share/fonts/dejavu/DejaVuSans.ttf"}) {
            std::error_code ec;
            if (std::filesystem::is_regular_file(p, ec)) return std::string(p);
        }
        return std::string();
    }();
    return path;
}

// Decades of room left and right of the outermost points on a log axis.
constexpr double kLogMargin = 0.15;

// Linear or log10 axis mapping with "nice" ticks.
struct Axis {
    double lo = 0, hi = 1;
    bool log = false;
    double map(double v) const {
        const double t = log ? std::log10(v) : v;
        return (t - lo) / (hi - lo);
    }
};

double nice_step(double span, int target_ticks) {
    const double raw = span / std::max(1, target_ticks);
    const double p = std::pow(10.0, std::floor(std::log10(raw)));
    for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
        if (m * p >= raw) return m * p;
    return 10.0 * p;
}

std::string time_tick(double ms) {
    if (ms >= 1000.0) return fmt::format("{:g} s", ms / 1000.0);
    return fmt::format("{:g} ms", ms);
}

class Canvas {
public:
    Canvas(int w, int h) : buf_(OIIO::ImageSpec(w, h, 3, OIIO::TypeDesc::FLOAT)) {
        const float white[3] = {1, 1, 1};
        OIIO::ImageBufAlgo::fill(buf_, white);
    }
    void dot(int x, int y, const Vec3f& c) {
        if (x < 0 || y < 0 || x >= buf_.spec().width || y >= buf_.spec().height) return;
        const float v[3] = {c.x(), c.y(), c.z()};
        buf_.setpixel(x, y, v, 3);
    }
    void line(double x0, double y0, double x1, double y1, const Vec3f& c, int thick = 1) {
        const int n = int(std::max(std::abs(x1 - x0), std::abs(y1 - y0))) + 1;
        for (int i = 0; i <= n; ++i) {
            const double t = double(i) / n;
            const int x = int(std::lround(x0 + t * (x1 - x0)));
            const int y = int(std::lround(y0 + t * (y1 - y0)));
            for (int dy = 0; dy < thick; ++dy)
                for (int dx = 0; dx < thick; ++dx) dot(x + dx - thick / 2, y + dy - thick / 2, c);
        }
    }
    void disc(double cx, double cy, double r, const Vec3f& c) {
        for (int y = int(cy - r) - 1; y <= int(cy + r) + 1; ++y)
            for (int x = int(cx - r) - 1; x <= int(cx + r) + 1; ++x)
                if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r) dot(x, y, c);
    }
    void text(int x, int y, const std::string& s, int size, const Vec3f& c,
              OIIO::ImageBufAlgo::TextAlignX ax = OIIO::ImageBufAlgo::TextAlignX::Left,
              OIIO::ImageBufAlgo::TextAlignY ay = OIIO::ImageBufAlgo::TextAlignY::Baseline) {
        if (font_path().empty() || s.empty()) return;
        const float col[3] = {c.x(), c.y(), c.z()};
        OIIO::ImageBufAlgo::render_text(buf_, x, y, s, size, font_path(), col, ax, ay);
    }
    // Width in pixels of s at `size` (0 without a font).
    int text_width(const std::string& s, int size) const {
        if (font_path().empty() || s.empty()) return 0;
        const OIIO::ROI r = OIIO::ImageBufAlgo::text_size(s, size, font_path());
        return r.defined() ? r.width() : 0;
    }
    Image image() const {
        const auto& sp = buf_.spec();
        Image out = Image::rgb(sp.width, sp.height);
        buf_.get_pixels(OIIO::ROI(0, sp.width, 0, sp.height, 0, 1, 0, 3), OIIO::TypeDesc::FLOAT,
                        out.pixels.data());
        return out;
    }

private:
    OIIO::ImageBuf buf_;
};

}  // namespace

Vec3f plot_colour(int i) {
    // Okabe-Ito (colour-blind safe; its yellow darkened to read as text on white), then darker
    // tones. No black: that is plot_black(), for the reference curve.
    static const std::array<Vec3f, 12> c = {
        Vec3f(0.000f, 0.447f, 0.698f), Vec3f(0.902f, 0.624f, 0.000f), Vec3f(0.000f, 0.620f, 0.451f),
        Vec3f(0.835f, 0.369f, 0.000f), Vec3f(0.800f, 0.475f, 0.655f), Vec3f(0.337f, 0.706f, 0.914f),
        Vec3f(0.60f, 0.10f, 0.10f),    Vec3f(0.40f, 0.45f, 0.05f),    Vec3f(0.15f, 0.15f, 0.50f),
        Vec3f(0.55f, 0.55f, 0.55f),    Vec3f(0.80f, 0.70f, 0.10f),    Vec3f(0.50f, 0.30f, 0.10f)};
    return c[size_t(((i % 12) + 12) % 12)];
}

Vec3f plot_black() { return Vec3f(0.0f, 0.0f, 0.0f); }

Image plot_chart(const PlotSpec& spec) {
    if (spec.width < 160 || spec.height < 120)
        fail("plot", "size {} x {}; expected at least 160 x 120", spec.width, spec.height);
    for (const PlotSeries& s : spec.series) {
        if (s.x.size() != s.y.size())
            fail("plot", "series \"{}\" has {} x and {} y values", s.label, s.x.size(), s.y.size());
        if (!s.point_labels.empty() && s.point_labels.size() != s.x.size())
            fail("plot", "series \"{}\" has {} points and {} point labels", s.label, s.x.size(),
                 s.point_labels.size());
    }
    if (font_path().empty()) {
        static std::atomic<bool> warned{false};
        if (!warned.exchange(true))
            spdlog::warn(
                "plot: no DejaVu font found (Debian package fonts-dejavu-core); charts "
                "are drawn without text");
    }
    auto usable = [&](double x, double y) {
        return std::isfinite(x) && std::isfinite(y) && (!spec.log_x || x > 0);
    };
    Axis ax{1e300, -1e300, spec.log_x}, ay{1e300, -1e300, false};
    for (const PlotSeries& s : spec.series)
        for (size_t i = 0; i < s.x.size(); ++i)
            if (usable(s.x[i], s.y[i])) {
                const double tx = spec.log_x ? std::log10(s.x[i]) : s.x[i];
                ax.lo = std::min(ax.lo, tx), ax.hi = std::max(ax.hi, tx);
                ay.lo = std::min(ay.lo, s.y[i]), ay.hi = std::max(ay.hi, s.y[i]);
            }
    if (ax.lo > ax.hi) ax.lo = 0, ax.hi = 1, ay.lo = 0, ay.hi = 1;  // nothing to draw
    if (spec.log_x) {
        ax.lo -= kLogMargin, ax.hi += kLogMargin;
    } else {
        const double m = std::max(1e-12, 0.05 * (ax.hi - ax.lo));
        ax.lo -= m, ax.hi += m;
    }
    {
        const double m = std::max(0.25, 0.06 * (ay.hi - ay.lo));
        ay.lo -= m, ay.hi += m;
    }

    Canvas cv(spec.width, spec.height);
    const int left = 72, right = spec.width - 24, top = spec.title.empty() ? 20 : 44,
              bottom = spec.height - 56;
    auto X = [&](double v) { return left + (right - left) * ax.map(v); };
    auto Y = [&](double v) { return bottom - (bottom - top) * ay.map(v); };
    const Vec3f ink(0.15f, 0.15f, 0.15f), grid(0.88f, 0.88f, 0.88f);
    using AX = OIIO::ImageBufAlgo::TextAlignX;
    using AY = OIIO::ImageBufAlgo::TextAlignY;

    // Grid and ticks.
    if (spec.log_x) {
        for (int e = int(std::floor(ax.lo)); e <= int(std::ceil(ax.hi)); ++e) {
            const double v = std::pow(10.0, e);
            if (e >= ax.lo && e <= ax.hi) {
                const double x = X(v);
                cv.line(x, top, x, bottom, grid);
                cv.line(x, bottom, x, bottom + 5, ink);
                cv.text(int(x), bottom + 20, time_tick(v), 13, ink, AX::Center);
            }
            // Minor ticks; under two decades of span, 2x and 5x get a grid line and a label.
            const bool narrow = ax.hi - ax.lo < 2.0;
            for (int k = 2; k < 10; ++k)
                if (std::log10(k * v) >= ax.lo && std::log10(k * v) <= ax.hi) {
                    const double xm = X(k * v);
                    if (narrow && (k == 2 || k == 5)) {
                        cv.line(xm, top, xm, bottom, grid);
                        cv.text(int(xm), bottom + 20, time_tick(k * v), 13, ink, AX::Center);
                    }
                    cv.line(xm, bottom, xm, bottom + 3, ink);
                }
        }
    } else {
        const double st = nice_step(ax.hi - ax.lo, 8);
        for (double v = std::ceil(ax.lo / st) * st; v <= ax.hi; v += st) {
            const double x = X(v);
            cv.line(x, top, x, bottom, grid);
            cv.line(x, bottom, x, bottom + 5, ink);
            cv.text(int(x), bottom + 20, fmt::format("{:g}", v), 13, ink, AX::Center);
        }
    }
    {
        const double st = nice_step(ay.hi - ay.lo, 8);
        for (double v = std::ceil(ay.lo / st) * st; v <= ay.hi; v += st) {
            const double y = Y(v);
            cv.line(left, y, right, y, grid);
            cv.line(left - 5, y, left, y, ink);
            cv.text(left - 8, int(y), fmt::format("{:g}", v), 13, ink, AX::Right, AY::Center);
        }
    }
    cv.line(left, bottom, right, bottom, ink);
    cv.line(left, top, left, bottom, ink);
    cv.line(right, top, right, bottom, ink);
    cv.line(left, top, right, top, ink);
    cv.text(spec.width / 2, 28, spec.title, 17, ink, AX::Center);
    cv.text((left + right) / 2, spec.height - 14, spec.x_label, 14, ink, AX::Center);
    cv.text(8, top - 8, spec.y_label, 14, ink);

    // Series, then the legend on top (bottom right, where PSNR-vs-time curves leave room).
    for (const PlotSeries& s : spec.series) {
        bool have_prev = false;
        double px = 0, py = 0;
        for (size_t i = 0; i < s.x.size(); ++i) {
            if (!usable(s.x[i], s.y[i])) {
                have_prev = false;
                continue;
            }
            const double x = X(s.x[i]), y = Y(s.y[i]);
            if (s.line && have_prev) cv.line(px, py, x, y, s.colour, 2);
            px = x, py = y, have_prev = true;
        }
        for (size_t i = 0; i < s.x.size(); ++i) {
            if (!usable(s.x[i], s.y[i])) continue;
            const double x = X(s.x[i]), y = Y(s.y[i]);
            if (s.markers) cv.disc(x, y, 4.5, s.colour);
            if (!s.point_labels.empty()) {
                // Right of the point, or left of it where the label would leave the frame.
                const int w = cv.text_width(s.point_labels[i], 12);
                const int lx = int(x) + 7 + w < right - 2 ? int(x) + 7 : int(x) - 7 - w;
                cv.text(lx, int(y) - 7, s.point_labels[i], 12, s.colour);
            }
        }
    }
    int legend_width = 0, entries = 0;
    for (const PlotSeries& s : spec.series)
        if (!s.label.empty())
            legend_width = std::max(legend_width, cv.text_width(s.label, 13)), ++entries;
    int ly = bottom - 12 - 20 * (entries - 1);
    for (const PlotSeries& s : spec.series) {
        if (s.label.empty()) continue;
        const int lx = right - 12 - 30 - std::max(legend_width, 120);
        if (s.line) cv.line(lx, ly - 5, lx + 22, ly - 5, s.colour, 2);
        if (s.markers) cv.disc(lx + 11, ly - 5, 4.5, s.colour);
        cv.text(lx + 30, ly, s.label, 13, ink);
        ly += 20;
    }
    return cv.image();
}

}  // namespace lsf
