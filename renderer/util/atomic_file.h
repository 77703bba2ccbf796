// The one way leapscope saves a file: write a temporary file beside the target, flush it to the
// disk (fsync), rename it over the target, flush the folder. A reader, or a crash at any moment,
// then sees the old file or the new one, whole, never a part; a failed save leaves the old file
// as it was and no temporary file behind.
//
//   writeFileAtomic(path, text);          one output
//
//   OutputSet outputs;                    several outputs of one command, all or nothing
//   outputs.stage("a.json").write(text);
//   writeImage(image, outputs.stage("b.png", ".png"));
//   outputs.publish();                    renames them only once every one is written
//
// Every failure throws FileError naming the target.
#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace leapscope {

// A fresh name for the temporary file of a save of `target`: in the same folder (so the rename
// cannot cross file systems), hidden, unique in this process and among processes, ending in
// `suffix` (an image writer picks its format from it). The target's name is kept as far as the
// file system's 255-byte name limit allows, so a target of any valid name can be saved.
std::filesystem::path temporaryBeside(const std::filesystem::path& target,
                                      const std::string& suffix = ".tmp");

// Throws FileError when a save of `target` is bound to fail, so that commands which work for a
// long time before they save fail first: its folder is missing or cannot be written (a probe
// file is created and removed), a folder stands at the target, or its name is longer than the
// file system's 255 bytes.
void checkWritable(const std::filesystem::path& target);

// One output being written under its temporary name. publish() makes it the target; destroyed
// unpublished, it removes the temporary file and leaves the target untouched.
class StagedFile {
  public:
    // Creates the temporary file (exclusively: never one someone else is writing).
    explicit StagedFile(std::filesystem::path target, const std::string& suffix = ".tmp");
    ~StagedFile();
    StagedFile(const StagedFile&) = delete;
    StagedFile& operator=(const StagedFile&) = delete;

    const std::filesystem::path& target() const { return target_; }
    // For writers that open the file by its name (OpenImageIO): they write here (truncating,
    // not replacing it), then call finish() or publish(), which flush whatever it then holds.
    const std::filesystem::path& temporary() const { return temp_; }

    void write(const void* data, size_t n);
    void write(std::string_view text) { write(text.data(), text.size()); }
    // Flushes the content to the disk and closes the file. Called by publish(); separate so
    // that several files can all be complete on disk before the first is renamed.
    void finish();
    // finish(), then renames the temporary over the target and flushes the folder.
    void publish();
    bool published() const { return published_; }

  private:
    std::filesystem::path target_, temp_;
    int fd_ = -1;
    bool published_ = false;
};

// Writes `content` to `file` atomically.
void writeFileAtomic(const std::filesystem::path& file, std::string_view content);

// The outputs of one command. Each is staged, written and finished; publish() then renames them
// in the order they were staged, so no output replaces its target before every one of them is
// complete: a full disk on the second output leaves the first target as it was. Destroyed
// unpublished (an exception on the way), it removes every temporary file. Should a rename fail
// after others succeeded (a folder appearing at a target meanwhile), the targets the set had
// created anew are removed again; those it replaced stay replaced.
class OutputSet {
  public:
    StagedFile& stage(const std::filesystem::path& target, const std::string& suffix = ".tmp");
    // A file the outputs make obsolete (a detached volume's old data file), removed after every
    // output is published. Should that fail, or a crash come first, it stays: nothing names it.
    void retire(const std::filesystem::path& file) { retired_.push_back(file); }
    void publish();

  private:
    std::vector<std::unique_ptr<StagedFile>> files_;
    std::vector<std::filesystem::path> retired_;
};

}  // namespace leapscope
