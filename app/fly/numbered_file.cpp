#include "app/fly/numbered_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <system_error>

namespace leapscope {

namespace fs = std::filesystem;

std::string numberedName(const std::string& prefix, int n, const std::string& ext) {
    char digits[16];
    std::snprintf(digits, sizeof digits, "%03d", n);
    return prefix + "-" + digits + ext;
}

namespace {

// The number in "<prefix>-<digits><ext>", or -1 when the name has another form.
int numberOf(const std::string& name, const std::string& prefix, const std::string& ext) {
    const std::string head = prefix + "-";
    if (name.size() <= head.size() + ext.size()) return -1;
    if (name.compare(0, head.size(), head) != 0) return -1;
    if (name.compare(name.size() - ext.size(), ext.size(), ext) != 0) return -1;
    const std::string digits = name.substr(head.size(), name.size() - head.size() - ext.size());
    if (digits.empty() || digits.size() > 9) return -1;
    for (char c : digits) {
        if (c < '0' || c > '9') return -1;
    }
    return std::stoi(digits);
}

}  // namespace

fs::path reserveNumberedFile(const fs::path& dir, const std::string& prefix,
                             const std::string& ext) {
    int highest = 0;
    std::error_code ec;
    const fs::path where = dir.empty() ? fs::path(".") : dir;
    for (fs::directory_iterator it(where, ec), end; !ec && it != end; it.increment(ec)) {
        highest = std::max(highest, numberOf(it->path().filename().string(), prefix, ext));
    }
    if (ec) throw std::runtime_error(where.string() + ": cannot list the folder: " + ec.message());
    // O_EXCL makes the reservation race-free; a name taken meanwhile just moves us on.
    for (int n = highest + 1; n < highest + 10000 && n < 1000000000; ++n) {
        const fs::path p = where / numberedName(prefix, n, ext);
        const int fd = ::open(p.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
        if (fd >= 0) {
            ::close(fd);
            return p;
        }
        if (errno != EEXIST) {
            throw std::runtime_error(p.string() +
                                     ": cannot create the file: " + std::strerror(errno));
        }
    }
    throw std::runtime_error(where.string() + ": no free number for " + prefix + "-NNN" + ext);
}

}  // namespace leapscope
