#include "datasets/colon_cache.h"

#include "datasets/detail/io_common.h"
#include "datasets/volume_io.h"
#include "renderer/util/atomic_file.h"
#include "renderer/util/file_error.h"

#include <zlib.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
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

// Why create_directories(dir) failed with `ec`, in words that fit the confusing cases: a file
// where the folder or one of its parents should be (errno says only "Not a directory") and a
// dangling symbolic link ("File exists").
std::string folderProblem(const fs::path& dir, const std::error_code& ec) {
    std::error_code ignored;
    const fs::file_status link = fs::symlink_status(dir, ignored);
    const fs::file_status target = fs::status(dir, ignored);
    if (fs::exists(target) && !fs::is_directory(target)) {
        return "cannot be the cache folder: it is a file, not a folder";
    }
    if (ec == std::errc::not_a_directory) {
        for (fs::path p = dir.parent_path(); !p.empty() && p != p.parent_path();
             p = p.parent_path()) {
            const fs::file_status s = fs::status(p, ignored);
            if (fs::exists(s) && !fs::is_directory(s)) {
                return "cannot create the cache folder: '" + p.string() +
                       "' is a file, not a folder";
            }
        }
    }
    if (fs::is_symlink(link) && !fs::exists(target) && ec == std::errc::file_exists) {
        return "cannot create the cache folder: it is a symbolic link to '" +
               fs::read_symlink(dir, ignored).string() + "', which does not exist";
    }
    return "cannot create the cache folder: " + ec.message();
}

CachePaths cachePaths(const ColonParams& params) {
    const fs::path dir = colonCacheDir();
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw VolumeFileError(dir, folderProblem(dir, ec));
    return cachePathsIn(dir, params);
}

// Throws VolumeFileError naming the folder when no file can be created in it (no write or no
// search permission, a read-only mount), before a colon is generated for nothing: the full-size
// one takes seconds. A probe file is created and removed, as checkWritable does, for the errno.
void checkFolderWritable(const CachePaths& paths) {
    const fs::path probe = temporaryBeside(paths.truth);
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) {
        throw VolumeFileError(
            paths.truth.parent_path(),
            std::string("cannot write in the cache folder: ") + std::strerror(errno));
    }
    ::close(fd);
    std::error_code ec;
    fs::remove(probe, ec);
}

uint32_t addCrc(uint32_t crc, const void* data, size_t n) {
    return uint32_t(crc32_z(crc, static_cast<const Bytef*>(data), n));
}

// Of the numbers as they are in memory: the JSON writer spells each double so that it reads
// back the same, so a truth file that reads at all gives the bytes it was written from.
uint32_t truthCrc32(const ColonTruth& truth) {
    const uint64_t counts[2] = {truth.centerlineMm.size(), truth.polyps.size()};
    uint32_t crc = addCrc(0, counts, sizeof counts);
    for (const glm::dvec3& p : truth.centerlineMm) {
        const double v[3] = {p.x, p.y, p.z};
        crc = addCrc(crc, v, sizeof v);
    }
    for (const ColonTruth::Polyp& p : truth.polyps) {
        const double v[4] = {p.centerMm.x, p.centerMm.y, p.centerMm.z, p.radiusMm};
        crc = addCrc(crc, v, sizeof v);
    }
    return crc;
}

// The truth's check was written for these parameters and this truth. A truth without one (a
// file from before the check, or not from the cache) does not match: it is regenerated, which
// costs one generation, rather than trusted.
bool truthMatches(const ColonTruth& truth, const ColonParams& params) {
    const auto& c = truth.cacheCheck;
    return c && c->dims == params.dims && c->spacing == params.spacing &&
           c->truthCrc32 == truthCrc32(truth);
}

bool cached(const CachePaths& paths) {
    std::error_code ec;
    return fs::is_regular_file(paths.nrrd, ec) && fs::is_regular_file(paths.truth, ec);
}

