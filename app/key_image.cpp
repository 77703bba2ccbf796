#include "app/key_image.h"

#include "app/text.h"
#include "renderer/reslice.h"

#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/vec2.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <vector>

namespace leapscope {

namespace {

constexpr glm::vec4 kCrosshairColour{0.2f, 1.0f, 0.4f, 1.0f};
constexpr glm::vec3 kTextColour{0.9f, 0.9f, 0.9f};
constexpr double kDotRadius = 2.5, kRingRadius = 8.0;

// The distance from p to the segment ab (to the point a when b == a).
double distanceToSegment(const glm::dvec2& p, const glm::dvec2& a, const glm::dvec2& b) {
    const glm::dvec2 ab = b - a;
    const double len2 = glm::dot(ab, ab);
    const double u = len2 > 0.0 ? std::clamp(glm::dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
    return glm::length(a + u * ab - p);
}

// The drawing below works on one region of the key image: the 3-D view's or the slice's.
struct Region {
    Image& image;
    int x0, y0, width, height;

    // Every pixel of the region whose centre lies within [inner, outer] of the segment ab: a
    // line, a dot (a == b) or a ring (a == b, inner > 0).
    void draw(const glm::dvec2& a, const glm::dvec2& b, double inner, double outer,
              const glm::vec4& colour) {
        // Clamped first: a point just in front of a perspective eye projects far outside, and
        // such a double does not fit an int.
        const glm::dvec2 lim(width + 1.0, height + 1.0);
        const glm::dvec2 lo = glm::clamp(glm::min(a, b) - outer, glm::dvec2(-1.0), lim);
        const glm::dvec2 hi = glm::clamp(glm::max(a, b) + outer, glm::dvec2(-1.0), lim);
        for (int y = std::max(0, int(std::floor(lo.y))); y <= std::min(height - 1, int(hi.y));
             ++y) {
            for (int x = std::max(0, int(std::floor(lo.x))); x <= std::min(width - 1, int(hi.x));
                 ++x) {
                const double d = distanceToSegment(glm::dvec2(x + 0.5, y + 0.5), a, b);
                if (d >= inner && d <= outer) image.at(x0 + x, y0 + y) = colour;
            }
        }
    }
};

// A line's half width: every pixel the segment passes through has its centre within
// sqrt(1/2) of it, so the line has no gaps.
constexpr double kLineHalfWidth = 0.71;

// A measurement's two ends as dots with the line between them; a ring where only `position` is.
void drawMark(Region& r, const std::optional<glm::dvec2>& a, const std::optional<glm::dvec2>& b,
              const std::optional<glm::dvec2>& position) {
    if (a && b) {
        r.draw(*a, *b, 0.0, kLineHalfWidth, kMeasureColour);
        r.draw(*a, *a, 0.0, kDotRadius, kMeasureColour);
        r.draw(*b, *b, 0.0, kDotRadius, kMeasureColour);
    } else if (position) {
        r.draw(*position, *position, kRingRadius - 0.75, kRingRadius + 0.75, kMeasureColour);
    }
}

// Four arms around c with a gap in the middle, so the point itself stays visible.
void drawCrosshair(Region& r, const glm::dvec2& c) {
    constexpr double kGap = 5.0, kArm = 12.0;
    for (const glm::dvec2 d :
         {glm::dvec2(1, 0), glm::dvec2(-1, 0), glm::dvec2(0, 1), glm::dvec2(0, -1)}) {
        r.draw(c + kGap * d, c + kArm * d, 0.0, 0.5, kCrosshairColour);
    }
}

void drawView(Image& out, const Image& view3d, const Camera& camera, const Finding& finding) {
    for (int y = 0; y < view3d.height; ++y) {
        for (int x = 0; x < view3d.width; ++x) {
            const glm::vec4 c = view3d.at(x, y);  // premultiplied: over black is its colour
            out.at(x, y) = glm::vec4(c.r, c.g, c.b, 1.0f);
        }
    }
    const CameraFrame frame(camera, view3d.width, view3d.height);
    Region r{out, 0, 0, view3d.width, view3d.height};
    if (finding.measureMm) {
        drawMark(r, frame.imagePosition(finding.measureMm->first),
                 frame.imagePosition(finding.measureMm->second), std::nullopt);
    } else {
        drawMark(r, std::nullopt, std::nullopt, frame.imagePosition(finding.positionMm));
    }
}

void drawSlice(Image& out, int x0, int size, const Finding& finding, const Volume& volume) {
    const SlicePlane plane =
        standardPlane(SliceOrientation::Axial, finding.positionMm, kKeyImageSliceMm / size);
    const Image grey =
        windowed(reslice(volume, plane, size, size), size, size, windowPreset("soft-tissue"));
    for (int y = 0; y < size; ++y) {
        for (int x = 0; x < size; ++x) {
            const glm::vec4 c = grey.at(x, y);
            out.at(x0 + x, y) = glm::vec4(c.r, c.g, c.b, 1.0f);
        }
    }
    Region r{out, x0, 0, size, size};
    const auto onSlice = [&](const glm::dvec3& p) {
        return sliceImagePosition(plane, size, size, p);
    };
    drawCrosshair(r, onSlice(finding.positionMm));
    if (finding.measureMm) {
        drawMark(r, onSlice(finding.measureMm->first), onSlice(finding.measureMm->second),
                 std::nullopt);
    }
    // The patient's sides: axial is seen from the feet, right on the left, anterior at the top.
    const int text = 14;
    drawText(out, x0 + 4, size / 2 + text / 2, "R", text, kTextColour);
    drawText(out, x0 + size - text, size / 2 + text / 2, "L", text, kTextColour);
    drawText(out, x0 + size / 2 - text / 4, text + 2, "A", text, kTextColour);
    drawText(out, x0 + size / 2 - text / 4, size - 4, "P", text, kTextColour);
}

}  // namespace

std::string keyImageCaption(const Finding& f) {
    std::string caption = "Finding " + std::to_string(f.number) + ": ";
    caption += sizeText(f);
    char part[96];
    if (f.centerlineMm) {
        std::snprintf(part, sizeof part, ", %.0f mm from the rectum", *f.centerlineMm);
        caption += part;
    }
    return caption;
}

Image keyImage(const Image& view3d, const Camera& camera, const Finding& finding,
               const Volume& volume) {
    if (view3d.width <= 0 || view3d.height <= 0) {
        throw std::invalid_argument("keyImage: the 3-D view is empty");
    }
    const int h = view3d.height;
    Image out;
    out.resize(view3d.width + h, h + kKeyImageCaptionHeight);
    for (glm::vec4& p : out.pixels) p = glm::vec4(0.0f, 0.0f, 0.0f, 1.0f);
    drawView(out, view3d, camera, finding);
    drawSlice(out, view3d.width, h, finding, volume);
    drawText(out, 6, h + kKeyImageCaptionHeight - 7, keyImageCaption(finding), 16, kTextColour);
    for (glm::vec4& p : out.pixels) p.a = 1.0f;  // text blending may leave 1 - 1e-7
    return out;
}

}  // namespace leapscope
