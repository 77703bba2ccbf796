#include "datasets/fields.h"

#include "datasets/detail/colon_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace leapscope {

// ---- ColonField ------------------------------------------------------------------------------

ColonField::ColonField(const ColonParams& params) : model_(detail::buildColonModel(params)) {}

double ColonField::value(const glm::dvec3& worldMm) const {
    return detail::colonHu(*model_, worldMm);
}

glm::dvec3 ColonField::gradient(const glm::dvec3& worldMm) const {
    // The step trades truncation, h^2 |f'''| / 6, against rounding, delta / h. f''' is largest
    // in the blends, about the edge's own 128 x 1040 HU / blend^3 (6100 HU/mm^3 at the default
    // 2.8 mm); delta, the error of one value, is dominated by positions of up to 1000 mm
    // rounded to 1e-13 mm times slopes of about 1000 HU/mm: 1e-10 HU. h = 1e-4 mm gives about
    // 1e-5 HU/mm of error, a relative 1e-8 of the wall's slope, and straddles a kink only
    // within 1e-4 mm.
    constexpr double h = 1e-4;
    glm::dvec3 g;
    for (int a = 0; a < 3; ++a) {
        glm::dvec3 hi = worldMm, lo = worldMm;
        hi[a] += h;
        lo[a] -= h;
        g[a] = (value(hi) - value(lo)) / (hi[a] - lo[a]);  // the step as rounded
    }
    return g;
}

double ColonField::lipschitz() const { return detail::colonLipschitz(*model_); }

const ColonTruth& ColonField::truth() const { return detail::colonTruth(*model_); }

// ---- SphereField -----------------------------------------------------------------------------

double SphereField::value(const glm::dvec3& p) const {
    const glm::dvec3 d = p - center_;
    const double signedDistance = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z) - radius_;
    // Smoothstep over one voxel centred on the surface: 1 inside, 0 outside.
    const double t = std::clamp(0.5 - signedDistance, 0.0, 1.0);
    return value_ * t * t * (3.0 - 2.0 * t);
}

glm::dvec3 SphereField::gradient(const glm::dvec3& p) const {
    const glm::dvec3 d = p - center_;
    const double distance = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    // At the centre the ball is flat or (radius below 0.5) a cone's tip: no direction.
    if (distance == 0.0) return glm::dvec3(0.0);
    // The smoothstep's slope 6 t (1 - t) vanishes where t is clamped.
    const double t = std::clamp(0.5 - (distance - radius_), 0.0, 1.0);
    return (-value_ * 6.0 * t * (1.0 - t) / distance) * d;
}

double SphereField::lipschitz() const { return std::abs(value_) * 1.5; }

// ---- LinearRampField -------------------------------------------------------------------------

double LinearRampField::value(const glm::dvec3& p) const {
    return offset_ + gradient_.x * p.x + gradient_.y * p.y + gradient_.z * p.z;
}

double LinearRampField::lipschitz() const {
    return std::sqrt(gradient_.x * gradient_.x + gradient_.y * gradient_.y +
                     gradient_.z * gradient_.z);
}

// ---- MarschnerLobbField ----------------------------------------------------------------------

double MarschnerLobbField::value(const glm::dvec3& p) const {
    return marschnerLobb(p, fM_, alpha_);
}

// With c = 1 / (2 (1 + alpha)):
//   d rho / dz = -c (pi / 2) cos(pi z / 2),
//   d rho / dx = c alpha rho_r'(r) x / r, rho_r'(r) = pi^2 fM sin(2 pi fM cos(pi r / 2)) sin(pi r /
//   2),
// and likewise y; sin(pi r / 2) / r tends to pi / 2 on the axis, so the gradient is smooth there.
glm::dvec3 MarschnerLobbField::gradient(const glm::dvec3& p) const {
    constexpr double pi = std::numbers::pi;
    const double c = 1.0 / (2.0 * (1.0 + alpha_));
    const double r = std::sqrt(p.x * p.x + p.y * p.y);
    const double sinOverR = r > 0.0 ? std::sin(pi * r / 2.0) / r : pi / 2.0;
    const double radial =
        c * alpha_ * pi * pi * fM_ * std::sin(2.0 * pi * fM_ * std::cos(pi * r / 2.0)) * sinOverR;
    return {radial * p.x, radial * p.y, -c * (pi / 2.0) * std::cos(pi * p.z / 2.0)};
}

// Each sine and cosine above is at most 1 in magnitude, so the radial part is at most
// |c alpha| pi^2 |fM| and the axial one |c| pi / 2, perpendicular to it. Nearly attained: near
// r = 1 where cos(pi r / 2) = 1 / (4 fM), at z = 0.
double MarschnerLobbField::lipschitz() const {
    constexpr double pi = std::numbers::pi;
    const double c = std::abs(1.0 / (2.0 * (1.0 + alpha_)));
    return c * std::hypot(pi / 2.0, alpha_ * pi * pi * fM_);
}

}  // namespace leapscope
