// SIGKILL at random moments while a process saves one kind of output over and over
// (tests/save_loop_main.cpp, with leapscope's own writers): the file on disk is always the old
// version or the new one, whole, as renderer/util/atomic_file.h promises, for every kind of
// file a user keeps (paths, findings, centrelines, screenshots, the window's layout, movies,
// volumes attached and detached). For a detached volume (a header and its data file) "whole" is
// the pair: the header must load, as the old volume or the new one, voxels and geometry. Half
// the kills come at a random moment of the first three saves, half the moment a save's
// temporary file appears (for a detached volume, every other one of those the moment its data
// file is renamed and its header not yet); a temporary a kill leaves behind shows that it
// landed inside a save, and the test requires that some did. A last run, killed once the new
// version is on disk, shows that saves complete at all.
#include "datasets/volume_io.h"
#include "tests/test_util.h"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace leapscope {
namespace {

namespace fs = std::filesystem;

// Starts the save loop with its stdout on a pipe; returns its pid and the pipe's read end.
pid_t startLoop(const std::vector<std::string>& args, int& out) {
    int fds[2];
    if (::pipe(fds) != 0) return -1;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    pid_t pid = -1;
    if (posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ) != 0) pid = -1;
    posix_spawn_file_actions_destroy(&actions);
    ::close(fds[1]);
    out = fds[0];
    return pid;
}

// The first line the process prints (waiting at most 60 s: a sanitizer build starts slowly).
std::string firstLine(int fd) {
    std::string line;
    char c;
    pollfd p{fd, POLLIN, 0};
    while (::poll(&p, 1, 60000) == 1 && ::read(fd, &c, 1) == 1 && c != '\n') line += c;
    return line;
}

// Waits until `done` holds, checking as fast as it can, for at most 60 s; false on timeout.
template <class Done>
bool waitFor(Done&& done) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (!done()) {
        if (std::chrono::steady_clock::now() > end) return false;
    }
    return true;
}

// A header with its data file beside it (the save loop's nhdr and mhd kinds).
bool isDetached(const std::string& extension) {
    return extension == ".nhdr" || extension == ".mhd";
}

// A save's temporary file in `dir`: anything but `keep`, or with `detached`, a hidden file (every
// temporary is: temporaryBeside), as the target's data files are there too.
bool isTemporary(const fs::path& file, const fs::path& keep, bool detached) {
    return detached ? file.filename().string()[0] == '.' : file != keep;
}
bool holdsATemporary(const fs::path& dir, const fs::path& keep, bool detached) {
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
        if (isTemporary(e.path(), keep, detached)) return true;
    }
    return false;
}

// A detached save has renamed its data file and not yet its header: the header's temporary
// (staged after the data's) is the only one left.
bool betweenTheRenames(const fs::path& dir, const fs::path& header) {
    std::string headerTemporary = ".";  // appended, not "." + name: GCC 12's -Wrestrict misfires
    headerTemporary += header.filename().string();
    headerTemporary += ".tmp";
    int temporaries = 0;
    bool headers = false;
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
        const std::string name = e.path().filename().string();
        if (name[0] != '.') continue;
        ++temporaries;
        headers = headers || name.rfind(headerTemporary, 0) == 0;
    }
    return temporaries == 1 && headers;
}

bool sameVolume(const Volume& a, const Volume& b) {
    return a.type() == b.type() && a.dims() == b.dims() && a.spacing() == b.spacing() &&
           a.origin() == b.origin() &&
           std::memcmp(a.rawData(), b.rawData(), size_t(a.byteCount())) == 0;
}

// Which version `target` holds: "a", "b", or what else it is. An attached file is compared byte
// for byte; a detached header is loaded with the data file it names.
std::string versionAt(const fs::path& target, const fs::path& ref, const std::string& extension) {
    if (!isDetached(extension)) {
        const std::string now = test::readFile(target);
        if (now == test::readFile(ref / ("a" + extension))) return "a";
        if (now == test::readFile(ref / ("b" + extension))) return "b";
        return std::to_string(now.size()) + " bytes, neither version";
    }
    try {
        const Volume now = loadVolume(target);
        if (sameVolume(now, loadVolume(ref / ("a" + extension)))) return "a";
        if (sameVolume(now, loadVolume(ref / ("b" + extension)))) return "b";
        return "a volume that is neither version";
    } catch (const std::exception& e) {
        return e.what();
    }
}

class SaveKill : public ::testing::TestWithParam<const char*> {};

