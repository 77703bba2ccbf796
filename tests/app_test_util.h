// Running the executable's command line in-process, for the app tests.
#pragma once

#include "app/command_line.h"
#include "app/commands.h"
#include "app/fly/fly_command.h"

#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace leapscope::test {

struct Result {
    int code;
    std::string out, err;
};

// The executable's command line (app/cmd/leapscope.cpp), with `window` as the fly command's runner
// (none: built without the window).
inline Result run(std::vector<std::string> args, FlyRunner window = {}) {
    CommandLine commandLine;
    commandLine.add(std::make_unique<FlyCommand>(std::move(window)));
    addHeadlessCommands(commandLine);
    std::ostringstream out, err;
    const int code = commandLine.run(args, out, err);
    return {code, out.str(), err.str()};
}

}  // namespace leapscope::test
