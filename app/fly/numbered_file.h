// Numbered output files that never overwrite: leapscope-shot-001.png, leapscope-shot-002.png, ...
#pragma once

#include <filesystem>
#include <string>

namespace leapscope {

// The file name for number n: "<prefix>-<n, at least 3 digits><ext>", e.g.
// numberedName("leapscope-shot", 7, ".png") == "leapscope-shot-007.png".
std::string numberedName(const std::string& prefix, int n, const std::string& ext);

// Reserves the next free numbered file in `dir`: one past the highest number already there (so
// numbers keep increasing when earlier files were deleted), created empty with O_EXCL so that
// two processes, or a file appearing meanwhile, can never get the same name. The caller then
// writes the real content atomically over the placeholder (temporary file + rename), or removes
// it on failure. Throws std::runtime_error naming the folder when no file can be created.
std::filesystem::path reserveNumberedFile(const std::filesystem::path& dir,
                                          const std::string& prefix, const std::string& ext);

}  // namespace leapscope
