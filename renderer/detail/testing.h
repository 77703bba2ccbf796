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
// leap pixels' counts makes leap rays start too late on purpose, so a test can see that a start
// one sample past the proved one changes the image (the start at the count has no slack).
RenderStats renderWithEditedLeapBuffer(const Volume& volume, const TransferFunction& tf,
                                       const Camera& camera, int width, int height,
                                       const RenderSettings& settings, Image& image,
                                       const std::function<void(LeapBuffer&)>& edit);

}  // namespace leapscope::testing
