#include "navigation/default_path.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>

namespace leapscope {

RecordedPath defaultFlightPath(const std::vector<glm::dvec3>& centerlineMm,
                               const DefaultPathSettings& s) {
    if (!(std::isfinite(s.speedMmPerS) && s.speedMmPerS > 0.0)) {
        throw std::invalid_argument("default path: speed must be finite and positive");
    }
    if (!(std::isfinite(s.intervalS) && s.intervalS > 0.0)) {
        throw std::invalid_argument("default path: interval must be finite and positive");
    }
    if (!(s.fovDeg > 0.0 && s.fovDeg < 180.0)) {
        throw std::invalid_argument("default path: fov must be in (0, 180)");
    }
    if (!(std::isfinite(s.lookAheadMm) && s.lookAheadMm >= 0.0)) {
        throw std::invalid_argument("default path: look-ahead must be finite and >= 0");
    }
    std::vector<glm::dvec3> points = centerlineMm;
    if (s.direction == TravelDirection::Backward) std::reverse(points.begin(), points.end());
    const CameraPath path(points, s.upHint);

    const double duration = path.lengthMm() / s.speedMmPerS;
    RecordedPath out;
    const CameraPathSettings view{s.lookAheadMm, s.fovDeg};
    for (int64_t i = 0;; ++i) {
        // The last pose sits at the very end unless a regular one already does (to 1 us).
        double t = double(i) * s.intervalS;
        const bool last = t >= duration - 1e-6;
        if (last) t = std::max(duration, out.poses.empty() ? 0.0 : out.poses.back().t + 1e-6);
        appendPose(out, poseFromCamera(
                            t, path.cameraAt(t * s.speedMmPerS, TravelDirection::Forward, view)));
        if (last) break;
    }
    return out;
}

RecordedPath defaultColonFlightPath(const std::vector<glm::dvec3>& truthCenterlineMm,
                                    DefaultPathSettings settings) {
    settings.direction = TravelDirection::Backward;
    return defaultFlightPath(truthCenterlineMm, settings);
}

RecordedPath shippedColonPath(const std::vector<glm::dvec3>& truthCenterlineMm) {
    const std::filesystem::path shipped =
        std::filesystem::path(LEAPSCOPE_DATA_DIR) / "paths" / "colon-default.path.json";
    if (std::filesystem::exists(shipped)) return readRecordedPath(shipped);
    return defaultColonFlightPath(truthCenterlineMm);
}

}  // namespace leapscope
