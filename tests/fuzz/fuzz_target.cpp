#include "tests/fuzz/fuzz_target.h"

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include <unistd.h>

#include <cmath>
#include <fstream>
#include <system_error>

namespace leapscope::fuzz {

namespace {

fs::path makeScratchDir() {
    fs::path base;
    if (const char* t = std::getenv("TMPDIR"); t && *t) {
        base = t;
    } else {
        std::error_code ec;
        base = fs::is_directory("/dev/shm", ec) ? fs::path("/dev/shm") : fs::path("/tmp");
    }
    const fs::path dir = base / ("leapscope-fuzz-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    return dir;
}

// Removes the scratch folder when the process exits normally.
struct ScratchDir {
    fs::path path = makeScratchDir();
    ~ScratchDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
};

}  // namespace

const fs::path& scratchDir() {
    static const ScratchDir dir;
    return dir.path;
}

void clearScratch() {
    const fs::path& dir = scratchDir();
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) fs::remove_all(e, ec);
}

fs::path writeScratch(const std::string& name, Bytes bytes) {
    const fs::path p = scratchDir() / name;
    fs::create_directories(p.parent_path());
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    if (!out) brokenPromise("the fuzz target cannot write " + p.string());
    return p;
}

Variant takeVariant(Bytes input, unsigned variants) {
    if (input.empty()) return {};
    return {input[0] % variants, input.subspan(1)};
}

std::pair<Bytes, Bytes> splitAtBlankLine(Bytes bytes) {
    for (size_t i = 0; i + 1 < bytes.size(); ++i) {
        if (bytes[i] == '\n' && bytes[i + 1] == '\n') {
            return {bytes.first(i + 1), bytes.subspan(i + 2)};
        }
    }
    return {bytes, Bytes()};
}

void brokenPromise(const std::string& what) {
    std::fprintf(stderr, "leapscope fuzz target: broken promise: %s\n", what.c_str());
    std::abort();
}

void checkVolume(const Volume& v) {
    const glm::i64vec3 d = v.dims();
    for (int a = 0; a < 3; ++a) {
        if (d[a] < 1 || d[a] > kMaxAxisVoxels) brokenPromise("a volume with an axis out of range");
    }
    if (v.byteCount() != size_t(v.voxelCount()) * voxelTypeSize(v.type())) {
        brokenPromise("a volume whose bytes are not its voxels");
    }
    for (int a = 0; a < 3; ++a) {
        if (!(v.spacing()[a] >= kMinSpacingMm && v.spacing()[a] <= kMaxSpacingMm)) {
            brokenPromise("a volume with a spacing out of range");
        }
        if (!std::isfinite(v.origin()[a])) brokenPromise("a volume with a non-finite origin");
    }
    const glm::dmat3& r = v.direction();
    const glm::dmat3 rtR = glm::transpose(r) * r;
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            if (!(std::abs(rtR[i][j] - (i == j ? 1.0 : 0.0)) < 1e-6)) {
                brokenPromise("a volume whose direction is not a rotation");
            }
        }
    }
    if (!(std::abs(glm::determinant(r) - 1.0) < 1e-6)) {
        brokenPromise("a volume whose direction is a mirror");
    }
    if (v.type() == VoxelType::F32) {
        const float* f = v.data<float>();
        for (int64_t i = 0; i < v.voxelCount(); ++i) {
            if (!(std::abs(f[i]) <= kMaxVoxelMagnitude)) {
                brokenPromise("an f32 volume with a voxel that was not sanitized");
            }
        }
    }
}

}  // namespace leapscope::fuzz
