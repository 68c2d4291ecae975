#include "core/error.h"
#include "core/plot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

namespace {

int count_colour(const lsf::Image& img, const lsf::Vec3f& c, int x0, int y0, int x1, int y1) {
    int n = 0;
    for (int y = std::max(0, y0); y < std::min(img.height, y1); ++y)
        for (int x = std::max(0, x0); x < std::min(img.width, x1); ++x)
            if ((img.rgb_at(x, y) - c).cwiseAbs().maxCoeff() < 1e-3f) ++n;
    return n;
}

TEST(Plot, LogAxisPutsEachPointWhereItsDecadeIs) {
    lsf::PlotSpec spec;
    spec.log_x = true;
    const lsf::Vec3f red(1, 0, 0), green(0, 0.8f, 0);
    // x spans 1 .. 1000: the axis covers log10 x in [-0.15, 3.15] (0.15 decades of margin).
    spec.series.push_back({"a", {1, 10, 100, 1000}, {20, 25, 30, 35}, {}, red, false, true});
    spec.series.push_back({"", {100}, {20}, {}, green, false, true});
    const lsf::Image img = lsf::plot_chart(spec);
    ASSERT_EQ(img.width, spec.width);
    ASSERT_EQ(img.height, spec.height);
    int n_red = 0, sum_x = 0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x)
            if ((img.rgb_at(x, y) - red).cwiseAbs().maxCoeff() < 1e-3f) ++n_red, sum_x += x;
    ASSERT_GT(n_red, 4 * 40);  // four dots (the legend draws another)
    // The green dot: at x(100), at the bottom of the y range.
    const int left = 72, right = spec.width - 24;
    const int gx = int(std::lround(left + (right - left) * (2.0 + 0.15) / 3.3));
    EXPECT_GT(count_colour(img, green, gx - 6, 0, gx + 7, img.height), 40);
    EXPECT_EQ(count_colour(img, green, 0, 0, gx - 8, img.height), 0);
    EXPECT_EQ(count_colour(img, green, gx + 9, 0, img.width, img.height), 0);
}

TEST(Plot, SkipsNonFiniteAndNonPositiveLogPoints) {
    lsf::PlotSpec spec;
    spec.log_x = true;
    const lsf::Vec3f blue(0, 0, 1);
    spec.series.push_back({"", {-1, 0, NAN, 10}, {1, 2, 3, NAN}, {}, blue, true, true});
    const lsf::Image img = lsf::plot_chart(spec);  // nothing usable: an empty frame, no throw
    EXPECT_EQ(count_colour(img, blue, 0, 0, img.width, img.height), 0);
    for (float v : img.pixels) EXPECT_TRUE(std::isfinite(v));
}

TEST(Plot, DrawsTextWhenAFontIsInstalled) {
    if (!std::filesystem::exists("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"))
        GTEST_SKIP() << "fonts-dejavu-core not installed";
    lsf::PlotSpec spec;
    spec.series.push_back({"", {0, 1}, {0, 1}, {}, lsf::Vec3f(1, 0, 0), true, false});
    const lsf::Image blank = lsf::plot_chart(spec);
    spec.title = "A TITLE OF SOME LENGTH";
    const lsf::Image titled = lsf::plot_chart(spec);
    int changed = 0;
    for (int y = 0; y < 40; ++y)
        for (int x = 0; x < titled.width; ++x)
            changed += (titled.rgb_at(x, y) - blank.rgb_at(x, y)).cwiseAbs().maxCoeff() > 0.1f;
    EXPECT_GT(changed, 100);
}

TEST(Plot, RejectsMismatchedSeriesAndTinySizes) {
    lsf::PlotSpec spec;
    spec.series.push_back({"bad", {1, 2}, {1}, {}, lsf::Vec3f(0, 0, 0), true, true});
    EXPECT_THROW(lsf::plot_chart(spec), lsf::Error);
    spec.series[0].y = {1, 2};
    spec.series[0].point_labels = {"one"};
    EXPECT_THROW(lsf::plot_chart(spec), lsf::Error);
    spec.series[0].point_labels.clear();
    spec.width = 100;
    EXPECT_THROW(lsf::plot_chart(spec), lsf::Error);
}

}  // namespace
