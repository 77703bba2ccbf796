// The one atomic save: the target is the old file or the new one, whole; nothing is left behind.
#include "renderer/util/atomic_file.h"
#include "renderer/util/file_error.h"
#include "tests/test_util.h"

#include <gtest/gtest.h>

#include <set>

namespace leapscope {
namespace {

namespace fs = std::filesystem;
using test::listing;
using test::readFile;
using test::testDir;
using test::writeFile;

TEST(AtomicFile, WritesAndReplacesTheTarget) {
    const fs::path dir = testDir();
    writeFileAtomic(dir / "a.txt", "first");
    writeFileAtomic(dir / "a.txt", "second");
    EXPECT_EQ(readFile(dir / "a.txt"), "second");
    EXPECT_EQ(listing(dir), std::set<std::string>{"a.txt"});
}

TEST(AtomicFile, AnUnpublishedFileNeverReplacesTheTarget) {
    const fs::path dir = testDir();
    writeFile(dir / "t.txt", "old");
    {
        StagedFile f(dir / "t.txt");
        f.write("partial new content");
        f.finish();
        // Destroyed without publish(), as when an exception unwinds a save half way.
    }
    EXPECT_EQ(listing(dir), std::set<std::string>{"t.txt"});
    EXPECT_EQ(readFile(dir / "t.txt"), "old");
}

TEST(AtomicFile, FailuresNameTheTargetAndLeaveNothingBehind) {
    const fs::path dir = testDir();
    fs::create_directory(dir / "busy.txt");  // the final rename fails: a folder is in the way
    try {
        writeFileAtomic(dir / "busy.txt", "content");
        FAIL() << "no exception";
    } catch (const FileError& e) {
        EXPECT_EQ(e.file(), dir / "busy.txt");
        EXPECT_NE(std::string(e.what()).find((dir / "busy.txt").string() + ": "), std::string::npos)
            << e.what();
    }
    EXPECT_THROW(writeFileAtomic(dir / "missing" / "a.txt", "x"), FileError);
    EXPECT_EQ(listing(dir), std::set<std::string>{"busy.txt"});
}

TEST(AtomicFile, AFullDiskLeavesTheOldFile) {
    const fs::path dir = testDir();
    writeFile(dir / "t.txt", "old");
    {
        const test::FileSizeLimit limit(100);
        EXPECT_THROW(writeFileAtomic(dir / "t.txt", std::string(1000, 'x')), FileError);
    }
    EXPECT_EQ(readFile(dir / "t.txt"), "old");
    EXPECT_EQ(listing(dir), std::set<std::string>{"t.txt"});
}

// A command's outputs: when the second cannot be written (the disk is full), the first target
// must not have been replaced either.
TEST(AtomicFile, AnOutputSetPublishesAllOrNothing) {
    const fs::path dir = testDir();
    writeFile(dir / "first.json", "old first");
    writeFile(dir / "second.png", "old second");
    {
        const test::FileSizeLimit limit(100);
        OutputSet outputs;
        outputs.stage(dir / "first.json").write("new first");  // fits
        EXPECT_THROW(outputs.stage(dir / "second.png", ".png").write(std::string(1000, 'x')),
                     FileError);
        // The command's exception unwinds past the set before publish().
    }
    EXPECT_EQ(readFile(dir / "first.json"), "old first");
    EXPECT_EQ(readFile(dir / "second.png"), "old second");
    EXPECT_EQ(listing(dir), (std::set<std::string>{"first.json", "second.png"}));

    OutputSet outputs;
    outputs.stage(dir / "first.json").write("new first");
    outputs.stage(dir / "second.png", ".png").write("new second");
    outputs.publish();
    EXPECT_EQ(readFile(dir / "first.json"), "new first");
    EXPECT_EQ(readFile(dir / "second.png"), "new second");
    EXPECT_EQ(listing(dir), (std::set<std::string>{"first.json", "second.png"}));
}

TEST(AtomicFile, TemporaryNamesFitTheFileSystemAndKeepTheSuffix) {
    const fs::path dir = testDir();
    const std::string longName = std::string(251, 'n') + ".png";  // 255 bytes, the limit
    const fs::path tmp = temporaryBeside(dir / longName, ".png");
    EXPECT_EQ(tmp.parent_path(), dir);
    EXPECT_LE(tmp.filename().string().size(), 255u);
    EXPECT_EQ(tmp.extension(), ".png");
    EXPECT_EQ(tmp.filename().string()[0], '.');  // hidden
    EXPECT_NE(temporaryBeside(dir / "a"), temporaryBeside(dir / "a"));
    writeFileAtomic(dir / longName, "x");
    EXPECT_EQ(listing(dir), std::set<std::string>{longName});
}

TEST(AtomicFile, CheckWritableRefusesWhatASaveCouldNotDo) {
    const fs::path dir = testDir();
    fs::create_directory(dir / "folder");
    EXPECT_NO_THROW(checkWritable(dir / "new.txt"));
    EXPECT_THROW(checkWritable(dir / "missing" / "a.txt"), FileError);
    EXPECT_THROW(checkWritable(dir / "folder"), FileError);
    EXPECT_THROW(checkWritable(dir / std::string(256, 'n')), FileError);
    EXPECT_THROW(checkWritable("/proc/leapscope.json"), FileError);
    EXPECT_EQ(listing(dir), std::set<std::string>{"folder"});  // the probe is gone
}

}  // namespace
}  // namespace leapscope
