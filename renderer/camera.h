// Cameras in world space (mm): perspective (eye inside or outside the volume) and orthographic.
//
// Image convention: pixel (x, y) has its centre at (x + 0.5, y + 0.5), y grows downwards, and
// pixels are square. Rays are parameterised by distance t in mm along a unit direction: from the
// eye for perspective, from the image plane through the eye for orthographic. Every ray samples
// the same lattice t_j = j * dt, j >= 0, which is what lets a leaped ray visit exactly the samples
// the plain ray would have visited after its leap.
#pragma once

#include "renderer/grid_placement.h"

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <optional>

namespace leapscope {

enum class Projection { Perspective, Orthographic };

const char* projectionName(Projection p);

struct Camera {
    Projection projection = Projection::Perspective;
    glm::dvec3 eye{0.0, 0.0, -100.0};
    glm::dvec3 lookAt{0.0, 0.0, 0.0};
    glm::dvec3 up{0.0, 1.0, 0.0};
    double fovYDeg = 60.0;         // perspective: vertical field of view, (0, 180)
    double orthoHeightMm = 100.0;  // orthographic: height of the image in mm
};

// The camera that sees an axis-aligned copy of a rotated grid (same origin and spacing, identity
// direction) as `camera` sees the grid: eye and look-at turned about the grid's origin by the
// inverse rotation, up turned with them. The ray caster works with it, once per frame. An
// axis-aligned grid returns `camera` itself, unchanged to the bit.
Camera cameraInGridAxes(const Camera& camera, const GridPlacement& grid);

// A camera made concrete for one image size: an orthonormal basis and the ray of every pixel.
class CameraFrame {
  public:
    // Throws std::invalid_argument for a degenerate camera (eye == lookAt, up parallel to the
    // view direction, non-finite values, field of view outside (0, 180), non-positive sizes).
    CameraFrame(const Camera& camera, int width, int height);

    Projection projection() const { return projection_; }
    int width() const { return width_; }
    int height() const { return height_; }
    glm::dvec3 forward() const { return forward_; }
    glm::dvec3 right() const { return right_; }
    glm::dvec3 up() const { return up_; }
    glm::dvec3 eye() const { return eye_; }

    // Perspective: the focal length in pixels (image-plane distance / pixel pitch). The angle
    // between the rays of two 4-adjacent pixels is at most 1 / focalPixels().
    double focalPixels() const { return focalPixels_; }
    // Orthographic: the pixel pitch in mm, which is also the distance between adjacent rays.
    double pixelMm() const { return pixelMm_; }

    // Ray of pixel (x, y): origin (mm) and unit direction.
    void ray(int x, int y, glm::dvec3& origin, glm::dvec3& direction) const;
    // Ray through image position (px, py) in pixel units (pixel (x, y) is (x + 0.5, y + 0.5)).
    void rayThrough(double px, double py, glm::dvec3& origin, glm::dvec3& direction) const;
    // The world point (mm) at parameter t on pixel (x, y)'s ray (ray() + t * direction).
    glm::dvec3 pointOnRay(int x, int y, double t) const;
    // The inverse of rayThrough: the image position (pixel units) whose ray passes through world
    // point p, e.g. to draw a measurement over the image. Nothing for a point behind the plane
    // of a perspective eye or on it (no ray reaches it); an orthographic camera projects every
    // point, also those behind its image plane.
    std::optional<glm::dvec2> imagePosition(const glm::dvec3& p) const;

  private:
    Projection projection_;
    int width_, height_;
    glm::dvec3 eye_, forward_, right_, up_;
    double focalPixels_ = 0.0, pixelMm_ = 0.0;
};

}  // namespace leapscope