TEST_P(SaveKill, TheFileIsAlwaysTheOldOrTheNewOneWhole) {
    const std::string kind = GetParam();
    const fs::path dir = test::testDir(), ref = dir / "ref", work = dir / "work";
    fs::create_directories(ref);
    fs::create_directories(work);

    // The two versions, written by the same writers, and the time one save takes.
    int out = -1;
    pid_t pid = startLoop({LEAPSCOPE_SAVE_LOOP, kind, ref.string(), "prepare"}, out);
    ASSERT_GT(pid, 0);
    const std::string prepared = firstLine(out);
    ::close(out);
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << prepared;
    const size_t space = prepared.find(' ');
    ASSERT_NE(space, std::string::npos) << prepared;
    const std::string extension = prepared.substr(0, space);
    const double saveUs = std::max(200.0, std::stod(prepared.substr(space + 1)));
    const bool detached = isDetached(extension);
    ASSERT_EQ(versionAt(ref / ("a" + extension), ref, extension), "a");
    ASSERT_EQ(versionAt(ref / ("b" + extension), ref, extension), "b");

    // Version a at the target: copied, or for a detached volume saved (its data file's name is
    // the target's).
    const fs::path target = work / ("out" + extension);
    const auto restore = [&] {
        if (detached) {
            int ignored = -1;
            const pid_t once =
                startLoop({LEAPSCOPE_SAVE_LOOP, kind, target.string(), "once"}, ignored);
            int st = 0;
            ::waitpid(once, &st, 0);
            ::close(ignored);
            ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
        } else {
            fs::copy_file(ref / ("a" + extension), target, fs::copy_options::overwrite_existing);
        }
    };
    restore();
    ASSERT_EQ(versionAt(target, ref, extension), "a");
    test::Rng rng(std::hash<std::string>()(kind) & 0xffff);
    int insideASave = 0;
    constexpr int kKills = 10;
    for (int i = 0; i < kKills; ++i) {
        // The loop's first save replaces the version on disk by the other one.
        std::vector<std::string> loop = {LEAPSCOPE_SAVE_LOOP, kind, target.string(), "loop"};
        if (versionAt(target, ref, extension) == "b") loop.push_back("b");
        pid = startLoop(loop, out);
        ASSERT_GT(pid, 0);
        ASSERT_EQ(firstLine(out), "saving");
        if (i % 2 == 0) {  // anywhere in the first three saves
            std::this_thread::sleep_for(
                std::chrono::microseconds(int64_t(rng.uniform(0.0, 3.0) * saveUs)));
        } else if (detached && i % 4 == 3) {  // between the data file's rename and the header's
            ASSERT_TRUE(waitFor([&] { return betweenTheRenames(work, target); }));
        } else {  // as a save's temporary appears
            ASSERT_TRUE(waitFor([&] { return holdsATemporary(work, target, detached); }));
        }
        ::kill(pid, SIGKILL);
        ::waitpid(pid, &status, 0);
        ::close(out);
        ASSERT_TRUE(WIFSIGNALED(status)) << "the save loop ended by itself";
        const std::string now = versionAt(target, ref, extension);
        ASSERT_TRUE(now == "a" || now == "b") << kind << ", kill " << i << ": " << now;
        bool leftOver = false;
        for (const fs::directory_entry& e : fs::directory_iterator(work)) {
            if (isTemporary(e.path(), target, detached)) {
                leftOver = true;
                fs::remove_all(e.path());
            }
        }
        insideASave += leftOver;
        // A detached volume goes on from the pair the kill left (an old data file that no
        // header names among them): the next save must cope with it.
        if (!detached) restore();
    }
    EXPECT_GT(insideASave, 0) << "no kill landed inside a save; the test proved nothing";
    // Saves do complete: the new version appears.
    restore();
    pid = startLoop({LEAPSCOPE_SAVE_LOOP, kind, target.string(), "loop"}, out);
    ASSERT_GT(pid, 0);
    EXPECT_TRUE(waitFor([&] { return versionAt(target, ref, extension) == "b"; }));
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
    ::close(out);
    std::printf("%s: %d kills, %d of them inside a save\n", kind.c_str(), kKills, insideASave);
}

INSTANTIATE_TEST_SUITE_P(EveryKindOfOutput, SaveKill,
                         ::testing::Values("path", "findings", "centerline", "screenshot", "ini",
                                           "movie", "nrrd", "metaimage", "nifti", "nhdr", "mhd"));

}  // namespace
}  // namespace leapscope
