// Line / scatter charts rendered into an RGB Image, for the benchmark reports (PSNR against
// time on a log axis, ablations) that people look at beside the CSVs.
//
// Text (title, axis labels, tick values, legend, point labels) is drawn with OpenImageIO's
// FreeType text renderer and the first DejaVu font found (Debian fonts-dejavu-core, installed by
// scripts/setup.sh). Without a font the chart is still drawn, only without text, and
// plot_chart logs one warning: a missing font must never fail a benchmark.
#pragma once

#include "core/image.h"
#include "core/math.h"

#include <string>
#include <vector>

namespace lsf {

struct PlotSeries {
    std::string label;                      // legend entry
    std::vector<double> x, y;               // same size; non-finite points are skipped
    std::vector<std::string> point_labels;  // empty, or one per point (drawn beside it)
    Vec3f colour = Vec3f(0.1f, 0.3f, 0.85f);
    bool line = true;     // join consecutive points
    bool markers = true;  // a filled dot per point
};

struct PlotSpec {
    std::string title, x_label, y_label;
    bool log_x = false;  // decades on the x axis (x must be > 0; others are skipped)
    int width = 900, height = 560;
    std::vector<PlotSeries> series;
};

// Throws lsf::Error for a size below 160 x 120 or a series whose x, y (or point_labels) sizes
// differ. Axis ranges cover every finite point with a margin.
Image plot_chart(const PlotSpec& spec);

// A distinct colour for series i (a fixed cycle of 12, colour-blind-friendly first, never
// black), and black for the reference series.
Vec3f plot_colour(int i);
Vec3f plot_black();

}  // namespace lsf
