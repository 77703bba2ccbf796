// A finding's key image, as a report keeps it: the 3-D view the finding was marked in with its
// measurement drawn, beside the axial slice through it, over a caption.
//
//   +--------------------------+-----------+
//   |  3-D view (any size)     |  axial    |   measurement in yellow: its ends as dots, the line
//   |  W x H                   |  H x H    |   between them; unmeasured: a ring at the position
//   +--------------------------+-----------+
//   | Finding 2: 7.4 mm (6 to 9 mm), 412 mm from the rectum |  kKeyImageCaptionHeight pixels
//
// The slice shows kKeyImageSliceMm around the finding (enough for a polyp and the wall around
// it) in the soft-tissue window, the patient's sides lettered (R, L, A, P: axial is seen from the
// feet), a crosshair at the finding's position and the measurement projected onto the plane.
#pragma once

#include "app/findings.h"
#include "renderer/camera.h"
#include "renderer/image.h"
#include "renderer/volume.h"

#include <string>

namespace leapscope {

constexpr int kKeyImageCaptionHeight = 24;
constexpr double kKeyImageSliceMm = 60.0;
// The measurement's colour (opaque yellow).
constexpr glm::vec4 kMeasureColour{1.0f, 1.0f, 0.0f, 1.0f};

// The key image of `finding` marked in `view3d`, the frame `camera` rendered: (W + H) x
// (H + kKeyImageCaptionHeight) pixels, opaque (the view composited over black). Throws
// std::invalid_argument for an empty view or a degenerate camera.
Image keyImage(const Image& view3d, const Camera& camera, const Finding& finding,
               const Volume& volume);

// "Finding 2: 7.4 mm (6 to 9 mm), 412 mm from the rectum" (the distance only when known; "not
// measured" for no size).
std::string keyImageCaption(const Finding& finding);

}  // namespace leapscope
