// The slice views beside the 3-D view, as plain data and functions without a window, so that
// every mapping a click goes through is unit-tested: the layout of the views in the window,
// the plane each view shows, window position <-> slice image position <-> world, paging, the
// window/level drag, and the lines where the slice planes cut the surface the 3-D view shows.
// slice_panel.cpp draws them with Dear ImGui.
//
// The views show four planes through the focus point: axial, coronal and sagittal in patient
// orientation (renderer/reslice.h), and the oblique plane perpendicular to the view direction.
// While the focus follows the camera the slices pass through the eye; a click in the 3-D view
// or paging sets the focus elsewhere until the camera is moved from a slice or the reader asks
// for the camera again.
#pragma once

#include "renderer/camera.h"
#include "renderer/raycaster.h"
#include "renderer/reslice.h"
#include "renderer/volume.h"

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

namespace leapscope {

constexpr int kSliceViews = 4;
// The views' planes, in their order on screen (a 2 x 2 grid, row by row).
constexpr std::array<SliceOrientation, kSliceViews> kSliceViewOrder = {
    SliceOrientation::Axial, SliceOrientation::Coronal, SliceOrientation::Sagittal,
    SliceOrientation::Oblique};

// A rectangle of the window in pixels (x right, y down).
struct ViewRect {
    int x = 0, y = 0, width = 0, height = 0;
    bool contains(double px, double py) const {
        return px >= x && py >= y && px < x + width && py < y + height;
    }
    bool empty() const { return width <= 0 || height <= 0; }
};

// Where the 3-D view and the slice views go in a window of fbWidth x fbHeight pixels. Without
// slices the 3-D view fills the window. With them, the slices form a 2 x 2 grid of square views
// at the top right, `sliceShare` (clamped to [0.2, 0.6]) of the width at most and no taller
// than the window, and the 3-D view takes the rest of the width: in 1280 x 800 at the default
// share, four 256 x 256 slices and a 768 x 800 3-D view.
struct FlyLayout {
    ViewRect view3d;
    std::array<ViewRect, kSliceViews> slices{};  // empty without slices
};
FlyLayout flyLayout(int fbWidth, int fbHeight, bool showSlices, double sliceShare = 0.4);

// The plane a view of width x height pixels shows through `focus` (world mm). At zoom 1 the
// volume's whole extent across the plane fits the view and the image stays put while the focus
// moves; zooming in scales about the focus, so it stays where it is on screen. The oblique
// plane is perpendicular to the camera's view direction, right and up as the camera has them
// (std::invalid_argument when the camera's up is parallel to its view).
SlicePlane slicePlaneFor(SliceOrientation orientation, const Volume& volume,
                         const glm::dvec3& focus, const Camera& camera, int width, int height,
                         double zoom = 1.0);

// The slice image position (reslice.h's pixel units) under window position `mouse` in `view`,
// for a slice image of imageWidth x imageHeight drawn over the whole view.
glm::dvec2 viewToImage(const ViewRect& view, int imageWidth, int imageHeight,
                       const glm::dvec2& mouse);
glm::dvec2 imageToView(const ViewRect& view, int imageWidth, int imageHeight,
                       const glm::dvec2& image);

// The pixel of a width x height image drawn over `view` under window position `mouse`, or
// nothing when the mouse is outside the view.
std::optional<glm::ivec2> pixelUnder(const ViewRect& view, int width, int height,
                                     const glm::dvec2& mouse);

// What the 3-D view shows under a pixel: the first visible sample along its ray (the render's
// first-hit depth) as a world point, or nothing where the ray hit nothing. `camera` and the
// depth image must be the frame's own.
std::optional<glm::dvec3> surfacePointAt(const Camera& camera, const DepthImage& depth,
                                         const glm::ivec2& pixel);
// surfacePointAt() with the pixel's depth refined between lattice samples (refineFirstHit) on
// `volume` as the frame was rendered (its transfer function and settings): a click's point lies
// on the reconstructed wall, not up to a step behind it. For the points findings measure.
std::optional<glm::dvec3> refinedSurfacePointAt(const Volume& volume, const TransferFunction& tf,
                                                const RenderSettings& settings,
                                                const Camera& camera, const DepthImage& depth,
                                                const glm::ivec2& pixel);

// One page of the mouse wheel: the focus moves along the plane's normal by about one voxel
// (the spacing along that normal: 1 / sum |n_a| / spacing_a over the grid axes a).
double pageStepMm(const Volume& volume, const glm::dvec3& normal);

// Free window/level dragging: right moves widen the window (4 HU per pixel, at least 1 HU),
// down moves raise the level (2 HU per pixel), so the image darkens as the mouse goes down.
WindowLevel dragWindow(const WindowLevel& w, double dx, double dy);

// Where the planes cut what the 3-D view shows, for drawing over it: an RGBA image of the depth
// image's size, transparent except on the pixels where the surface crosses one of the planes
// (a pixel and its right or lower neighbour on opposite sides, and on one stretch of surface:
// not across a fold's silhouette), which get that plane's colour. Pixels that hit nothing never
// carry a line.
struct PlaneLine {
    glm::dvec3 point, normal;
    std::array<uint8_t, 3> rgb;
};
std::vector<uint8_t> planeLinesOverlay(const Camera& camera, const DepthImage& depth,
                                       const std::vector<PlaneLine>& planes);

// The patient side a world direction (LPS) points to, by its largest component: "L", "R", "P",
// "A", "S" (head) or "I" (feet); the letters at a slice's edges.
const char* patientSide(const glm::dvec3& direction);

// Each view's colour (its frame and its line in the 3-D view), as 3D Slicer colours them:
// axial red, coronal green, sagittal yellow; the oblique one blue.
std::array<uint8_t, 3> sliceColour(SliceOrientation orientation);

// A click in a slice moves the camera, a double click turns it: the single click waits until a
// second one can no longer come (ImGui's double-click time), so a double click does not first
// move the camera. Times in seconds.
class SliceClicks {
  public:
    struct Click {
        int view = 0;
        glm::dvec3 pointMm{0.0};
    };
    void press(const Click& c, double now, bool isDouble);
    // The single click whose wait has run out, once.
    std::optional<Click> takeSingle(double now, double doubleClickTime);
    // The double click since the last call, once.
    std::optional<Click> takeDouble();

  private:
    std::optional<Click> single_, double_;
    double singleAt_ = 0.0;
};

}  // namespace leapscope
