#include "datasets/colon_cache.h"

#include "datasets/detail/io_common.h"
#include "datasets/volume_io.h"
#include "renderer/util/file_error.h"

#include <cstdlib>
#include <optional>
#include <stdexcept>

namespace leapscope {

namespace fs = std::filesystem;

namespace {

// Gzip level 1: the colon's noise makes higher levels several times slower for a few percent.
constexpr int kCacheCompressionLevel = 1;
// Share of the progress bar spent generating; the rest is saving.
constexpr double kGenerateShare = 0.8;

const char* nonEmptyEnv(const char* name) {
    const char* v = std::getenv(name);
    return v && *v ? v : nullptr;
}

struct CachePaths {
    fs::path nrrd, truth;
};

CachePaths cachePathsIn(const fs::path& dir, const ColonParams& params) {
    const fs::path nrrd = dir / (colonCacheName(params) + ".nrrd");
    return {nrrd, colonTruthPath(nrrd)};
}

CachePaths cachePaths(const ColonParams& params) {
    const fs::path dir = colonCacheDir();
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw VolumeFileError(dir, "cannot create the cache folder: " + ec.message());
    return cachePathsIn(dir, params);
}

SyntheticColon generate(const ColonParams& params, const ProgressCallback& progress) {
    ProgressCallback scaled;
    if (progress) scaled = [&](double f) { progress(kGenerateShare * f); };
    return generateColon(params, scaled);
}

void save(const SyntheticColon& colon, const CachePaths& paths) {
    writeColonTruthJson(colon.truth, paths.truth);
    VolumeSaveOptions options;
    options.compress = true;
    options.compressionLevel = kCacheCompressionLevel;
    saveNrrd(colon.volume, paths.nrrd, options);
}

// Generates and saves; returns the colon so a caller that wants it need not reload it.
SyntheticColon generateAndSave(const ColonParams& params, const CachePaths& paths,
                               const ProgressCallback& progress) {
    SyntheticColon colon = generate(params, progress);
    save(colon, paths);
    if (progress) progress(1.0);
    return colon;
}

bool cached(const CachePaths& paths) {
    std::error_code ec;
    return fs::is_regular_file(paths.nrrd, ec) && fs::is_regular_file(paths.truth, ec);
}

}  // namespace

fs::path colonCacheDir() {
    if (const char* d = nonEmptyEnv("LEAPSCOPE_CACHE_DIR")) return fs::path(d);
    if (const char* d = nonEmptyEnv("XDG_CACHE_HOME")) return fs::path(d) / "leapscope";
    if (const char* d = nonEmptyEnv("HOME")) return fs::path(d) / ".cache" / "leapscope";
    throw std::runtime_error("no cache folder: set LEAPSCOPE_CACHE_DIR, XDG_CACHE_HOME or HOME");
}

std::string colonCacheName(const ColonParams& p) {
    const auto f = [](double v) { return detail::formatDouble(v); };
    return "colon-v" + std::to_string(kColonGeneratorVersion) + "-seed" + std::to_string(p.seed) +
           "-" + std::to_string(p.dims.x) + "x" + std::to_string(p.dims.y) + "x" +
           std::to_string(p.dims.z) + "-" + f(p.spacing.x) + "x" + f(p.spacing.y) + "x" +
           f(p.spacing.z) + "mm";
}

fs::path colonTruthPath(const fs::path& nrrd) {
    fs::path truth = nrrd;
    truth.replace_extension(".truth.json");
    return truth;
}

fs::path cachedColon(const ColonParams& params, const ProgressCallback& progress) {
    const CachePaths paths = cachePaths(params);
    if (cached(paths)) {
        if (progress) progress(1.0);
        return paths.nrrd;
    }
    generateAndSave(params, paths, progress);
    return paths.nrrd;
}

SyntheticColon loadCachedColon(const ColonParams& params, const ProgressCallback& progress,
                               std::string* cacheProblem) {
    CachePaths paths;
    try {
        paths = cachePaths(params);
    } catch (const std::runtime_error& e) {  // no folder, or it cannot be created
        SyntheticColon colon = generate(params, progress);
        if (cacheProblem) *cacheProblem = e.what();
        if (progress) progress(1.0);
        return colon;
    }
    if (cached(paths)) {
        try {
            SyntheticColon colon{loadNrrd(paths.nrrd), readColonTruthJson(paths.truth)};
            if (colon.volume.type() == VoxelType::I16 && colon.volume.dims() == params.dims &&
                colon.volume.spacing() == params.spacing) {
                if (progress) progress(1.0);
                return colon;
            }
        } catch (const FileError&) {
            // Damaged or foreign files under our name (a volume the loader refuses, a truth file
            // the JSON reader refuses): replace them below.
        }
    }
    SyntheticColon colon = generate(params, progress);
    try {
        save(colon, paths);
    } catch (const std::runtime_error& e) {  // a read-only folder, a full disk: use it unsaved
        if (cacheProblem) *cacheProblem = e.what();
    }
    if (progress) progress(1.0);
    return colon;
}

std::optional<ColonTruth> cachedColonTruth(const ColonParams& params) {
    try {
        const CachePaths paths = cachePathsIn(colonCacheDir(), params);
        if (!cached(paths)) return std::nullopt;
        return readColonTruthJson(paths.truth);
    } catch (const std::runtime_error&) {  // no cache folder, a damaged truth file (FileError)
        return std::nullopt;
    }
}

}  // namespace leapscope
