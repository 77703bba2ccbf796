// leapscope: the executable. Headless commands now; the fly-through window joins them later.
#include "app/commands.h"

#include <iostream>
#include <string>
#include <vector>

int main(int argc, char** argv) {
    std::vector<std::string> args(argv + 1, argv + argc);
    return leapscope::runCommandLine(args, std::cout, std::cerr);
}
