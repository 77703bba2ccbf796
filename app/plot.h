// A small log-log line chart written as an image (OpenImageIO draws the lines and the text),
// for reports people would rather look at than read.
#pragma once

#include <glm/vec3.hpp>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace leapscope {

struct PlotSeries {
    std::string label;
    glm::vec3 colour{0.0f};
    bool dashed = false;
    std::vector<std::pair<double, double>> points;  // (x, y), both > 0
};

struct PlotLabels {
    std::string title, x, y;
};

// Writes a width x height chart with logarithmic axes (decade grid lines) and a legend.
// Non-positive or non-finite points are left out. Text needs a TrueType font: DejaVu Sans
// (Debian's fonts-dejavu-core) or $LEAPSCOPE_FONT; without one the chart has no text.
// Atomic like every output. Throws std::runtime_error naming the file on failure.
void writeLogLogPlot(const std::filesystem::path& file, const PlotLabels& labels,
                     const std::vector<PlotSeries>& series, int width = 900, int height = 600);

}  // namespace leapscope
