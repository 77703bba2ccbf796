// leapscope: the executable. With no arguments it opens the fly-through window; the headless
// commands (render, verify, bench, ...) share everything below app/ with it.
//
// The one file that sees both app/ (the command line, the headless commands) and app/fly/ (the
// fly command and the window): it sits above them, as pbrt's cmd/ does, so that app/ itself
// never includes app/fly/.
#include "app/command_line.h"
#include "app/commands.h"
#include "app/fly/fly_command.h"

#include <iostream>
#include <memory>
#include <string>
#include <vector>
#ifdef LEAPSCOPE_HAVE_FLY
#include "app/fly/fly_app.h"
#endif

int main(int argc, char** argv) {
    using namespace leapscope;
#ifdef LEAPSCOPE_HAVE_FLY
    FlyRunner window = runFly;  // the window is linked only into the executable
#else
    FlyRunner window;  // built without it: `leapscope fly` says so
#endif
    CommandLine commandLine;
    commandLine.add(std::make_unique<FlyCommand>(window));
    addHeadlessCommands(commandLine);
    return commandLine.run(std::vector<std::string>(argv + 1, argv + argc), std::cout, std::cerr);
}
