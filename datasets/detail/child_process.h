// Internal to leapscope_datasets: running a library call where it cannot take leapscope down.
//
// Debian's GDCM is built with its assertions on, and a damaged DICOM file (a truncated copy, a
// corrupt header) makes several of them fail: GDCM then aborts the whole process instead of
// reporting an unreadable file. returnsInChild() runs such a call in a forked child first, so
// the caller learns whether it returns without risking its own process.
#pragma once

#include <functional>

namespace leapscope::detail {

// Runs `work` in a child process (fork) and tells whether it returned or threw, rather than
// ending the child with a signal (an abort, a segmentation fault). Nothing `work` does reaches
// this process: the child's memory is its own, its stderr goes to /dev/null (GDCM's assertion
// messages), and it ends with _exit. `work` must not use threads. When the system refuses to
// fork (out of processes), returns true without running `work`: the caller then runs the call
// itself, unprotected, as it would without this check.
bool returnsInChild(const std::function<void()>& work);

}  // namespace leapscope::detail
