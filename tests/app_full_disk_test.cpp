// A full disk for real: every command's outputs saved into a small tmpfs that a filler file has
// filled. Each command must fail with exit 2 and a message naming the output and the full disk,
// leave the old file byte for byte as it was and no temporary file behind. Unlike the file-size
// limit of app_commands_test.cpp (EFBIG past a size, for every file alike), here write() fails
// with ENOSPC once the folder's file system has no page left, for the writers that go around
// StagedFile::write too (libavformat's), and a file that fits leaves less room for the next.
// Mounting needs root (CAP_SYS_ADMIN): elsewhere the tests are skipped, saying why.
#include "app/command_line.h"
#include "app/findings.h"
#include "tests/app_test_util.h"
#include "tests/test_util.h"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/mount.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace leapscope {
namespace {

namespace fs = std::filesystem;
using test::Result;
using test::run;

// A tmpfs of `bytes` mounted on `dir` (created) while it lives; unmounted (lazily, so that a file
// a failed test left open cannot keep it) when it goes, whatever the test's outcome.
class Tmpfs {
  public:
    Tmpfs(fs::path dir, size_t bytes) : dir_(std::move(dir)) {
        fs::create_directories(dir_);
        const std::string options = "size=" + std::to_string(bytes) + ",mode=0755";
        if (::mount("tmpfs", dir_.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, options.c_str()) != 0) {
            problem_ = "cannot mount a tmpfs on " + dir_.string() + ": " + std::strerror(errno);
        }
    }
    ~Tmpfs() {
        if (problem_.empty()) ::umount2(dir_.c_str(), MNT_DETACH);
    }
    Tmpfs(const Tmpfs&) = delete;
    Tmpfs& operator=(const Tmpfs&) = delete;

    // Empty once mounted.
    const std::string& problem() const { return problem_; }

  private:
    fs::path dir_;
    std::string problem_;
};

// The tmpfs's size: 256 pages, as small as the fill is quick, larger than any old file here.
constexpr size_t kDiskBytes = 1 << 20;

// Old files' content: known bytes, binary too, that no command writes.
std::string oldBytes(const std::string& name) {
    return "old " + name + std::string("\0\x01\xff\n", 4) + std::string(100, 'o');
}

// A small, fast scene: a ball from the sphere generator (as app_commands_test.cpp's).
constexpr const char* kBallScene = R"({
  "volume": {"generator": "sphere", "dims": [24, 24, 24], "radius": 7},
  "transfer_function": {"points": [[0, 0, 0, 0, 0], [0.3, 0, 0, 0, 0], [1, 1, 0.8, 0.6, 0.9]]},
  "camera": {"eye": [11.5, 11.5, -20], "look_at": [11.5, 11.5, 11.5], "fov_deg": 50},
  "image": {"width": 48, "height": 40},
  "render": {"step_mm": 0.5, "shading": true}
})";

// A small colon for the commands that need one (a centreline, polyps): 64 x 64 x 48 at 3 mm,
// as app_commands_test.cpp's make-colon, generated in a fraction of a second.
constexpr const char* kColonScene = R"({
  "volume": {"generator": "colon", "seed": 1, "dims": [64, 64, 48], "spacing": [3, 3, 3]},
  "transfer_function": {"preset": "colon"},
  "camera": {"eye": [96, 96, 70], "look_at": [97, 96, 70], "up": [0, 0, 1]},
  "image": {"width": 48, "height": 40},
  "render": {"step_mm": 1.5, "shading": false, "leap": "buffer"}
})";

