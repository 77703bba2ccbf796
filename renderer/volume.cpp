#include "renderer/volume.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <type_traits>

namespace leapscope {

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

Volume::Volume(VoxelType type, glm::i64vec3 dims, glm::dvec3 spacingMm, glm::dvec3 originMm)
    : type_(type), dims_(dims), spacing_(spacingMm), origin_(originMm) {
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
    bytes_.assign(static_cast<size_t>(dims.x * dims.y * dims.z * elem), std::byte{0});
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
