// Shared by the fuzz targets (tests/fuzz/*_fuzz.cpp): each defines LLVMFuzzerTestOneInput, which
// turns the input bytes into files in a scratch folder of its own, hands them to one of
// leapscope's readers, and checks what every reader promises (volume_io.h, file_error.h):
//   - it returns, or it throws FileError naming a file (nothing else: no std::bad_alloc, no
//     std::out_of_range, no message without a file);
//   - what it returns is whole (checkVolume() for volumes).
// A broken promise aborts, which libFuzzer reports as a crash with the input that did it, and
// which fails the replay test (replay_main.cpp) that runs the kept inputs in the normal suite.
#pragma once

#include "renderer/util/file_error.h"
#include "renderer/volume.h"

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <utility>

namespace leapscope::fuzz {

namespace fs = std::filesystem;

using Bytes = std::span<const uint8_t>;

// A folder of this process's own (under $TMPDIR, else /dev/shm or /tmp), emptied by
// clearScratch() before each input and removed at exit.
const fs::path& scratchDir();
void clearScratch();
// Writes `bytes` as scratchDir()/name (folders created) and returns its path.
fs::path writeScratch(const std::string& name, Bytes bytes);

// The first byte chooses a variant of the target (a file name, how the rest is split); the rest
// is the content. An empty input is variant 0 with no content.
struct Variant {
    unsigned choice = 0;
    Bytes rest;
};
Variant takeVariant(Bytes input, unsigned variants);

// The bytes before the first blank line ("\n\n") and those after it; all of `bytes` and nothing
// when there is no blank line.
std::pair<Bytes, Bytes> splitAtBlankLine(Bytes bytes);

[[noreturn]] void brokenPromise(const std::string& what);

// Checks what a loaded volume must be (renderer/volume.h): axes of 1 to kMaxAxisVoxels, its bytes
// exactly its voxels, a spacing in [kMinSpacingMm, kMaxSpacingMm], a finite origin, a rotation
// for a direction, and (f32) voxels within kMaxVoxelMagnitude, as its sanitizing promises.
void checkVolume(const Volume& volume);

// Runs `read`; returns true when it returned, false when it threw a FileError that names a file
// and starts its message with that name. Anything else breaks the promise. With
// LEAPSCOPE_FUZZ_VERBOSE set, refusals are printed (to see what a seed reaches).
template <class Read>
bool readsOrRefuses(Read&& read) {
    try {
        std::forward<Read>(read)();
        return true;
    } catch (const FileError& e) {
        const std::string name = e.file().string();
        if (name.empty() || std::string_view(e.what()).substr(0, name.size()) != name) {
            brokenPromise(std::string("a FileError that does not start with its file: ") +
                          e.what());
        }
        if (std::getenv("LEAPSCOPE_FUZZ_VERBOSE")) std::fprintf(stderr, "refused: %s\n", e.what());
        return false;
    } catch (const std::exception& e) {
        brokenPromise(std::string("an exception other than FileError: ") + e.what());
    } catch (...) {
        brokenPromise("an exception that is not a std::exception");
    }
}

}  // namespace leapscope::fuzz
