// leapscope: the executable. With no arguments it opens the fly-through window; the headless
// commands (render, verify, bench, ...) share everything below app/ with it.
#include "app/commands.h"
#include "app/fly/fly_options.h"
#ifdef LEAPSCOPE_HAVE_FLY
#include "app/fly/fly_app.h"
#endif

#include <iostream>
#include <string>
#include <vector>

int main(int argc, char** argv) {
#ifdef LEAPSCOPE_HAVE_FLY
    leapscope::flyRunner = leapscope::runFly;  // the window is linked only into the executable
#endif
    std::vector<std::string> args(argv + 1, argv + argc);
    return leapscope::runCommandLine(args, std::cout, std::cerr);
}
