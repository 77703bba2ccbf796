// What the reader has seen of the colon wall: surface coverage, missed regions and polyp
// visibility, counted on the wall's surface elements (navigation/wall_surface.h).
//
// Seen. An element is seen in a frame when its centre is
//   - inside the field of view (it projects into the image, in front of the camera),
//   - within the viewing distance (default 50 mm: at 70 degrees and 512 pixels a 6 mm polyp
//     there still spans about 40 pixels, while farther wall is dim and small),
//   - facing the camera (the ray has a positive component into the wall, along the smooth
//     wall's normal; an optional grazing limit tightens this), and
//   - not occluded: the first visible sample of the pixel it projects to (the render's first-hit
//     depth) lies within `depthToleranceMm` of the element along the ray. The element lies on
//     the voxel faces of the lumen, the rendered wall where the transfer function turns opaque:
//     they are apart by up to about a work voxel along the normal, hence the default tolerance
//     of 1.5 work voxels. It is not widened for slanting rays (along which that gap grows): a
//     wider one counts wall behind a thin fold as seen. So wall seen at a grazing angle may
//     count as unseen, never the other way.
// Each element is decided on its own (one projection per element, not one element per pixel),
// so far walls whose elements are smaller than a pixel are counted correctly.
//
// Passes. Each frame is counted for a pass (0 to 7: the window counts 0 forward, 1 backward and
// kReviewPass for review); an element keeps one bit per pass, and coverage can be asked for any set
// of passes. Marking visits only the bricks of elements within the viewing distance; it is
// multithreaded by brick and its result does not depend on the thread count (each element is
// decided by itself).
#pragma once

#include "navigation/wall_surface.h"
#include "renderer/camera.h"
#include "renderer/raycaster.h"

#include <glm/vec3.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

namespace leapscope {

// The pass looks at missed regions count for, in the window and in `leapscope coverage`;
// flights take the passes below it.
constexpr int kReviewPass = 7;

struct CoverageSettings {
    double viewDistanceMm = 50.0;
    double maxGrazingDeg = 90.0;    // angle from the wall's normal; 90: any facing element
    double depthToleranceMm = 0.0;  // 0: 1.5 times the largest work-grid spacing
};

struct MissedRegion {
    double areaMm2 = 0.0;
    glm::dvec3 centerMm{0.0};  // area-weighted mean of its elements' centres
    glm::dvec3 anchorMm{0.0};  // the centre of its element nearest to centerMm
    glm::dvec3 normal{0.0};    // area-weighted mean normal into the wall (unit)
    std::vector<uint32_t> elements;
};

class CoverageMap {
  public:
    CoverageMap(std::shared_ptr<const WallSurface> surface, const CoverageSettings& settings = {});

    // Marks the elements seen in one frame, rendered from `camera` with first-hit `depth` (the
    // render's size), for pass `pass` (0..7). Returns the number of elements newly seen in this
    // pass. Throws std::invalid_argument for a bad pass or an empty depth image.
    int64_t markFrame(const Camera& camera, const DepthImage& depth, int pass);

    // Seen area / total area over the passes in `passes` (bit p: pass p), 0 when there is no wall.
    double coverage(uint8_t passes = 0xff) const;
    double seenAreaMm2(uint8_t passes = 0xff) const;
    bool seen(size_t element, uint8_t passes = 0xff) const {
        return (bits_[element] & passes) != 0;
    }

    // Connected patches of elements not seen in `passes` (elements sharing an edge), with at
    // least minAreaMm2, largest first.
    std::vector<MissedRegion> missedRegions(double minAreaMm2, uint8_t passes = 0xff) const;

    // The part of `region` not seen in `passes` yet, as a region of its own (its area, centre,
    // anchor and normal), to look at next.
    MissedRegion unseenPart(const MissedRegion& region, uint8_t passes = 0xff) const;

    // The share of a region's area seen in `passes`; a region counts as seen once half of it is.
    double seenShare(const MissedRegion& region, uint8_t passes = 0xff) const;

    // The share of the area of the elements within radiusMm of center (a polyp) that was seen.
    // NaN when no element is that close.
    double seenShareWithin(const glm::dvec3& centerMm, double radiusMm,
                           uint8_t passes = 0xff) const;

    const WallSurface& surface() const { return *surface_; }
    const CoverageSettings& settings() const { return settings_; }
    double depthToleranceMm() const { return tolerance_; }

  private:
    std::shared_ptr<const WallSurface> surface_;
    CoverageSettings settings_;
    double tolerance_ = 0.0, cosGrazing_ = 0.0;
    std::vector<uint8_t> bits_;  // per element, bit p: seen in pass p
};

// A camera from which `region` can be inspected: at the point of `centerlineMm` nearest to the
// region from which its anchor is within `viewDistanceMm`, seen at most 75 degrees off the
// region's normal, and in the lumen's line of sight (every point of the segment in the lumen of
// `field`), looking at the anchor. Nothing when no such point exists.
std::optional<Camera> viewpointFor(const MissedRegion& region,
                                   const std::vector<glm::dvec3>& centerlineMm,
                                   const DistanceField& field, double viewDistanceMm,
                                   double fovDeg = 70.0);

}  // namespace leapscope
