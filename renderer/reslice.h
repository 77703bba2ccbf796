// Slices through a volume in patient orientation, for reading alongside the 3-D view.
//
// Orientation follows the radiological convention readers expect. Axial is seen from the feet:
// the patient's right on the image's left, anterior at the top. Coronal is seen from the front:
// the patient's right on the left, the head at the top. Sagittal is seen from the patient's left:
// anterior on the left, the head at the top. Oblique is perpendicular to a view direction, right
// and up as the camera sees them. In LPS world coordinates (x to the patient's left, y posterior,
// z to the head) that is image right / image down = +x / +y (axial), +x / -z (coronal),
// +y / -z (sagittal).
//
// Pixel (x, y) of a w x h slice lies at center + (x - w/2) * pixelMm.x * right +
// (y - h/2) * pixelMm.y * down (integer division): the centre pixel is exactly at the plane's
// centre, so a slice through a voxel centre with the voxel spacing as pixel spacing lands on voxel
// centres, and gives the voxel values themselves. Elsewhere values are trilinear with the
// volume's border policy (renderer/volume.h); outside the volume they are NaN.
#pragma once

#include "renderer/image.h"
#include "renderer/volume.h"

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <string>
#include <vector>

namespace leapscope {

enum class SliceOrientation { Axial, Coronal, Sagittal, Oblique };

const char* sliceOrientationName(SliceOrientation o);
// "axial", "coronal", "sagittal" or "oblique"; throws std::invalid_argument naming the choices.
SliceOrientation parseSliceOrientation(const std::string& name);

struct SlicePlane {
    glm::dvec3 center{0.0};           // mm, world: where the centre pixel lies
    glm::dvec3 right{1.0, 0.0, 0.0};  // unit, world direction of image +x
    glm::dvec3 down{0.0, 1.0, 0.0};   // unit, world direction of image +y, orthogonal to right
    glm::dvec2 pixelMm{1.0};          // pixel pitch along right and down
    glm::dvec3 normal() const;        // right x down: into the screen
};

// The plane of `orientation` through `centerMm` with square pixels of `pixelMm`. Oblique needs
// the view direction and the camera's up (not parallel); the others ignore them. Throws
// std::invalid_argument for a non-positive pixel size or a degenerate oblique frame.
SlicePlane standardPlane(SliceOrientation orientation, const glm::dvec3& centerMm, double pixelMm,
                         const glm::dvec3& viewDirection = glm::dvec3(0.0, 0.0, 1.0),
                         const glm::dvec3& up = glm::dvec3(0.0, -1.0, 0.0));

// Where image position xy of a width x height slice lies in the world (mm). xy is in pixel units
// with the image convention of camera.h: pixel (i, j) covers [i, i + 1) x [j, j + 1), its centre
// (i + 0.5, j + 0.5) is where reslice() samples it.
glm::dvec3 slicePointMm(const SlicePlane& plane, int width, int height, const glm::dvec2& xy);
// The inverse: the image position of world point p's projection onto the plane, and its signed
// distance from the plane along normal() in `offPlaneMm` when that is not null.
glm::dvec2 sliceImagePosition(const SlicePlane& plane, int width, int height, const glm::dvec3& p,
                              double* offPlaneMm = nullptr);

// The voxel values (HU for CT) of a width x height slice, row-major, y down; NaN outside the
// volume. Multithreaded over rows; the values do not depend on the thread count.
std::vector<float> reslice(const Volume& volume, const SlicePlane& plane, int width, int height);

// Window and level (HU): grey 0 at level - width / 2, 1 at level + width / 2.
struct WindowLevel {
    double width = 400.0, level = 40.0;
};
// CT colonography's presets: "lung" (1500, -200), "soft-tissue" (400, 40), "bone" (2000, 500).
WindowLevel windowPreset(const std::string& name);

// Grey values of a slice through a window; NaN (outside the volume) is transparent black.
Image windowed(const std::vector<float>& values, int width, int height, const WindowLevel& window);

}  // namespace leapscope
