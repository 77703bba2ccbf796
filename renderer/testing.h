// Seams for tests that must drive code the leap guarantee never reaches. Not for applications.
#pragma once

#include <cstdint>

namespace leapscope::testing {

// Added to every leap ray's start (the count's "one sample before" included) before the
// backtracking check, so tests can make leap rays start too late on purpose and see the check
// move them back (RenderStats::backtrackSteps). 0 outside tests; set it only while no render
// runs. A late start past a thin object is not caught by backtracking, so this breaks exactness
// in general: tests use it on scenes where backtracking can repair it.
inline int32_t leapStartBias = 0;

}  // namespace leapscope::testing
