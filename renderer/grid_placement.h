// Where a voxel grid sits in the world (patient coordinates, mm, LPS as DICOM and ITK use).
//
// Voxel (i, j, k) is at origin + direction * ((i, j, k) * spacing): the columns of `direction`
// are the world directions of the grid's i, j and k axes, and form a rotation (orthonormal,
// determinant +1). "Index space" is the grid in voxel units: worldToIndex() is the inverse map.
// A grid with the identity direction is axis-aligned; its maps are exactly the axis-aligned ones
// (origin + ijk * spacing and back), so nothing changes for such grids.
#pragma once

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

namespace leapscope {

struct GridPlacement {
    glm::dvec3 origin{0.0};   // mm, world position of voxel (0, 0, 0)
    glm::dvec3 spacing{1.0};  // mm between voxel centres along i, j, k
    glm::dmat3 direction{1.0};

    bool axisAligned() const { return direction == glm::dmat3(1.0); }

    // A vector from grid axes (mm along i, j, k) to world axes, and back.
    glm::dvec3 toWorldAxes(const glm::dvec3& v) const { return axisAligned() ? v : direction * v; }
    glm::dvec3 toGridAxes(const glm::dvec3& v) const {
        return axisAligned() ? v : glm::transpose(direction) * v;
    }

    glm::dvec3 indexToWorld(const glm::dvec3& ijk) const {
        return origin + toWorldAxes(ijk * spacing);
    }
    glm::dvec3 worldToIndex(const glm::dvec3& p) const { return toGridAxes(p - origin) / spacing; }
};

// Throws std::invalid_argument unless `direction` is a rotation to within 1e-6 (columns of unit
// length, orthogonal, determinant +1) with finite entries; returns it re-orthonormalised, so
// that cosines written with six decimals (as DICOM files hold them) give an exact rotation. A
// matrix already orthonormal to 1e-13 (such a result, read back from a file) comes back as is.
glm::dmat3 checkedRotation(const glm::dmat3& direction);

}  // namespace leapscope
