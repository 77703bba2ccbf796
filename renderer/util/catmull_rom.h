// Catmull-Rom segments by the Barry-Goldman pyramid, shared by the colon's course (centripetal
// knots) and recorded-path playback (knots at the poses' times).
#pragma once

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <cmath>

namespace leapscope {

// The segment between p1 and p2 with knots t0 < t1 < t2 < t3, at u in [t1, t2].
inline glm::dvec3 catmullRom(const glm::dvec3& p0, const glm::dvec3& p1, const glm::dvec3& p2,
                             const glm::dvec3& p3, double t0, double t1, double t2, double t3,
                             double u) {
    const glm::dvec3 a1 = ((t1 - u) * p0 + (u - t0) * p1) / (t1 - t0);
    const glm::dvec3 a2 = ((t2 - u) * p1 + (u - t1) * p2) / (t2 - t1);
    const glm::dvec3 a3 = ((t3 - u) * p2 + (u - t2) * p3) / (t3 - t2);
    const glm::dvec3 b1 = ((t2 - u) * a1 + (u - t0) * a2) / (t2 - t0);
    const glm::dvec3 b2 = ((t3 - u) * a2 + (u - t1) * a3) / (t3 - t1);
    return ((t2 - u) * b1 + (u - t1) * b2) / (t2 - t1);
}

// Centripetal knots (square root of the chord lengths), t in [0, 1] from p1 to p2: they keep
// the curve free of cusps and self-loops within a segment. The points must be distinct.
inline glm::dvec3 centripetalCatmullRom(const glm::dvec3& p0, const glm::dvec3& p1,
                                        const glm::dvec3& p2, const glm::dvec3& p3, double t) {
    const double t1 = std::sqrt(glm::length(p1 - p0));
    const double t2 = t1 + std::sqrt(glm::length(p2 - p1));
    const double t3 = t2 + std::sqrt(glm::length(p3 - p2));
    return catmullRom(p0, p1, p2, p3, 0.0, t1, t2, t3, t1 + t * (t2 - t1));
}

}  // namespace leapscope
