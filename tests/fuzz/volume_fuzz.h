// The volume-file targets' common part: writes the input as a header (attached or detached)
// and its data files, reads it, and checks the volume (fuzz_target.h).
#pragma once

#include "datasets/volume_io.h"
#include "tests/fuzz/fuzz_target.h"

#include <functional>
#include <initializer_list>
#include <string>

namespace leapscope::fuzz {

// Variant 0: the whole content as `attached`. Variant 1: the content before its first blank
// line as `detached`, and the rest as each of `dataFiles` (the names the seeds' headers use:
// one data file, or the numbered ones of a list or a pattern). Then `read` of the header.
inline void readVolumeInput(Bytes input, const char* attached, const char* detached,
                            std::initializer_list<const char*> dataFiles,
                            const std::function<LoadedVolume(const fs::path&)>& read) {
    clearScratch();
    const Variant v = takeVariant(input, 2);
    fs::path header;
    if (v.choice == 0) {
        header = writeScratch(attached, v.rest);
    } else {
        const auto [text, data] = splitAtBlankLine(v.rest);
        header = writeScratch(detached, text);
        for (const char* name : dataFiles) writeScratch(name, data);
    }
    readsOrRefuses([&] { checkVolume(read(header).volume); });
}

}  // namespace leapscope::fuzz
