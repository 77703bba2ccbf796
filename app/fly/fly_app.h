// The fly-through window: GLFW + OpenGL 3.3 core + Dear ImGui, the CPU image drawn as a
// texture behind the overlay, rendering on the render worker's thread.
#pragma once

#include "app/fly/fly_options.h"

#include <iosfwd>

namespace leapscope {

// Runs the window until Esc / close, or for options.frames frames in batch mode. Exit codes:
// 0 ok, 1 verification found differing pixels in batch mode, 2 no display (message names the
// headless commands) or bad input. Throws for scene errors (the command line reports them).
int runFly(const FlyOptions& options, std::ostream& out, std::ostream& err);

}  // namespace leapscope
