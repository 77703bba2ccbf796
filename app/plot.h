// A small line chart written as an image (OpenImageIO draws the lines and the text), for
// reports people would rather look at than read: log-log for error against time, linear for
// frame times along a path.
#pragma once

#include <glm/vec3.hpp>

#include <string>
#include <utility>
#include <vector>

namespace leapscope {

class StagedFile;

struct PlotSeries {
    std::string label;
    glm::vec3 colour{0.0f};
    bool dashed = false;
    std::vector<std::pair<double, double>> points;  // (x, y)
};

struct PlotLabels {
    std::string title, x, y;
};

struct PlotAxes {
    bool xLog = true, yLog = true;  // logarithmic (decade grid) or linear (round-number grid)
    bool yFromZero = false;         // linear y only: the axis starts at 0 (times, counts)
};

// The TrueType font for text drawn into images (here and in movie overlays): $LEAPSCOPE_FONT, else
// DejaVu Sans where Debian's fonts-dejavu-core puts it; empty when there is none.
std::string textFontPath();

// Writes a width x height line chart with a legend into `out`, an output staged with the
// image's extension (renderer/util/atomic_file.h), which the caller publishes. A logarithmic
// axis leaves out non-positive points; every axis leaves out non-finite ones. Text needs a
// TrueType font: DejaVu Sans (Debian's fonts-dejavu-core) or $LEAPSCOPE_FONT; without one the
// chart has no text. Throws FileError naming the target on failure.
void writePlot(StagedFile& out, const PlotLabels& labels, const std::vector<PlotSeries>& series,
               const PlotAxes& axes, int width = 900, int height = 600);

}  // namespace leapscope
