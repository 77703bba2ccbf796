#include "renderer/util/atomic_file.h"

#include "renderer/util/file_error.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace leapscope {

namespace fs = std::filesystem;

namespace {

constexpr size_t kMaxNameBytes = 255;  // NAME_MAX on Linux file systems

std::string errnoText(int e) { return std::strerror(e); }

fs::path folderOf(const fs::path& target) {
    return target.parent_path().empty() ? fs::path(".") : target.parent_path();
}

// fsync of a folder; returns errno, 0 on success.
int syncFolder(const fs::path& p) {
    const int fd = ::open(p.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) return errno;
    const int rc = ::fsync(fd) == 0 ? 0 : errno;
    ::close(fd);
    // Some file systems cannot sync a folder (EINVAL); the rename is then as durable as they get.
    return rc == EINVAL ? 0 : rc;
}

}  // namespace

fs::path temporaryBeside(const fs::path& target, const std::string& suffix) {
    static std::atomic<uint64_t> counter{0};
    const std::string tag =
        ".tmp" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + suffix;
    std::string name = target.filename().string();
    const size_t room = kMaxNameBytes - 1 - tag.size();  // "." + name + tag
    if (name.size() > room) name.resize(room);
    return target.parent_path() / ("." + name + tag);
}

void checkWritable(const fs::path& target) {
    const fs::path dir = folderOf(target);
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) {
        throw FileError(target, "cannot write here: folder '" + dir.string() + "' does not exist");
    }
    if (fs::is_directory(target, ec)) throw FileError(target, "cannot write here: it is a folder");
    if (target.filename().string().size() > kMaxNameBytes) {
        throw FileError(target, "cannot write here: the name is longer than 255 bytes");
    }
    // The save's temporary file goes into the folder: try one (permissions, a read-only mount).
    const fs::path probe = temporaryBeside(target);
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) {
        throw FileError(target,
                        "cannot write in folder '" + dir.string() + "': " + errnoText(errno));
    }
    ::close(fd);
    fs::remove(probe, ec);
}

StagedFile::StagedFile(fs::path target, const std::string& suffix)
    : target_(std::move(target)), temp_(temporaryBeside(target_, suffix)) {
    // 0666 less the umask, the mode any newly created file gets.
    fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd_ < 0) {
        throw FileError(target_, "cannot create a temporary file beside it: " + errnoText(errno));
    }
}

StagedFile::~StagedFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!published_) {
        std::error_code ec;
        fs::remove(temp_, ec);
    }
}

void StagedFile::write(const void* data, size_t n) {
    if (fd_ < 0) throw FileError(target_, "cannot write: the file is already finished");
    const auto* p = static_cast<const char*>(data);
    while (n > 0) {
        const ssize_t w = ::write(fd_, p, n);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) throw FileError(target_, "cannot write: " + errnoText(w < 0 ? errno : EIO));
        p += w;
        n -= size_t(w);
    }
}

void StagedFile::finish() {
    if (fd_ < 0) return;
    // fsync before the rename: otherwise a crash can publish the new name with no data behind it.
    int err = ::fsync(fd_) == 0 ? 0 : errno;
    if (::close(fd_) != 0 && err == 0) err = errno;
    fd_ = -1;
    // fsync flushes the file whoever wrote it, a writer that opened it by name included.
    if (err != 0) throw FileError(target_, "cannot write: " + errnoText(err));
}

void StagedFile::publish() {
    if (published_) return;
    finish();
    if (std::rename(temp_.c_str(), target_.c_str()) != 0) {
        throw FileError(target_, "cannot replace it: " + errnoText(errno));
    }
    published_ = true;
    // The rename itself lives in the folder: flush it so the new name survives a crash.
    if (const int err = syncFolder(folderOf(target_))) {
        throw FileError(target_, "saved, but its folder cannot be flushed: " + errnoText(err));
    }
}

void writeFileAtomic(const fs::path& file, std::string_view content) {
    StagedFile f(file);
    f.write(content);
    f.publish();
}

StagedFile& OutputSet::stage(const fs::path& target, const std::string& suffix) {
    files_.push_back(std::make_unique<StagedFile>(target, suffix));
    return *files_.back();
}

void OutputSet::publish() {
    for (auto& f : files_) f->finish();  // every one complete on disk before the first rename
    // A rename that is bound to fail fails now, before any target is replaced.
    std::error_code ec;
    for (auto& f : files_) {
        if (fs::is_directory(f->target(), ec)) {
            throw FileError(f->target(), "cannot replace it: it is a folder");
        }
    }
    // Should a rename (or the flush of the folder after it) still fail, the files this set
    // created anew are removed again, so that no part of the set (a volume's data file without
    // its header) is left on its own.
    std::vector<fs::path> created;
    try {
        for (auto& f : files_) {
            const bool existed = fs::exists(fs::symlink_status(f->target(), ec));
            try {
                f->publish();
            } catch (...) {
                if (f->published() && !existed) created.push_back(f->target());
                throw;
            }
            if (!existed) created.push_back(f->target());
        }
    } catch (...) {
        for (const fs::path& p : created) fs::remove(p, ec);
        throw;
    }
    for (const fs::path& p : retired_) fs::remove(p, ec);
}

}  // namespace leapscope
