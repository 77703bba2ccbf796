#include "navigation/camera_path.h"

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace leapscope {

namespace {

glm::dvec3 anyPerpendicular(const glm::dvec3& t) {
    const glm::dvec3 axis = std::abs(t.x) < 0.6 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
    return glm::normalize(glm::cross(t, axis));
}

bool finite(const glm::dvec3& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

}  // namespace

glm::dvec3 rotateLike(const glm::dvec3& from, const glm::dvec3& to, const glm::dvec3& v) {
    const double c = glm::dot(from, to);
    const glm::dvec3 axis = glm::cross(from, to);
    if (c < -1.0 + 1e-12) {
        // Opposite: a half turn about any axis perpendicular to `from` (v's own part along
        // `from` flips, its perpendicular part is mirrored in the plane of from and k).
        const glm::dvec3 k = anyPerpendicular(from);
        return 2.0 * glm::dot(k, v) * k - v;
    }
    // Rodrigues with sin = |axis|, cos = c, written so that no normalisation is needed.
    return v * c + glm::cross(axis, v) + axis * (glm::dot(axis, v) / (1.0 + c));
}

std::vector<PathFrame> rotationMinimizingFrames(const std::vector<glm::dvec3>& x,
                                                glm::dvec3 upHint) {
    const size_t n = x.size();
    if (n < 2) throw std::invalid_argument("rotationMinimizingFrames needs at least 2 points");
    for (size_t i = 1; i < n; ++i) {
        if (!(glm::length(x[i] - x[i - 1]) > 0.0)) {
            throw std::invalid_argument("rotationMinimizingFrames: consecutive points are equal");
        }
    }
    std::vector<PathFrame> f(n);
    for (size_t i = 0; i < n; ++i) {
        f[i].position = x[i];
        glm::dvec3 d = x[std::min(i + 1, n - 1)] - x[i > 0 ? i - 1 : 0];
        // A path doubling straight back has no central difference; take the chord behind
        // (at the ends d is a single chord, nonzero by the check above).
        const bool inner = i > 0 && i + 1 < n;
        if (inner && !(glm::length(d) > 1e-12 * glm::length(x[i]))) d = x[i] - x[i - 1];
        f[i].tangent = glm::normalize(d);
        f[i].arcMm = i > 0 ? f[i - 1].arcMm + glm::length(x[i] - x[i - 1]) : 0.0;
    }
    // At the ends a one-sided chord is off by half the turn of one step; the second-order
    // one-sided difference is as good as the central ones (when the points are about evenly
    // spaced and the result does not point backwards).
    if (n >= 3) {
        const glm::dvec3 t0 = -3.0 * x[0] + 4.0 * x[1] - x[2];
        const glm::dvec3 t1 = 3.0 * x[n - 1] - 4.0 * x[n - 2] + x[n - 3];
        if (glm::dot(t0, f[0].tangent) > 0.0) f[0].tangent = glm::normalize(t0);
        if (glm::dot(t1, f[n - 1].tangent) > 0.0) f[n - 1].tangent = glm::normalize(t1);
    }
    glm::dvec3 r = upHint - glm::dot(upHint, f[0].tangent) * f[0].tangent;
    r = glm::length(r) > 1e-6 * glm::length(upHint) && finite(r) ? glm::normalize(r)
                                                                 : anyPerpendicular(f[0].tangent);
    for (size_t i = 0;; ++i) {
        f[i].normal = r;
        f[i].binormal = glm::cross(f[i].tangent, r);
        if (i + 1 == n) break;
        // Reflect in the plane bisecting x_i and x_i+1, then in the one that brings the
        // reflected tangent onto the next tangent; the composition has no twist.
        const glm::dvec3 v1 = x[i + 1] - x[i];
        const double c1 = glm::dot(v1, v1);
        const glm::dvec3 rL = r - (2.0 / c1) * glm::dot(v1, r) * v1;
        const glm::dvec3 tL = f[i].tangent - (2.0 / c1) * glm::dot(v1, f[i].tangent) * v1;
        const glm::dvec3 v2 = f[i + 1].tangent - tL;
        const double c2 = glm::dot(v2, v2);
        r = c2 > 1e-24 ? rL - (2.0 / c2) * glm::dot(v2, rL) * v2 : rL;
        // Re-orthonormalise against the next tangent so rounding never accumulates.
        r = glm::normalize(r - glm::dot(r, f[i + 1].tangent) * f[i + 1].tangent);
    }
    return f;
}

glm::dquat orientationFromAxes(const glm::dvec3& forward, const glm::dvec3& up) {
    const glm::dvec3 f = glm::normalize(forward);
    const glm::dvec3 r = glm::normalize(glm::cross(f, up));
    const glm::dvec3 u = glm::cross(r, f);
    glm::dmat3 m;  // columns: where the camera's x, y and z axes go
    m[0] = r;
    m[1] = u;
    m[2] = -f;
    return glm::normalize(glm::quat_cast(m));
}

glm::dvec3 forwardOf(const glm::dquat& q) { return q * glm::dvec3(0.0, 0.0, -1.0); }
glm::dvec3 upOf(const glm::dquat& q) { return q * glm::dvec3(0.0, 1.0, 0.0); }

CameraPath::CameraPath(const std::vector<glm::dvec3>& points, glm::dvec3 upHint) {
    std::vector<glm::dvec3> kept;
    for (const glm::dvec3& p : points) {
        if (!finite(p)) throw std::invalid_argument("CameraPath: points must be finite");
        if (kept.empty() || glm::length(p - kept.back()) > 1e-9) kept.push_back(p);
    }
    if (kept.size() < 2) throw std::invalid_argument("CameraPath needs 2 distinct points");
    frames_ = rotationMinimizingFrames(kept, upHint);
}

size_t CameraPath::segmentAt(double s) const {
    const auto it = std::upper_bound(frames_.begin(), frames_.end(), s,
                                     [](double a, const PathFrame& f) { return a < f.arcMm; });
    return std::clamp<size_t>(size_t(it - frames_.begin()), 1, frames_.size() - 1) - 1;
}

glm::dvec3 CameraPath::positionAt(double s) const {
    s = std::clamp(s, 0.0, lengthMm());
    const size_t i = segmentAt(s);
    const PathFrame &a = frames_[i], &b = frames_[i + 1];
    const double t = std::clamp((s - a.arcMm) / (b.arcMm - a.arcMm), 0.0, 1.0);
    return a.position + t * (b.position - a.position);
}

PathFrame CameraPath::frameAt(double s) const {
    s = std::clamp(s, 0.0, lengthMm());
    const size_t i = segmentAt(s);
    const PathFrame &a = frames_[i], &b = frames_[i + 1];
    const double t = std::clamp((s - a.arcMm) / (b.arcMm - a.arcMm), 0.0, 1.0);
    PathFrame f;
    f.arcMm = s;
    f.position = a.position + t * (b.position - a.position);
    const glm::dvec3 mixed = (1.0 - t) * a.tangent + t * b.tangent;
    f.tangent = glm::length(mixed) > 1e-9 ? glm::normalize(mixed) : a.tangent;
    f.normal = glm::normalize(rotateLike(a.tangent, f.tangent, a.normal));
    f.normal = glm::normalize(f.normal - glm::dot(f.normal, f.tangent) * f.tangent);
    f.binormal = glm::cross(f.tangent, f.normal);
    return f;
}

double CameraPath::nearestArc(const glm::dvec3& p, double nearArc, double windowMm) const {
    const double lo = std::clamp(nearArc - windowMm, 0.0, lengthMm());
    const double hi = std::clamp(nearArc + windowMm, 0.0, lengthMm());
    double bestArc = std::clamp(nearArc, 0.0, lengthMm());
    double best = glm::length(p - positionAt(bestArc));
    for (size_t i = segmentAt(lo); i + 1 < frames_.size() && frames_[i].arcMm <= hi; ++i) {
        const PathFrame &a = frames_[i], &b = frames_[i + 1];
        const glm::dvec3 ab = b.position - a.position;
        double t = glm::dot(p - a.position, ab) / glm::dot(ab, ab);
        const double s =
            std::clamp(a.arcMm + std::clamp(t, 0.0, 1.0) * (b.arcMm - a.arcMm), lo, hi);
        const double d = glm::length(p - positionAt(s));
        if (d < best) {
            best = d;
            bestArc = s;
        }
    }
    return bestArc;
}

Camera CameraPath::cameraAt(double s, TravelDirection direction,
                            const CameraPathSettings& settings) const {
    const double sign = direction == TravelDirection::Forward ? 1.0 : -1.0;
    s = std::clamp(s, 0.0, lengthMm());
    const PathFrame f = frameAt(s);
    const glm::dvec3 travel = sign * f.tangent;
    glm::dvec3 view = positionAt(s + sign * settings.lookAheadMm) - f.position;
    // At the end of the curve (or with no look-ahead) look along the tangent.
    view = glm::length(view) > 1e-6 ? glm::normalize(view) : travel;
    Camera c;
    c.projection = Projection::Perspective;
    c.eye = f.position;
    c.lookAt = f.position + view * std::max(settings.lookAheadMm, 1.0);
    c.up = glm::normalize(rotateLike(travel, view, f.normal));
    c.fovYDeg = settings.fovDeg;
    return c;
}

}  // namespace leapscope
