// A seam for tests that must drive what the leap guarantee never reaches. Only the test binary
// has it: it is compiled from raycaster.cpp a second time with LEAPSCOPE_TEST_SEAMS defined
// (renderer/CMakeLists.txt, leapscope_renderer_test_seams), so the library and the executable
// carry nothing of it.
#pragma once

#include "renderer/leap_buffer.h"
#include "renderer/raycaster.h"

#include <functional>

namespace leapscope::testing {

// render(), but with `edit` applied to the filled leap buffer right before the cast. Raising
// leap pixels' counts makes leap rays start too late on purpose, so a test can see the
// backtracking check move them back (RenderStats::backtrackSteps). A late start past a thin
// object is not caught by backtracking, so an edit breaks exactness in general: tests use it on
// scenes where backtracking can repair it.
RenderStats renderWithEditedLeapBuffer(const Volume& volume, const TransferFunction& tf,
                                       const Camera& camera, int width, int height,
                                       const RenderSettings& settings, Image& image,
                                       const std::function<void(LeapBuffer&)>& edit);

}  // namespace leapscope::testing
