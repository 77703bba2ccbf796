#include "datasets/detail/child_process.h"

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <new>

namespace leapscope::detail {

namespace {

constexpr int kOutOfMemory = 3;

// The data segment's size now (VmData, which RLIMIT_DATA limits), 0 when it cannot be read.
uint64_t dataBytes() {
    FILE* f = std::fopen("/proc/self/status", "r");
    if (!f) return 0;
    char line[256];
    unsigned long long kb = 0;
    while (std::fgets(line, sizeof line, f)) {
        if (std::strncmp(line, "VmData:", 7) == 0 && std::sscanf(line + 7, "%llu", &kb) == 1) break;
    }
    std::fclose(f);
    return uint64_t(kb) * 1024;
}

void limit(int resource, uint64_t value) {
    const rlimit r{rlim_t(value), rlim_t(value)};
    ::setrlimit(resource, &r);
}

}  // namespace

bool returnsInChild(const std::function<void()>& work, const ChildLimits& limits) {
    const pid_t pid = ::fork();
    if (pid < 0) return true;
    if (pid == 0) {
        const int devNull = ::open("/dev/null", O_WRONLY);
        if (devNull >= 0) ::dup2(devNull, STDERR_FILENO);
        // Relative to what the child inherits: the parent may hold a volume, a sanitizer its
        // shadow memory.
        if (limits.memoryBytes > 0) {
            if (const uint64_t now = dataBytes()) limit(RLIMIT_DATA, now + limits.memoryBytes);
        }
        if (limits.cpuSeconds > 0) limit(RLIMIT_CPU, uint64_t(limits.cpuSeconds));
        // Running out ends the child at once: a library may catch std::bad_alloc (GDCM's reader
        // does, and reports the file as merely unreadable, then the caller would try it itself).
        std::set_new_handler([] { ::_exit(kOutOfMemory); });
        try {
            work();
        } catch (const std::bad_alloc&) {
            ::_exit(kOutOfMemory);
        } catch (...) {
            // A failure the library reported: it returned control, which is what is asked.
        }
        ::_exit(0);
    }
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0) {
        if (errno != EINTR) return true;  // the child is not ours to wait for: cannot tell
    }
    return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

}  // namespace leapscope::detail
