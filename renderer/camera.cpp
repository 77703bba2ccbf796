#include "renderer/camera.h"

#include <glm/geometric.hpp>

#include <cmath>
#include <stdexcept>

namespace leapscope {

const char* projectionName(Projection p) {
    return p == Projection::Perspective ? "perspective" : "orthographic";
}

namespace {
bool finite(const glm::dvec3& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}
}  // namespace

Camera cameraInGridAxes(const Camera& camera, const GridPlacement& grid) {
    if (grid.axisAligned()) return camera;
    Camera c = camera;
    c.eye = grid.origin + grid.toGridAxes(camera.eye - grid.origin);
    c.lookAt = grid.origin + grid.toGridAxes(camera.lookAt - grid.origin);
    c.up = grid.toGridAxes(camera.up);
    return c;
}

CameraFrame::CameraFrame(const Camera& c, int width, int height)
    : projection_(c.projection), width_(width), height_(height), eye_(c.eye) {
    if (width <= 0 || height <= 0) throw std::invalid_argument("image size must be positive");
    if (!finite(c.eye) || !finite(c.lookAt) || !finite(c.up)) {
        throw std::invalid_argument("camera eye, look_at and up must be finite");
    }
    const glm::dvec3 view = c.lookAt - c.eye;
    const double len = glm::length(view);
    if (!(len > 0.0)) throw std::invalid_argument("camera look_at must differ from eye");
    forward_ = view / len;
    const glm::dvec3 r = glm::cross(forward_, c.up);
    const double rl = glm::length(r);
    if (!(rl > 1e-9 * glm::length(c.up))) {
        throw std::invalid_argument("camera up must not be parallel to the view direction");
    }
    right_ = r / rl;
    up_ = glm::cross(right_, forward_);
    if (c.projection == Projection::Perspective) {
        if (!(c.fovYDeg > 0.0 && c.fovYDeg < 180.0)) {
            throw std::invalid_argument("fov_deg must be in (0, 180)");
        }
        focalPixels_ = 0.5 * height / std::tan(0.5 * c.fovYDeg * M_PI / 180.0);
    } else {
        if (!(c.orthoHeightMm > 0.0 && std::isfinite(c.orthoHeightMm))) {
            throw std::invalid_argument("orthographic height must be positive");
        }
        pixelMm_ = c.orthoHeightMm / height;
    }
}

void CameraFrame::ray(int x, int y, glm::dvec3& origin, glm::dvec3& direction) const {
    rayThrough(x + 0.5, y + 0.5, origin, direction);
}

glm::dvec3 CameraFrame::pointOnRay(int x, int y, double t) const {
    glm::dvec3 origin, direction;
    ray(x, y, origin, direction);
    return origin + t * direction;
}

void CameraFrame::rayThrough(double px, double py, glm::dvec3& origin,
                             glm::dvec3& direction) const {
    const double u = px - 0.5 * width_;
    const double v = 0.5 * height_ - py;
    if (projection_ == Projection::Perspective) {
        origin = eye_;
        direction = glm::normalize(forward_ * focalPixels_ + right_ * u + up_ * v);
    } else {
        origin = eye_ + (right_ * u + up_ * v) * pixelMm_;
        direction = forward_;
    }
}

std::optional<glm::dvec2> CameraFrame::imagePosition(const glm::dvec3& p) const {
    const glm::dvec3 d = p - eye_;
    double u = glm::dot(d, right_), v = glm::dot(d, up_);
    if (projection_ == Projection::Perspective) {
        const double z = glm::dot(d, forward_);
        if (!(z > 0.0)) return std::nullopt;
        u *= focalPixels_ / z;
        v *= focalPixels_ / z;
    } else {
        u /= pixelMm_;
        v /= pixelMm_;
    }
    return glm::dvec2(u + 0.5 * width_, 0.5 * height_ - v);
}

}  // namespace leapscope
