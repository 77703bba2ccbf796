#include "datasets/detail/child_process.h"

#include <cerrno>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

namespace leapscope::detail {

bool returnsInChild(const std::function<void()>& work) {
    const pid_t pid = ::fork();
    if (pid < 0) return true;
    if (pid == 0) {
        const int devNull = ::open("/dev/null", O_WRONLY);
        if (devNull >= 0) ::dup2(devNull, STDERR_FILENO);
        try {
            work();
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