class AppFullDisk : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = test::testDir();
        inputs_ = dir_ / "inputs";
        other_ = dir_ / "other";
        fs::create_directories(inputs_);
        fs::create_directories(other_);
        if (::geteuid() != 0) {
            GTEST_SKIP() << "mounting the small tmpfs that is filled up needs root (euid "
                         << ::geteuid() << ")";
        }
        tmpfs_ = std::make_unique<Tmpfs>(dir_ / "disk", kDiskBytes);
        if (!tmpfs_->problem().empty()) {
            GTEST_SKIP() << tmpfs_->problem() << " (a container without CAP_SYS_ADMIN?)";
        }
        disk_ = dir_ / "disk";
    }
    // The disk unmounted first, so that removing the folder cannot reach into a mount.
    void TearDown() override {
        tmpfs_.reset();
        std::error_code ec;
        fs::remove_all(dir_, ec);
    }

    fs::path input(const std::string& name, const std::string& text) {
        const fs::path p = inputs_ / name;
        std::ofstream(p) << text;
        return p;
    }
    std::string ballScene() { return input("ball.json", kBallScene).string(); }
    std::string colonScene() { return input("colon.json", kColonScene).string(); }

    // Old files of these names on the disk, each oldBytes(name).
    void writeOldFiles(const std::vector<std::string>& names) {
        for (const std::string& n : names) test::writeFile(disk_ / n, oldBytes(n));
    }

    // Fills the disk with the file kFiller, then frees `leave` bytes of it again (whole pages),
    // so that a command's first writes may succeed before the disk is full.
    void fill(off_t leave = 0) {
        const int fd = ::open((disk_ / kFiller).c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
        ASSERT_GE(fd, 0) << std::strerror(errno);
        const std::string chunk(64 * 1024, 'f');
        off_t size = 0;
        int err = 0;
        for (;;) {
            const ssize_t w = ::write(fd, chunk.data(), chunk.size());
            if (w < 0) {
                err = errno;
                break;
            }
            size += w;
        }
        const bool truncated = ::ftruncate(fd, size - leave) == 0;
        ::close(fd);
        ASSERT_EQ(err, ENOSPC) << std::strerror(err);
        ASSERT_TRUE(truncated) << std::strerror(errno);
        struct statvfs s {};
        ASSERT_EQ(::statvfs(disk_.c_str(), &s), 0);
        ASSERT_LE(uintmax_t(s.f_bavail) * s.f_frsize, uintmax_t(leave)) << "the disk is not full";
    }

    // Writes the old files, fills the disk and runs `args`: the command must fail naming `target`
    // and the full disk, and leave the disk as it found it, the old files and the filler.
    Result runOnFullDisk(const std::vector<std::string>& args, const std::vector<std::string>& old,
                         const fs::path& target, off_t leave = 0) {
        return runOnFullDisk(args, old, target.string() + ": ", leave);
    }
    // The same for a message that starts "leapscope: " + `named` (a frame of a sequence).
    Result runOnFullDisk(const std::vector<std::string>& args, const std::vector<std::string>& old,
                         const std::string& named, off_t leave) {
        writeOldFiles(old);
        fill(leave);
        if (HasFatalFailure()) return {};
        const Result r = run(args);
        expectFullDiskFailure(r, named);
        expectOnlyOldFiles(old);
        return r;
    }

    // Exit 2, and a line of stderr that starts "leapscope: " + `named` and says the disk is full.
    static void expectFullDiskFailure(const Result& r, const std::string& named) {
        EXPECT_EQ(r.code, kExitBadInput) << r.out << r.err;
        std::istringstream lines(r.err);
        bool said = false;
        for (std::string line; std::getline(lines, line);) {
            said = said || (line.rfind("leapscope: " + named, 0) == 0 &&
                            line.find("No space left on device") != std::string::npos);
        }
        EXPECT_TRUE(said) << "no line 'leapscope: " << named << "... No space left on device' in:\n"
                          << r.err;
    }

    // The disk holds the old files, byte for byte, and the filler: nothing else (the atomic saves'
    // temporary files are hidden, so the listing shows them too).
    void expectOnlyOldFiles(const std::vector<std::string>& old) {
        std::set<std::string> expected(old.begin(), old.end());
        expected.insert(kFiller);
        EXPECT_EQ(test::listing(disk_), expected) << "a file left behind or gone";
        for (const std::string& n : old) {
            EXPECT_EQ(test::readFile(disk_ / n), oldBytes(n)) << n << " changed";
        }
    }

    static constexpr const char* kFiller = "filler";
    fs::path dir_, inputs_, other_, disk_;
    std::unique_ptr<Tmpfs> tmpfs_;
};

