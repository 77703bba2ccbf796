// Internal to leapscope_datasets: running a library call where it cannot take leapscope down.
//
// Debian's GDCM is built with its assertions on, and a damaged DICOM file (a truncated copy, a
// corrupt header) makes several of them fail: GDCM then aborts the whole process instead of
// reporting an unreadable file. A lying length in a file of a few hundred bytes also makes it
// allocate and fill hundreds of megabytes for seconds. returnsInChild() runs such a call in a
// forked child first, within limits, so the caller learns whether it is safe to make.
#pragma once

#include <cstdint>
#include <functional>

namespace leapscope::detail {

struct ChildLimits {
    // Memory the child may allocate beyond what it inherits (RLIMIT_DATA); 0: no limit.
    uint64_t memoryBytes = 0;
    // CPU time (RLIMIT_CPU, not waiting for the disk); 0: no limit.
    int cpuSeconds = 0;
};

// Runs `work` in a child process (fork) and tells whether it returned or threw within `limits`,
// rather than ending the child with a signal (an abort, a segmentation fault, the CPU limit) or
// running out of its memory (operator new failing, even where the library would catch it).
// Nothing `work` does reaches this process: the child's memory is its own, its stderr goes to
// /dev/null (GDCM's assertion messages), and it ends with _exit. `work` must not use threads.
// When the system refuses to fork (out of processes), returns true without running `work`: the
// caller then runs the call itself, unprotected, as it would without this check.
bool returnsInChild(const std::function<void()>& work, const ChildLimits& limits = {});

}  // namespace leapscope::detail
