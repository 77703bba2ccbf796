#include "app/plot.h"

#include "renderer/image.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <limits>

namespace leapscope {

namespace {

std::string fontPath() {
    if (const char* f = std::getenv("LEAPSCOPE_FONT")) return f;
    const char* candidates[] = {"/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                                "/usr/share/fonts/TTF/DejaVuSans.ttf"};
    for (const char* c : candidates) {
        if (std::filesystem::exists(c)) return c;
    }
    return "";
}

// Decade range [10^a, 10^b] that holds every value.
void decades(double lo, double hi, int& a, int& b) {
    a = static_cast<int>(std::floor(std::log10(lo)));
    b = static_cast<int>(std::ceil(std::log10(hi)));
    if (b <= a) b = a + 1;
}

std::string decadeLabel(int e) {
    char s[32];
    if (e >= 0 && e <= 4) std::snprintf(s, sizeof s, "%.0f", std::pow(10.0, e));
    else if (e < 0 && e >= -3) std::snprintf(s, sizeof s, "%.*f", -e, std::pow(10.0, e));
    else std::snprintf(s, sizeof s, "1e%d", e);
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
    double lo = 0.0, hi = 1.0;  // log: decade exponents; linear: values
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

}  // namespace

void writePlot(const std::filesystem::path& file, const PlotLabels& labels,
               const std::vector<PlotSeries>& series, const PlotAxes& axes, int width, int height) {
    const double inf = std::numeric_limits<double>::infinity();
    double xlo = inf, xhi = -inf, ylo = inf, yhi = -inf;
    auto valid = [&](const std::pair<double, double>& p) {
        return std::isfinite(p.first) && std::isfinite(p.second) && (!axes.xLog || p.first > 0.0) &&
               (!axes.yLog || p.second > 0.0);
    };
    for (const PlotSeries& s : series) {
        for (const auto& p : s.points) {
            if (!valid(p)) continue;
            xlo = std::min(xlo, p.first);
            xhi = std::max(xhi, p.first);
            ylo = std::min(ylo, p.second);
            yhi = std::max(yhi, p.second);
        }
    }
    const Axis xa = makeAxis(axes.xLog, xlo, xhi, false);
    const Axis ya = makeAxis(axes.yLog, ylo, yhi, axes.yFromZero);

    OIIO::ImageBuf img(OIIO::ImageSpec(width, height, 3, OIIO::TypeDesc::FLOAT));
    OIIO::ImageBufAlgo::fill(img, {1.0f, 1.0f, 1.0f});
    const int left = 90, right = width - 230, top = 50, bottom = height - 60;
    auto px = [&](double x) { return left + xa.frac(x) * (right - left); };
    auto py = [&](double y) { return bottom - ya.frac(y) * (bottom - top); };
    const std::string font = fontPath();
    auto text = [&](int x, int y, const std::string& s, int size, OIIO::ImageBufAlgo::TextAlignX ax,
                    OIIO::ImageBufAlgo::TextAlignY ay = OIIO::ImageBufAlgo::TextAlignY::Baseline) {
        if (font.empty() || s.empty()) return;
        const float ink[3] = {0.1f, 0.1f, 0.1f};
        OIIO::ImageBufAlgo::render_text(img, x, y, s, size, font, ink, ax, ay);
    };
    const float grid[3] = {0.85f, 0.85f, 0.85f}, axis[3] = {0.2f, 0.2f, 0.2f};

    // Grid lines with labels, and the frame.
    for (const auto& [v, label] : xa.ticks) {
        const int x = static_cast<int>(std::lround(px(v)));
        OIIO::ImageBufAlgo::render_line(img, x, top, x, bottom, grid);
        text(x, bottom + 22, label, 15, OIIO::ImageBufAlgo::TextAlignX::Center);
    }
    for (const auto& [v, label] : ya.ticks) {
        const int y = static_cast<int>(std::lround(py(v)));
        OIIO::ImageBufAlgo::render_line(img, left, y, right, y, grid);
        text(left - 8, y + 5, label, 15, OIIO::ImageBufAlgo::TextAlignX::Right);
    }
    OIIO::ImageBufAlgo::render_box(img, left, top, right, bottom, axis);
    text((left + right) / 2, height - 15, labels.x, 17, OIIO::ImageBufAlgo::TextAlignX::Center);
    text(left, top - 28, labels.title, 19, OIIO::ImageBufAlgo::TextAlignX::Left);
    text(left, top - 8, labels.y, 15, OIIO::ImageBufAlgo::TextAlignX::Left);

    // Series: lines between consecutive points (dashes for `dashed`), a square at each point,
    // and a legend entry.
    int legendY = top + 10;
    for (const PlotSeries& s : series) {
        const float c[3] = {s.colour.r, s.colour.g, s.colour.b};
        std::vector<std::pair<double, double>> pts;
        for (const auto& p : s.points) {
            if (valid(p)) pts.push_back({px(p.first), py(p.second)});
        }
        for (size_t i = 0; i + 1 < pts.size(); ++i) {
            const double dx = pts[i + 1].first - pts[i].first, dy = pts[i + 1].second - pts[i].second;
            const int pieces = s.dashed ? std::max(1, int(std::hypot(dx, dy) / 6.0)) : 1;
            for (int k = 0; k < pieces; k += s.dashed ? 2 : 1) {
                const double a = double(k) / pieces, b = double(k + 1) / pieces;
                for (int off = -1; off <= 1; ++off) {  // 3 pixels wide
                    OIIO::ImageBufAlgo::render_line(
                        img, int(pts[i].first + a * dx), int(pts[i].second + a * dy) + off,
                        int(pts[i].first + b * dx), int(pts[i].second + b * dy) + off, c);
                }
            }
        }
        for (const auto& p : pts) {
            OIIO::ImageBufAlgo::render_box(img, int(p.first) - 3, int(p.second) - 3,
                                           int(p.first) + 3, int(p.second) + 3, c, true);
        }
        using OIIO::ImageBufAlgo::render_box;
        if (s.dashed) {  // two dashes
            render_box(img, right + 15, legendY - 7, right + 21, legendY - 5, c, true);
            render_box(img, right + 29, legendY - 7, right + 35, legendY - 5, c, true);
        } else {
            render_box(img, right + 15, legendY - 9, right + 35, legendY - 3, c, true);
        }
        text(right + 42, legendY, s.label, 15, OIIO::ImageBufAlgo::TextAlignX::Left);
        legendY += 24;
    }

    Image out;
    out.resize(width, height);
    std::vector<float> rgb(size_t(width) * height * 3);
    img.get_pixels(OIIO::ROI(0, width, 0, height), OIIO::TypeDesc::FLOAT, rgb.data());
    for (size_t i = 0; i < out.pixels.size(); ++i) {
        out.pixels[i] = glm::vec4(rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2], 1.0f);
    }
    writeImage(out, file);
}

}  // namespace leapscope