// The tmpfs really is full and really gets unmounted: a write fails with ENOSPC, and once the
// mount is gone the folder is empty again (no test leaves a full disk behind in its folder).
TEST_F(AppFullDisk, TheTmpfsFillsUpAndGoesAway) {
    fill();
    const int fd = ::open((disk_ / "more").c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
    ASSERT_GE(fd, 0) << std::strerror(errno) << ": a new empty file needs no page";
    EXPECT_EQ(::write(fd, "x", 1), -1);
    EXPECT_EQ(errno, ENOSPC) << std::strerror(errno);
    ::close(fd);
    tmpfs_.reset();
    EXPECT_TRUE(test::listing(disk_).empty()) << "still mounted";
}

// render's three outputs, staged in the order image, depth, statistics: the image is the first to
// find the disk full, and none replaces its old file.
TEST_F(AppFullDisk, RenderKeepsTheOldImageDepthAndStatistics) {
    const fs::path png = disk_ / "r.png", exr = disk_ / "r.exr", json = disk_ / "r.json";
    runOnFullDisk({"render", "--scene", ballScene(), "--out", png.string(), "--depth", exr.string(),
                   "--stats", json.string()},
                  {"r.png", "r.exr", "r.json"}, png);
}

// Outputs that did not exist before do not exist afterwards either, nor does any part of them.
TEST_F(AppFullDisk, RenderToNewNamesLeavesNothing) {
    const fs::path png = disk_ / "r.png", json = disk_ / "r.json";
    runOnFullDisk(
        {"render", "--scene", ballScene(), "--out", png.string(), "--stats", json.string()}, {},
        png);
    EXPECT_FALSE(fs::exists(png));
    EXPECT_FALSE(fs::exists(json));
}

// The image goes to a folder with room, the statistics to the full disk: the image, written
// whole, must not replace its old file alone (a command's outputs are all or nothing).
TEST_F(AppFullDisk, RenderWhoseStatisticsFindTheDiskFullKeepsTheImageElsewhere) {
    const fs::path png = other_ / "r.png", json = disk_ / "r.json";
    test::writeFile(png, oldBytes("r.png"));
    runOnFullDisk(
        {"render", "--scene", ballScene(), "--out", png.string(), "--stats", json.string()},
        {"r.json"}, json);
    EXPECT_EQ(test::readFile(png), oldBytes("r.png")) << "the image was published alone";
    EXPECT_EQ(test::listing(other_), std::set<std::string>{"r.png"}) << "a temporary left";
}

// The smallest colon (4 voxels a side at 34 mm, the generator's least extent), as one NRRD and as
// a detached header with its data file, each with its truth. With no room, the first file staged
// (the NRRD, the data file) finds the disk full; with room for the volume's files (a page each:
// none of them is over 4 KB) but not for the truth, the volume, written whole, must still not
// replace its old files alone.
TEST_F(AppFullDisk, MakeColonKeepsTheOldVolumeDataFileAndTruth) {
    const auto makeColon = [](const fs::path& out, bool raw) {
        std::vector<std::string> args = {"make-colon", "--out", out.string(), "--dims",
                                         "4",          "4",     "4",          "--spacing",
                                         "34",         "34",    "34"};
        if (raw) args.push_back("--raw");
        return args;
    };
    const std::vector<std::string> old = {"c.nrrd", "c.truth.json", "d.nhdr", "d.raw",
                                          "d.truth.json"};
    const struct {
        fs::path out;
        bool raw;
        std::string target;
        off_t leave;
    } cases[] = {{disk_ / "c.nrrd", false, "c.nrrd", 0},
                 {disk_ / "d.nhdr", true, "d.raw", 0},
                 {disk_ / "c.nrrd", false, "c.truth.json", 4096},
                 {disk_ / "d.nhdr", true, "d.truth.json", 8192}};
    for (const auto& c : cases) {
        SCOPED_TRACE(c.target);
        runOnFullDisk(makeColon(c.out, c.raw), old, disk_ / c.target, c.leave);
        ASSERT_EQ(::unlink((disk_ / kFiller).c_str()), 0);
    }
}

TEST_F(AppFullDisk, MakeColonToNewNamesLeavesNothing) {
    runOnFullDisk({"make-colon", "--out", (disk_ / "c.nhdr").string(), "--dims", "4", "4", "4",
                   "--spacing", "34", "34", "34"},
                  {}, disk_ / "c.raw.gz");
    for (const char* name : {"c.nhdr", "c.raw.gz", "c.truth.json"}) {
        EXPECT_FALSE(fs::exists(disk_ / name)) << name;
    }
}

// libavformat writes the MP4 itself (its own buffered writes, a trailer, +faststart's second pass
// over the file), around StagedFile::write. The disk fills up at the header (no room at all), in
// the frames (a page) or later (32 KB of the movie's 45 KB): each time the old movie stays.
TEST_F(AppFullDisk, MovieKeepsTheOldMp4WhereverTheDiskFillsUp) {
    const fs::path mp4 = disk_ / "m.mp4";
    // 94 frames along the small colon's centreline at 2 fps: about 45 KB.
    const std::vector<std::string> args = {"movie", "--scene", colonScene(), "--fps",
                                           "2",     "--out",   mp4.string()};
    for (const off_t leave : {off_t(0), off_t(4096), off_t(32 * 1024)}) {
        SCOPED_TRACE("free bytes: " + std::to_string(leave));
        const Result r = runOnFullDisk(args, {"m.mp4"}, mp4, leave);
        EXPECT_EQ(r.out.find("wrote"), std::string::npos) << r.out;
        ASSERT_EQ(::unlink((disk_ / kFiller).c_str()), 0);
    }
    // And with room the same command writes it: the movie was larger than the room left above.
    const Result r = run(args);
    ASSERT_EQ(r.code, kExitOk) << r.err;
    EXPECT_GT(fs::file_size(mp4), uintmax_t(32 * 1024 + 4096));
}

// An image sequence's frames are never overwritten, so there is no old one: none is left, nor
// a temporary, whether the first frame finds the disk full or a later one (two pages free: the
// frames are staged, each in a page of its own at least, until all are written).
TEST_F(AppFullDisk, MovieAsImagesLeavesNoFrame) {
    const fs::path pattern = disk_ / "f%03d.png";
    // 47 frames along the small colon's centreline at 1 fps.
    const std::vector<std::string> args = {"movie",  "--scene", colonScene(), "--fps",         "1",
                                           "--size", "32x32",   "--out",      pattern.string()};
    runOnFullDisk(args, {}, disk_ / "f000.png");
    ASSERT_EQ(::unlink((disk_ / kFiller).c_str()), 0);
    const Result later = runOnFullDisk(args, {}, (disk_ / "f").string(), 8192);
    EXPECT_EQ(later.err.find("f000.png"), std::string::npos)
        << "the first frames fit: " << later.err;
}

// coverage's report and map: the report, staged first, finds the disk full.
TEST_F(AppFullDisk, CoverageKeepsTheOldReportAndMap) {
    const fs::path json = disk_ / "cov.json", map = disk_ / "unseen.png";
    runOnFullDisk({"coverage", "--scene", colonScene(), "--size", "32x32", "--rate", "2", "--json",
                   json.string(), "--map", map.string()},
                  {"cov.json", "unseen.png"}, json);
}

// findings --check's JSON, against the small colon's polyps (one finding, near none of them).
TEST_F(AppFullDisk, FindingsCheckKeepsTheOldJson) {
    const fs::path findings = inputs_ / "f.findings.json", json = disk_ / "check.json";
    Findings all;
    Finding f;
    f.number = 1;
    f.positionMm = {90.0, 90.0, 70.0};
    all.findings.push_back(f);
    writeFindings(all, findings);
    runOnFullDisk({"findings", "--check", findings.string(), "--scene", colonScene(), "--json",
                   json.string()},
                  {"check.json"}, json);
}

// slice's grey image and its values as floats (EXR).
TEST_F(AppFullDisk, SliceKeepsTheOldImageAndValues) {
    const fs::path png = disk_ / "s.png", exr = disk_ / "s.exr";
    runOnFullDisk({"slice", "--scene", ballScene(), "--plane", "axial", "--size", "32x32", "--out",
                   png.string(), "--raw", exr.string()},
                  {"s.png", "s.exr"}, png);
}

// The later outputs of a command, each the one to find the disk full: the earlier ones go to a
// folder with room (their old files there), so that they are written whole first, and must not
// replace their old files alone.
TEST_F(AppFullDisk, ALaterOutputOnAFullDiskKeepsTheEarlierOnesElsewhere) {
    struct Case {
        std::vector<std::string> args, elsewhere;
        std::string target;
    };
    const std::string o = other_.string() + "/", d = disk_.string() + "/";
    const std::vector<Case> cases = {
        // Staged in the order image, depth, statistics: the depth fails, the statistics wait.
        {{"render", "--scene", ballScene(), "--out", o + "r.png", "--depth", d + "r.exr", "--stats",
          o + "r.json"},
         {"r.png", "r.json"},
         "r.exr"},
        {{"slice", "--scene", ballScene(), "--plane", "axial", "--size", "32x32", "--out",
          o + "s.png", "--raw", d + "s.exr"},
         {"s.png"},
         "s.exr"},
        {{"coverage", "--scene", colonScene(), "--size", "32x32", "--rate", "2", "--json",
          o + "cov.json", "--map", d + "unseen.png"},
         {"cov.json"},
         "unseen.png"},
        {{"bench", "--scene", ballScene(), "--size", "16x16", "--frames", "1", "--repeat", "1",
          "--json", o + "b.json", "--plot", d + "b.png"},
         {"b.json"},
         "b.png"},
        {{"tradeoff", "--scene", ballScene(), "--frames", "1", "--sizes", "16", "--steps", "1,2",
          "--csv", o + "t.csv", "--plot", d + "t.png"},
         {"t.csv"},
         "t.png"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.args[0]);
        for (const std::string& n : c.elsewhere) test::writeFile(other_ / n, oldBytes(n));
        runOnFullDisk(c.args, {c.target}, disk_ / c.target);
        for (const std::string& n : c.elsewhere) {
            EXPECT_EQ(test::readFile(other_ / n), oldBytes(n)) << n << " was published alone";
        }
        EXPECT_EQ(test::listing(other_),
                  std::set<std::string>(c.elsewhere.begin(), c.elsewhere.end()))
            << "a temporary left";
        fs::remove_all(other_);
        fs::create_directories(other_);
        fs::remove(disk_ / c.target);
        fs::remove(disk_ / kFiller);
    }
}

// The other commands' outputs, each on its own full disk: info's report of a volume, centerline,
// bench's JSON and chart, tradeoff's CSV and chart.
TEST_F(AppFullDisk, ReportsCentrelinesBenchAndTradeoffKeepTheirOldFiles) {
    const fs::path volume = other_ / "v.nrrd";
    ASSERT_EQ(run({"make-colon", "--out", volume.string(), "--dims", "4", "4", "4", "--spacing",
                   "34", "34", "34"})
                  .code,
              kExitOk);
    struct Case {
        std::vector<std::string> args, old;
        std::string target;
    };
    const std::string d = disk_.string() + "/";
    const std::vector<Case> cases = {
        {{"info", volume.string(), "--json", "--out", d + "info.json"}, {"info.json"}, "info.json"},
        {{"centerline", "--scene", colonScene(), "--out", d + "cl.json"}, {"cl.json"}, "cl.json"},
        {{"bench", "--scene", ballScene(), "--size", "16x16", "--frames", "1", "--repeat", "1",
          "--json", d + "b.json", "--plot", d + "b.png"},
         {"b.json", "b.png"},
         "b.json"},
        {{"tradeoff", "--scene", ballScene(), "--frames", "1", "--sizes", "16", "--steps", "1,2",
          "--csv", d + "t.csv", "--plot", d + "t.png"},
         {"t.csv", "t.png"},
         "t.csv"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.args[0]);
        runOnFullDisk(c.args, c.old, disk_ / c.target);
        for (const std::string& n : c.old) fs::remove(disk_ / n);
        fs::remove(disk_ / kFiller);
    }
}

}  // namespace
}  // namespace leapscope
