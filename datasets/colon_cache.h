// A disk cache of generated colons, so tools and benchmarks pay for the full-size colon once.
//
// Folder: $LEAPSCOPE_CACHE_DIR, else $XDG_CACHE_HOME/leapscope, else $HOME/.cache/leapscope.
// Files: NAME.nrrd (gzip) and NAME.truth.json, where NAME encodes the generator version, seed,
// dims and spacing, e.g. "colon-v2-seed1-512x512x361-0.7x0.7x0.7mm". Both are written atomically
// (temporary file, then rename) with the truth first, so a present NRRD means a complete pair
// and an interrupted generation leaves nothing that a later run would take for a cached colon.
// Concurrent processes may both generate; the last rename wins with identical content.
#pragma once

#include "datasets/synthetic.h"

#include <filesystem>
#include <optional>
#include <string>

namespace leapscope {

// Throws std::runtime_error when none of the environment variables is set.
std::filesystem::path colonCacheDir();
std::string colonCacheName(const ColonParams& params);
// NAME.truth.json beside a colon's volume file NAME.nrrd (or .nhdr, .mhd, .mha).
std::filesystem::path colonTruthPath(const std::filesystem::path& nrrd);

// The cached NRRD's path, generating and saving the colon first when it is not cached yet.
// Progress covers generation and saving; a cache hit reports 1.0 at once. Throws FileError
// naming the folder or the file when they cannot be written (VolumeFileError for the folder).
std::filesystem::path cachedColon(const ColonParams& params,
                                  const ProgressCallback& progress = ProgressCallback());

// The colon and its truth, from the cache (generated on first use). A cached pair that fails to
// load or does not match the parameters is regenerated. When the cache cannot be written (no
// cache folder, a read-only one, a full disk), the colon is generated in memory all the same and
// `cacheProblem`, when given, says why it will be generated again next time.
SyntheticColon loadCachedColon(const ColonParams& params,
                               const ProgressCallback& progress = ProgressCallback(),
                               std::string* cacheProblem = nullptr);

// The ground truth of a cached colon without loading its volume (for tools that need only the
// polyps and the centreline), or nothing when the colon is not cached, there is no cache folder
// or its truth file does not read; the caller then loads the colon (loadCachedColon).
std::optional<ColonTruth> cachedColonTruth(const ColonParams& params);

}  // namespace leapscope