// The cached pair, verified against the truth's check, or nothing when it is missing, damaged
// or changed since the cache wrote it. The truth is read first: it is small and, failing, saves
// loading the volume.
std::optional<SyntheticColon> loadVerified(const CachePaths& paths, const ColonParams& params) {
    if (!cached(paths)) return std::nullopt;
    try {
        ColonTruth truth = readColonTruthJson(paths.truth);
        if (!truthMatches(truth, params)) return std::nullopt;
        Volume volume = loadNrrd(paths.nrrd);
        if (volume.type() != VoxelType::I16 || volume.dims() != params.dims ||
            volume.spacing() != params.spacing || volume.origin() != glm::dvec3(0.0) ||
            volume.direction() != glm::dmat3(1.0) ||
            volumeCrc32(volume) != truth.cacheCheck->volumeCrc32) {
            return std::nullopt;
        }
        truth.cacheCheck.reset();  // as generateColon gives it
        return SyntheticColon{std::move(volume), std::move(truth)};
    } catch (const std::exception&) {
        // Damaged or foreign files under our name: whatever the readers refuse them for (a
        // FileError, or should a damaged header get past the loader, whatever else it throws),
        // the pair is not the cache's and is replaced.
        return std::nullopt;
    }
}

SyntheticColon generate(const ColonParams& params, const ProgressCallback& progress) {
    ProgressCallback scaled;
    if (progress) scaled = [&](double f) { progress(kGenerateShare * f); };
    return generateColon(params, scaled);
}

void save(const SyntheticColon& colon, const CachePaths& paths) {
    ColonTruth truth = colon.truth;
    truth.cacheCheck = colonCacheCheck(colon);
    writeColonTruthJson(truth, paths.truth);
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

}  // namespace

uint32_t volumeCrc32(const Volume& volume) {
    // One call over the whole buffer: zlib 1.2.13's crc32_z takes a size_t length.
    return addCrc(0, volume.rawData(), volume.byteCount());
}

ColonTruth::CacheCheck colonCacheCheck(const SyntheticColon& colon) {
    return {colon.volume.dims(), colon.volume.spacing(), volumeCrc32(colon.volume),
            truthCrc32(colon.truth)};
}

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
    if (loadVerified(paths, params)) {
        if (progress) progress(1.0);
        return paths.nrrd;
    }
    checkFolderWritable(paths);
    generateAndSave(params, paths, progress);
    return paths.nrrd;
}

SyntheticColon loadCachedColon(const ColonParams& params, const ProgressCallback& progress,
                               std::string* cacheProblem) {
    // Every problem of the cache (no folder or one that cannot be created, written or searched,
    // a full disk) is a FileError or, without a cache folder at all, a runtime_error: the colon
    // is then generated in memory, and the problem said.
    std::optional<CachePaths> paths;
    std::string problem;
    try {
        paths = cachePaths(params);
        if (std::optional<SyntheticColon> colon = loadVerified(*paths, params)) {
            if (progress) progress(1.0);
            return std::move(*colon);
        }
        checkFolderWritable(*paths);
    } catch (const std::runtime_error& e) {
        problem = e.what();
    }
    SyntheticColon colon = generate(params, progress);
    if (problem.empty()) {
        try {
            save(colon, *paths);
        } catch (const std::runtime_error& e) {  // a full disk, a folder at a file's name
            problem = e.what();
        }
    }
    if (cacheProblem && !problem.empty()) *cacheProblem = problem;
    if (progress) progress(1.0);
    return colon;
}

std::optional<ColonTruth> cachedColonTruth(const ColonParams& params) {
    try {
        const CachePaths paths = cachePathsIn(colonCacheDir(), params);
        if (!cached(paths)) return std::nullopt;
        ColonTruth truth = readColonTruthJson(paths.truth);
        // The truth's own checksum, not the volume's: that would mean loading the volume.
        if (!truthMatches(truth, params)) return std::nullopt;
        truth.cacheCheck.reset();
        return truth;
    } catch (const std::runtime_error&) {  // no cache folder, a damaged truth file (FileError)
        return std::nullopt;
    }
}

}  // namespace leapscope
