// Progress of long work (generating a volume, a distance transform, a benchmark).
#pragma once

#include <functional>

namespace leapscope {

// Progress in [0, 1]. Calls are serialised (never two at once) with non-decreasing fractions and
// end with exactly 1.0 on success, but may come from any of the worker's threads. The callback
// may throw to cancel; the exception propagates out of the work.
using ProgressCallback = std::function<void(double fraction)>;

}  // namespace leapscope
