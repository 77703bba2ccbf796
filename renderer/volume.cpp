#include "renderer/volume.h"

#if defined(__linux__)
#include <sys/mman.h>
#endif

#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <sstream>
#include <stdexcept>
#include <type_traits>

namespace leapscope {

namespace {
constexpr size_t kHugePage = size_t(2) << 20;
constexpr size_t kHugeFrom = size_t(8) << 20;  // smaller buffers use the ordinary heap

size_t roundedUp(size_t bytes) { return (bytes + kHugePage - 1) / kHugePage * kHugePage; }
}  // namespace

template <typename T>
void* VoxelAllocator<T>::allocateVoxels(size_t bytes) {
    if (bytes < kHugeFrom) return ::operator new(bytes);
    void* p = std::aligned_alloc(kHugePage, roundedUp(bytes));
    if (!p) throw std::bad_alloc();
#if defined(__linux__)
    madvise(p, roundedUp(bytes), MADV_HUGEPAGE);  // a hint: without huge pages all still works
#endif
    return p;
}

template <typename T>
void VoxelAllocator<T>::freeVoxels(void* p, size_t bytes) {
    if (bytes < kHugeFrom) {
        ::operator delete(p);
    } else {
        std::free(p);
    }
}

template struct VoxelAllocator<std::byte>;
template struct VoxelAllocator<float>;  // GradientVolume

const char* voxelTypeName(VoxelType type) {
    switch (type) {
        case VoxelType::U8:
            return "u8";
        case VoxelType::U16:
            return "u16";
        case VoxelType::I16:
            return "i16";
        case VoxelType::F32:
            return "f32";
    }
    return "?";
}

size_t voxelTypeSize(VoxelType type) {
    switch (type) {
        case VoxelType::U8:
            return 1;
        case VoxelType::U16:
            return 2;
        case VoxelType::I16:
            return 2;
        case VoxelType::F32:
            return 4;
    }
    return 1;
}

glm::dmat3 checkedRotation(const glm::dmat3& d) {
    for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) {
            if (!std::isfinite(d[c][r])) {
                throw std::invalid_argument("volume direction has a non-finite entry");
            }
        }
    }
    const double kTolerance = 1e-6;
    const glm::dmat3 gram = glm::transpose(d) * d;
    double worst = 0.0;
    for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) worst = std::max(worst, std::abs(gram[c][r] - (r == c)));
    }
    if (worst > kTolerance) {
        std::ostringstream msg;
        msg << "volume direction is not a rotation: its axes are not orthonormal (off by " << worst
            << "); sheared grids must be resampled first";
        throw std::invalid_argument(msg.str());
    }
    if (glm::determinant(d) < 0.0) {
        throw std::invalid_argument(
            "volume direction is a reflection (determinant -1), not a rotation: reverse one axis "
            "of the voxels first");
    }
    // Already orthonormal to rounding (the output of this function, read back): unchanged, so
    // that a direction survives save and load to the bit.
    if (worst <= 1e-13) return d;
    // Gram-Schmidt on i and j; k completes the right-handed frame.
    const glm::dvec3 i = glm::normalize(d[0]);
    const glm::dvec3 j = glm::normalize(d[1] - glm::dot(d[1], i) * i);
    return glm::dmat3(i, j, glm::cross(i, j));
}

Volume::Volume(VoxelType type, glm::i64vec3 dims, glm::dvec3 spacingMm, glm::dvec3 originMm,
               const glm::dmat3& direction)
    : type_(type), dims_(dims) {
    placement_.spacing = spacingMm;
    placement_.origin = originMm;
    for (int a = 0; a < 3; ++a) {
        if (dims[a] <= 0) {
            std::ostringstream msg;
            msg << "volume size must be positive on every axis, got " << dims.x << " x " << dims.y
                << " x " << dims.z;
            throw std::invalid_argument(msg.str());
        }
        if (dims[a] > kMaxAxisVoxels) {
            std::ostringstream msg;
            msg << "volume axis of " << dims[a] << " voxels is longer than the " << kMaxAxisVoxels
                << " that float sample positions can address";
            throw std::invalid_argument(msg.str());
        }
        if (!(spacingMm[a] >= kMinSpacingMm && spacingMm[a] <= kMaxSpacingMm)) {
            std::ostringstream msg;
            msg << "voxel spacing must be between " << kMinSpacingMm << " and " << kMaxSpacingMm
                << " mm, got " << spacingMm.x << " " << spacingMm.y << " " << spacingMm.z;
            throw std::invalid_argument(msg.str());
        }
        if (!std::isfinite(originMm[a])) throw std::invalid_argument("volume origin is not finite");
    }
    // Size arithmetic with overflow checks: the product must fit in int64 and in size_t bytes.
    const int64_t kMax = std::numeric_limits<int64_t>::max();
    const int64_t elem = static_cast<int64_t>(voxelTypeSize(type));
    if (dims.x > kMax / dims.y || dims.x * dims.y > kMax / dims.z ||
        dims.x * dims.y * dims.z > kMax / elem) {
        throw std::invalid_argument("volume size overflows 64-bit byte count");
    }
    placement_.direction = checkedRotation(direction);
    bytes_.assign(static_cast<size_t>(dims.x * dims.y * dims.z * elem), std::byte{0});
}

