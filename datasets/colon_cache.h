// A disk cache of generated colons, so tools and benchmarks pay for the full-size colon once.
//
// Folder: $LEAPSCOPE_CACHE_DIR, else $XDG_CACHE_HOME/leapscope, else $HOME/.cache/leapscope.
// Files: NAME.nrrd (gzip) and NAME.truth.json, where NAME encodes the generator version, seed,
// dims and spacing, e.g. "colon-v2-seed1-512x512x361-0.7x0.7x0.7mm". Both are written atomically
// (temporary file, then rename) with the truth first, so a present NRRD means a complete pair
// and an interrupted generation leaves nothing that a later run would take for a cached colon.
// Concurrent processes may both generate; the last rename wins with identical content.
//
// Integrity. The truth file records the volume's dims and spacing, a CRC-32 of its voxel bytes
// and one of the truth's own numbers (ColonTruth::CacheCheck). A cached pair is used only when
// both files read and every one of them matches; otherwise (a file changed, truncated or
// replaced behind leapscope's back, or a truth file from before the check) it is regenerated.
#pragma once

#include "datasets/synthetic.h"

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace leapscope {

// Throws std::runtime_error when none of the environment variables is set.
std::filesystem::path colonCacheDir();
std::string colonCacheName(const ColonParams& params);
// NAME.truth.json beside a colon's volume file NAME.nrrd (or .nhdr, .mhd, .mha).
std::filesystem::path colonTruthPath(const std::filesystem::path& nrrd);

// The CRC-32 (zlib's) of a volume's voxel bytes as they are in memory (host byte order; a cache
// moved to a machine of the other order would only be regenerated). CRC-32 is enough here: it
// is to notice accidental change (a truncated copy, a disk error, a file edited or swapped by
// hand), not an attacker, who could forge any unkeyed checksum. Measured on the default
// 512 x 512 x 361 colon (189 MB) on 2 cores of an AMD EPYC guest: 33 to 37 ms, against 0.55 to
// 0.65 s to load its gzip NRRD, so a verified cache hit costs about 6% more.
uint32_t volumeCrc32(const Volume& volume);
// The check the cache writes into a colon's truth file.
ColonTruth::CacheCheck colonCacheCheck(const SyntheticColon& colon);

// The cached NRRD's path, generating and saving the colon first when it is not cached yet or
// the cached pair fails its check (the volume is loaded to verify it). Progress covers
// generation and saving; a cache hit reports 1.0 at once. Throws FileError naming the folder or
// the file when they cannot be written: VolumeFileError naming the folder, before generating,
// when it cannot be created or written in.
std::filesystem::path cachedColon(const ColonParams& params,
                                  const ProgressCallback& progress = ProgressCallback());

// The colon and its truth, from the cache (generated on first use). A cached pair that fails to
// load or fails its check is regenerated; a valid pair is used even in a read-only folder. When
// the cache cannot be written (no cache folder, a file or a symbolic-link loop in its place, a
// read-only one, one without search permission, a full disk), the colon is generated in memory
// all the same and `cacheProblem`, when given, says why it will be generated again next time,
// naming the folder or the file. Throws only what generateColon throws.
SyntheticColon loadCachedColon(const ColonParams& params,
                               const ProgressCallback& progress = ProgressCallback(),
                               std::string* cacheProblem = nullptr);

// The ground truth of a cached colon without loading its volume (for tools that need only the
// polyps and the centreline), or nothing when the colon is not cached, there is no cache folder
// or its truth file does not read or fails its own checksum (the volume's is not verified);
// the caller then loads the colon (loadCachedColon).
std::optional<ColonTruth> cachedColonTruth(const ColonParams& params);

}  // namespace leapscope
