// The colon wall as surface elements: the faces between the lumen's voxels and the rest, on the
// lumen's work grid (navigation/lumen.h). What a reader has seen of the wall is counted on
// these (navigation/coverage.h).
//
// An element is one face of a lumen voxel whose neighbour across it is not lumen: it lies half a
// work voxel from the lumen voxel's centre. Its normal is the smooth wall's, into the wall (the
// distance field's gradient at the voxel, falling toward the wall; the face's own where the
// gradient vanishes), and its area is the face's (the product of the two other spacings) times
// the cosine between the two: the faces of a staircase then add up to the area of the smooth wall
// they step along (a plain face count overstates a sphere by half), and a wall at an angle to
// the grid faces a camera as the wall does, not as its steps do. Elements are 8 bytes each (the
// voxel's index, the face and the normal in 24 bits, octahedral) and grouped by bricks of
// 8 x 8 x 8 voxels, so a frame visits only the bricks near the camera. The surface is found in one pass over the work grid, multithreaded by brick slabs;
// its order does not depend on the thread count.
#pragma once

#include "navigation/distance_field.h"

#include <glm/ext/vector_int3_sized.hpp>
#include <glm/vec3.hpp>

#include <array>
#include <cstdint>
#include <utility>
#include <vector>

namespace leapscope {

class WallSurface {
  public:
    static constexpr int kBrick = 8;  // voxels per brick side

    // The faces of the lumen `field` (distance > 0: lumen; a DistanceField of segmentLumen).
    explicit WallSurface(const DistanceField& field);

    size_t size() const { return elements_.size(); }
    double totalAreaMm2() const { return totalAreaMm2_; }

    // Element i: its lumen voxel (work-grid index), its face (0..5: -x, +x, -y, +y, -z, +z in
    // grid axes), its centre (world mm), the wall's unit normal there and the face's (into the
    // wall, world axes), its area.
    glm::i64vec3 voxel(size_t i) const;
    int face(size_t i) const { return int(elements_[i] >> kNormalBits & 7u); }
    glm::dvec3 centerMm(size_t i) const;
    glm::dvec3 normal(size_t i) const;
    glm::dvec3 faceNormal(size_t i) const { return normals_[size_t(face(i))]; }
    double areaMm2(size_t i) const;

    // Bricks: the elements of brick b are [brickBegin(b), brickBegin(b + 1)).
    glm::i64vec3 bricks() const { return bricks_; }
    int64_t brickCount() const { return bricks_.x * bricks_.y * bricks_.z; }
    size_t brickBegin(int64_t b) const { return brickStart_[size_t(b)]; }
    // A brick's world bounding sphere (centre and radius, mm), the faces included.
    glm::dvec3 brickCenterMm(int64_t b) const;
    double brickRadiusMm() const { return brickRadiusMm_; }

    // The element of face `face` of lumen voxel `voxel`, or -1 when that face is not wall.
    int64_t find(const glm::i64vec3& voxel, int face) const;
    // The element nearest to world point p among the faces of the lumen voxels around it (the
    // 3 x 3 x 3 voxels about p's nearest voxel; a tie goes to either), or -1 when there is
    // none: the element a first-hit position lies on. The voxels are visited nearest first, and
    // one whose box is no nearer than the best face so far is skipped without a search.
    int64_t nearestElement(const glm::dvec3& pMm) const;

    const GridPlacement& grid() const { return grid_; }
    glm::i64vec3 dims() const { return dims_; }

  private:
    static constexpr int kNormalBits = 24;  // two 12-bit octahedral coordinates
    int64_t brickOf(const glm::i64vec3& v) const;
    // The elements of voxel v, [first, last): empty when it has none or lies off the grid.
    std::pair<size_t, size_t> facesOf(const glm::i64vec3& v) const;

    glm::i64vec3 dims_{0}, bricks_{0};
    GridPlacement grid_;
    // (voxel index << 3 | face) << 24 | the normal, by brick, then by index and face.
    std::vector<uint64_t> elements_;
    std::vector<size_t> brickStart_;  // brickCount() + 1 offsets
    std::array<glm::dvec3, 6> normals_{};
    std::array<double, 3> areas_{};  // a face across axis a has area areas_[a]
    double totalAreaMm2_ = 0.0, brickRadiusMm_ = 0.0;
};

}  // namespace leapscope