namespace {

// The world box around the eight corners of a rotated grid's extent; bit-exact axis-aligned
// bounds when the grid is axis-aligned.
void worldBounds(const GridPlacement& g, glm::i64vec3 dims, glm::dvec3& lo, glm::dvec3& hi) {
    if (g.axisAligned()) {
        lo = g.origin - 0.5 * g.spacing;
        hi = g.origin + (glm::dvec3(dims) - 0.5) * g.spacing;
        return;
    }
    lo = glm::dvec3(std::numeric_limits<double>::infinity());
    hi = -lo;
    for (int c = 0; c < 8; ++c) {
        const glm::dvec3 corner(c & 1 ? dims.x - 0.5 : -0.5, c & 2 ? dims.y - 0.5 : -0.5,
                                c & 4 ? dims.z - 0.5 : -0.5);
        lo = glm::min(lo, g.indexToWorld(corner));
        hi = glm::max(hi, g.indexToWorld(corner));
    }
}

}  // namespace

glm::dvec3 Volume::boundsMinMm() const {
    glm::dvec3 lo, hi;
    worldBounds(placement_, dims_, lo, hi);
    return lo;
}

glm::dvec3 Volume::boundsMaxMm() const {
    glm::dvec3 lo, hi;
    worldBounds(placement_, dims_, lo, hi);
    return hi;
}

void Volume::checkType(VoxelType t) const {
    if (t != type_) {
        throw std::logic_error(std::string("volume holds ") + voxelTypeName(type_) +
                               " voxels, accessed as " + voxelTypeName(t));
    }
}

double Volume::value(int64_t i, int64_t j, int64_t k) const {
    const int64_t n = index(i, j, k);
    return dispatchVoxelType(type_, [&](auto* tag) -> double {
        using T = std::remove_pointer_t<decltype(tag)>;
        return static_cast<double>(reinterpret_cast<const T*>(bytes_.data())[n]);
    });
}

void Volume::setValue(int64_t i, int64_t j, int64_t k, double v) {
    const int64_t n = index(i, j, k);
    dispatchVoxelType(type_, [&](auto* tag) {
        using T = std::remove_pointer_t<decltype(tag)>;
        T out;
        if constexpr (std::is_floating_point_v<T>) {
            out = static_cast<T>(v);
        } else {
            const double lo = std::numeric_limits<T>::lowest();
            const double hi = std::numeric_limits<T>::max();
            out = static_cast<T>(std::lround(std::clamp(std::isnan(v) ? lo : v, lo, hi)));
        }
        reinterpret_cast<T*>(bytes_.data())[n] = out;
    });
}

int64_t Volume::sanitize() {
    if (type_ != VoxelType::F32) return 0;
    float* v = reinterpret_cast<float*>(bytes_.data());
    const int64_t n = voxelCount();
    int64_t changed = 0;
    for (int64_t i = 0; i < n; ++i) {
        const float x = v[i];
        float y = x;
        if (std::isnan(x))
            y = -kMaxVoxelMagnitude;
        else if (x > kMaxVoxelMagnitude)
            y = kMaxVoxelMagnitude;
        else if (x < -kMaxVoxelMagnitude)
            y = -kMaxVoxelMagnitude;
        if (!(y == x)) {
            v[i] = y;
            ++changed;
        }
    }
    sanitized_ += changed;
    return changed;
}

void Volume::valueRange(double& lo, double& hi) const {
    lo = std::numeric_limits<double>::infinity();
    hi = -lo;
    const int64_t n = voxelCount();
    dispatchVoxelType(type_, [&](auto* tag) {
        using T = std::remove_pointer_t<decltype(tag)>;
        const T* v = reinterpret_cast<const T*>(bytes_.data());
        T mn = n > 0 ? v[0] : T(0), mx = mn;
        for (int64_t i = 1; i < n; ++i) {
            mn = std::min(mn, v[i]);
            mx = std::max(mx, v[i]);
        }
        lo = static_cast<double>(mn);
        hi = static_cast<double>(mx);
    });
}

}  // namespace leapscope
