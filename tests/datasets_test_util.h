// What the loader tests share: a rejected load with the message it must give, and the notes of
// a loaded volume.
#pragma once

#include "datasets/volume_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <initializer_list>
#include <string>

namespace leapscope::test {

// Reading `file` throws VolumeFileError for `file`, whose message starts with the file's name
// and contains every one of `problems`.
inline void expectRejected(const std::filesystem::path& file,
                           std::initializer_list<std::string> problems) {
    try {
        readVolume(file);
        ADD_FAILURE() << file << " loaded, expected: " << *problems.begin();
    } catch (const VolumeFileError& e) {
        const std::string what = e.what();
        EXPECT_EQ(what.rfind(file.string() + ": ", 0), 0u) << what;
        EXPECT_EQ(e.file(), file);
        for (const std::string& problem : problems) {
            EXPECT_NE(what.find(problem), std::string::npos)
                << "message: " << what << "\nexpected: " << problem;
        }
    }
}

inline void expectRejected(const std::filesystem::path& file, const std::string& problem) {
    expectRejected(file, {problem});
}

inline bool hasNote(const LoadedVolume& loaded, const std::string& text) {
    for (const std::string& note : loaded.notes) {
        if (note.find(text) != std::string::npos) return true;
    }
    return false;
}

// The notes, one per line, for failure messages.
inline std::string notesOf(const LoadedVolume& loaded) {
    std::string all;
    for (const std::string& note : loaded.notes) all += "\n  " + note;
    return all.empty() ? " (none)" : all;
}

}  // namespace leapscope::test
