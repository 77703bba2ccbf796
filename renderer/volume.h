// A regular scalar volume: voxels of one type on a 3-D grid with anisotropic spacing.
//
// Coordinates. Voxel (i, j, k) sits at world position origin + direction * ((i, j, k) * spacing),
// in millimetres of patient space (see grid_placement.h): the direction is a rotation, the
// identity for an axis-aligned volume. "Index space" is the same grid in voxel units. x is the
// fastest-varying axis in memory. The renderer works in index space and moves the camera there
// once per frame.
//
// Border policy (used by every sampler in the renderer). The volume occupies the index-space box
// [-0.5, n - 0.5] on each axis, the extent of its voxels. Inside that box a sample is trilinear
// with its position clamped to [0, n - 1] (clamp to edge), so the outer half voxel repeats the
// border voxels. Outside the box there are no samples at all. An axis of size 1 is one voxel
// thick and constant along that axis.
//
// Non-finite f32 voxels. NaN and +-Inf have no meaning as a density and would poison the
// interpolation (Inf - Inf is NaN). When a volume is built from f32 data, +Inf becomes
// +kMaxVoxelMagnitude, -Inf and NaN become -kMaxVoxelMagnitude, and finite values are clamped
// to that range. The bound keeps differences and squared gradients finite in float; the change
// is counted in sanitizedVoxels() so loaders can tell the user.
#pragma once

#include "renderer/grid_placement.h"

#include <glm/ext/vector_int3_sized.hpp>
#include <glm/vec3.hpp>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace leapscope {

enum class VoxelType { U8, U16, I16, F32 };

const char* voxelTypeName(VoxelType type);
size_t voxelTypeSize(VoxelType type);

// Longest axis: sample positions are floats, exact for integers up to 2^24.
constexpr int64_t kMaxAxisVoxels = int64_t(1) << 24;

// Voxel spacing, in mm: from a nanometre to a kilometre. Far outside, squared distances (the
// centreline's distance transform, the camera's pixel spacing) underflow or overflow a double.
constexpr double kMinSpacingMm = 1e-6;
constexpr double kMaxSpacingMm = 1e6;

// Finite bound for f32 voxels (see the header comment). 1e18 squared times 3 is below FLT_MAX.
constexpr float kMaxVoxelMagnitude = 1e18f;

template <typename T>
struct VoxelTypeOf;
template <>
struct VoxelTypeOf<uint8_t> {
    static constexpr VoxelType value = VoxelType::U8;
};
template <>
struct VoxelTypeOf<uint16_t> {
    static constexpr VoxelType value = VoxelType::U16;
};
template <>
struct VoxelTypeOf<int16_t> {
    static constexpr VoxelType value = VoxelType::I16;
};
template <>
struct VoxelTypeOf<float> {
    static constexpr VoxelType value = VoxelType::F32;
};

// Voxel storage. Volumes of CT size (hundreds of MB) are placed in 2 MB-aligned memory that the
// kernel is asked to back with transparent huge pages: 512 times fewer page faults when the
// voxels are first written (on a virtual machine the faults of 4 KB pages cost more than the
// writing), and fewer TLB misses when rays sample them.
template <typename T>
struct VoxelAllocator {
    using value_type = T;
    VoxelAllocator() = default;
    template <typename U>
    VoxelAllocator(const VoxelAllocator<U>&) {}
    T* allocate(size_t n) { return static_cast<T*>(allocateVoxels(n * sizeof(T))); }
    void deallocate(T* p, size_t n) { freeVoxels(p, n * sizeof(T)); }
    template <typename U>
    bool operator==(const VoxelAllocator<U>&) const {
        return true;
    }
    template <typename U>
    bool operator!=(const VoxelAllocator<U>&) const {
        return false;
    }

    static void* allocateVoxels(size_t bytes);
    static void freeVoxels(void* p, size_t bytes);
};

class Volume {
  public:
    Volume() = default;

    // Allocates a zero-filled volume. Throws std::invalid_argument on a non-positive size, an
    // axis longer than kMaxAxisVoxels, a spacing outside [kMinSpacingMm, kMaxSpacingMm] (or not
    // a number), a non-finite origin, a direction that is not a rotation (checkedRotation), or
    // a byte count that overflows.
    Volume(VoxelType type, glm::i64vec3 dims, glm::dvec3 spacingMm = glm::dvec3(1.0),
           glm::dvec3 originMm = glm::dvec3(0.0), const glm::dmat3& direction = glm::dmat3(1.0));

    VoxelType type() const { return type_; }
    glm::i64vec3 dims() const { return dims_; }
    glm::dvec3 spacing() const { return placement_.spacing; }
    glm::dvec3 origin() const { return placement_.origin; }
    const glm::dmat3& direction() const { return placement_.direction; }
    const GridPlacement& placement() const { return placement_; }
    int64_t voxelCount() const { return dims_.x * dims_.y * dims_.z; }
    size_t byteCount() const { return bytes_.size(); }

    // Linear index of voxel (i, j, k), 64-bit so volumes past 2^32 voxels index correctly.
    int64_t index(int64_t i, int64_t j, int64_t k) const { return linearIndex(dims_, i, j, k); }
    static int64_t linearIndex(glm::i64vec3 dims, int64_t i, int64_t j, int64_t k) {
        return i + dims.x * (j + dims.y * k);
    }

    // Typed access; T must match type() (checked, throws std::logic_error).
    template <typename T>
    const T* data() const {
        checkType(VoxelTypeOf<T>::value);
        return reinterpret_cast<const T*>(bytes_.data());
    }
    template <typename T>
    T* data() {
        checkType(VoxelTypeOf<T>::value);
        return reinterpret_cast<T*>(bytes_.data());
    }
    void* rawData() { return bytes_.data(); }
    const void* rawData() const { return bytes_.data(); }

    // Voxel value as double, whatever the type (slow; for tests, tools and loaders).
    double value(int64_t i, int64_t j, int64_t k) const;
    void setValue(int64_t i, int64_t j, int64_t k, double v);

    // Applies the f32 policy of the header comment to every voxel; returns how many changed.
    // Loaders and generators call it after filling an f32 volume. No-op for integer types.
    int64_t sanitize();
    int64_t sanitizedVoxels() const { return sanitized_; }

    // World-space (mm) axis-aligned bounds of the voxels' extent, the index box [-1/2, n - 1/2]
    // placed in the world: origin - spacing / 2 .. origin + (n - 1/2) * spacing when axis-aligned.
    glm::dvec3 boundsMinMm() const;
    glm::dvec3 boundsMaxMm() const;

    // Smallest and largest voxel value (computed on demand).
    void valueRange(double& lo, double& hi) const;

  private:
    void checkType(VoxelType t) const;

    VoxelType type_ = VoxelType::U8;
    glm::i64vec3 dims_{0, 0, 0};
    GridPlacement placement_;
    std::vector<std::byte, VoxelAllocator<std::byte>> bytes_;
    int64_t sanitized_ = 0;
};

// Calls f with a typed null pointer matching the volume's voxel type: the one place where the
// runtime voxel type becomes a template argument.
template <typename F>
decltype(auto) dispatchVoxelType(VoxelType type, F&& f) {
    switch (type) {
        case VoxelType::U8:
            return f(static_cast<uint8_t*>(nullptr));
        case VoxelType::U16:
            return f(static_cast<uint16_t*>(nullptr));
        case VoxelType::I16:
            return f(static_cast<int16_t*>(nullptr));
        case VoxelType::F32:
            break;
    }
    return f(static_cast<float*>(nullptr));
}

}  // namespace leapscope
