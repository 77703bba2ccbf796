#include "app/plot.h"

#include "renderer/image.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

namespace leapscope {

std::string textFontPath() {
    if (const char* f = std::getenv("LEAPSCOPE_FONT")) return f;
    const char* candidates[] = {"/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                                "/usr/share/fonts/TTF/DejaVuSans.ttf"};
    for (const char* c : candidates) {
        if (std::filesystem::exists(c)) return c;
    }
    return "";
}

namespace {

// Decade range [10^a, 10^b] that holds every value.
void decades(double lo, double hi, int& a, int& b) {
    a = static_cast<int>(std::floor(std::log10(lo)));
    b = static_cast<int>(std::ceil(std::log10(hi)));
    if (b <= a) b = a + 1;
}

std::string decadeLabel(int e) {
    char s[32];
    if (e >= 0 && e <= 4) {
        std::snprintf(s, sizeof s, "%.0f", std::pow(10.0, e));
    } else if (e < 0 && e >= -3) {
        std::snprintf(s, sizeof s, "%.*f", -e, std::pow(10.0, e));
    } else {
        std::snprintf(s, sizeof s, "1e%d", e);
    }
    return s;
}

// The smallest of 1, 2, 5 and 10 times a power of ten that is at least `raw`.
double roundStep(double raw) {
    const double p = std::pow(10.0, std::floor(std::log10(raw)));
    for (double m : {1.0, 2.0, 5.0}) {
        if (m * p >= raw) return m * p;
    }
    return 10.0 * p;
}

// One axis: where a value goes (0 at the low end, 1 at the high end) and the grid lines.
struct Axis {
    bool log = false;
    double lo = 0.0, hi = 1.0;                          // log: decade exponents; linear: values
    std::vector<std::pair<double, std::string>> ticks;  // value, label
    double frac(double v) const { return ((log ? std::log10(v) : v) - lo) / (hi - lo); }
};

// An axis over the values [vlo, vhi] (vlo > vhi: no values).
Axis makeAxis(bool log, double vlo, double vhi, bool fromZero) {
    Axis ax;
    ax.log = log;
    if (log) {
        if (!(vlo <= vhi)) vlo = 1.0, vhi = 10.0;
        int a, b;
        decades(vlo, vhi, a, b);
        ax.lo = a, ax.hi = b;
        for (int e = a; e <= b; ++e) ax.ticks.push_back({std::pow(10.0, e), decadeLabel(e)});
        return ax;
    }
    if (!(vlo <= vhi)) vlo = 0.0, vhi = 1.0;
    if (fromZero) vlo = std::min(vlo, 0.0);
    if (vhi <= vlo) vhi = vlo + 1.0;
    const double step = roundStep((vhi - vlo) / 6.0);  // about 4 to 7 grid lines
    const double first = std::floor(vlo / step), last = std::ceil(vhi / step);
    ax.lo = first * step, ax.hi = last * step;
    const int decimals = std::max(0, -static_cast<int>(std::floor(std::log10(step))));
    for (double k = first; k <= last; k += 1.0) {
        char s[32];
        std::snprintf(s, sizeof s, "%.*f", decimals, k * step);
        ax.ticks.push_back({k * step, s});
    }
    return ax;
}

// Whether a point can be drawn: finite, and positive on a logarithmic axis.
bool drawable(const std::pair<double, double>& p, const PlotAxes& axes) {
    return std::isfinite(p.first) && std::isfinite(p.second) && (!axes.xLog || p.first > 0.0) &&
           (!axes.yLog || p.second > 0.0);
}

// The chart being drawn: the image, the plot area inside its margins, the axes that map values
// into it, and the legend to its right.
class Chart {
  public:
    Chart(int width, int height, Axis x, Axis y)
        : img_(OIIO::ImageSpec(width, height, 3, OIIO::TypeDesc::FLOAT)),
          width_(width),
          height_(height),
          right_(width - 230),
          bottom_(height - 60),
          legendY_(kTop + 10),
          xa_(std::move(x)),
          ya_(std::move(y)),
          font_(textFontPath()) {
        OIIO::ImageBufAlgo::fill(img_, {1.0f, 1.0f, 1.0f});
    }

    // Grid lines with labels, the frame, the title and the axis labels.
    void drawGrid(const PlotLabels& labels) {
        using OIIO::ImageBufAlgo::TextAlignX;
        const float grid[3] = {0.85f, 0.85f, 0.85f}, axis[3] = {0.2f, 0.2f, 0.2f};
        for (const auto& [v, label] : xa_.ticks) {
            const int x = static_cast<int>(std::lround(px(v)));
            OIIO::ImageBufAlgo::render_line(img_, x, kTop, x, bottom_, grid);
            text(x, bottom_ + 22, label, 15, TextAlignX::Center);
        }
        for (const auto& [v, label] : ya_.ticks) {
            const int y = static_cast<int>(std::lround(py(v)));
            OIIO::ImageBufAlgo::render_line(img_, kLeft, y, right_, y, grid);
            text(kLeft - 8, y + 5, label, 15, TextAlignX::Right);
        }
        OIIO::ImageBufAlgo::render_box(img_, kLeft, kTop, right_, bottom_, axis);
        text((kLeft + right_) / 2, height_ - 15, labels.x, 17, TextAlignX::Center);
        text(kLeft, kTop - 28, labels.title, 19, TextAlignX::Left);
        text(kLeft, kTop - 8, labels.y, 15, TextAlignX::Left);
    }

    // Lines between consecutive points (dashes for `dashed`), a square at each point, and a
    // legend entry below the previous one.
    void drawSeries(const PlotSeries& s, const PlotAxes& axes) {
        using OIIO::ImageBufAlgo::render_box;
        const float c[3] = {s.colour.r, s.colour.g, s.colour.b};
        std::vector<std::pair<double, double>> pts;
        for (const auto& p : s.points) {
            if (drawable(p, axes)) pts.push_back({px(p.first), py(p.second)});
        }
        for (size_t i = 0; i + 1 < pts.size(); ++i) {
            const double dx = pts[i + 1].first - pts[i].first;
            const double dy = pts[i + 1].second - pts[i].second;
            const int pieces = s.dashed ? std::max(1, int(std::hypot(dx, dy) / 6.0)) : 1;
            for (int k = 0; k < pieces; k += s.dashed ? 2 : 1) {
                const double a = double(k) / pieces, b = double(k + 1) / pieces;
                for (int off = -1; off <= 1; ++off) {  // 3 pixels wide
                    OIIO::ImageBufAlgo::render_line(
                        img_, int(pts[i].first + a * dx), int(pts[i].second + a * dy) + off,
                        int(pts[i].first + b * dx), int(pts[i].second + b * dy) + off, c);
                }
            }
        }
        for (const auto& p : pts) {
            render_box(img_, int(p.first) - 3, int(p.second) - 3, int(p.first) + 3,
                       int(p.second) + 3, c, true);
        }
        if (s.dashed) {  // two dashes
            render_box(img_, right_ + 15, legendY_ - 7, right_ + 21, legendY_ - 5, c, true);
            render_box(img_, right_ + 29, legendY_ - 7, right_ + 35, legendY_ - 5, c, true);
        } else {
            render_box(img_, right_ + 15, legendY_ - 9, right_ + 35, legendY_ - 3, c, true);
        }
        text(right_ + 42, legendY_, s.label, 15, OIIO::ImageBufAlgo::TextAlignX::Left);
        legendY_ += 24;
    }

    Image image() const {
        Image out;
        out.resize(width_, height_);
        std::vector<float> rgb(size_t(width_) * height_ * 3);
        img_.get_pixels(OIIO::ROI(0, width_, 0, height_), OIIO::TypeDesc::FLOAT, rgb.data());
        for (size_t i = 0; i < out.pixels.size(); ++i) {
            out.pixels[i] = glm::vec4(rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2], 1.0f);
        }
        return out;
    }

  private:
    static constexpr int kLeft = 90, kTop = 50;  // margins for the labels and the title

    double px(double x) const { return kLeft + xa_.frac(x) * (right_ - kLeft); }
    double py(double y) const { return bottom_ - ya_.frac(y) * (bottom_ - kTop); }

    void text(int x, int y, const std::string& s, int size, OIIO::ImageBufAlgo::TextAlignX ax) {
        if (font_.empty() || s.empty()) return;
        const float ink[3] = {0.1f, 0.1f, 0.1f};
        OIIO::ImageBufAlgo::render_text(img_, x, y, s, size, font_, ink, ax,
                                        OIIO::ImageBufAlgo::TextAlignY::Baseline);
    }

    OIIO::ImageBuf img_;
    int width_, height_, right_, bottom_, legendY_;
    Axis xa_, ya_;
    std::string font_;
};

}  // namespace

void writePlot(StagedFile& file, const PlotLabels& labels, const std::vector<PlotSeries>& series,
               const PlotAxes& axes, int width, int height) {
    const double inf = std::numeric_limits<double>::infinity();
    double xlo = inf, xhi = -inf, ylo = inf, yhi = -inf;
    for (const PlotSeries& s : series) {
        for (const auto& p : s.points) {
            if (!drawable(p, axes)) continue;
            xlo = std::min(xlo, p.first);
            xhi = std::max(xhi, p.first);
            ylo = std::min(ylo, p.second);
            yhi = std::max(yhi, p.second);
        }
    }
    Chart chart(width, height, makeAxis(axes.xLog, xlo, xhi, false),
                makeAxis(axes.yLog, ylo, yhi, axes.yFromZero));
    chart.drawGrid(labels);
    for (const PlotSeries& s : series) chart.drawSeries(s, axes);
    writeImage(chart.image(), file);
}

}  // namespace leapscope
