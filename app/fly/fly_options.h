// What `leapscope fly` needs, handed from the command line (commands.cpp, in leapscope_app_core,
// which has no window dependency) to the window code (leapscope_fly, linked only into the
// executable). main() installs the window's entry point in flyRunner; a program that links
// only the core (the tests) has none, and `fly` then says so.
#pragma once

#include <functional>
#include <iosfwd>
#include <optional>
#include <string>

#include "app/scene.h"

namespace leapscope {

struct FlyOptions {
    // Loads the scene (progress on the stream); called only once a display is known to work.
    std::function<Scene(std::ostream& err)> loadScene;
    bool builtInColon = true;        // no --scene / --volume: fly the synthetic colon
    std::string pathFile;            // --path: recorded path for F6
    int width = 1024, height = 768;  // window size (screen coordinates)
    int frames = 0;                  // > 0: batch mode, render this many frames and exit
    std::string screenshot;          // batch mode: write the window here at the end
    bool verify = false;             // start in verification mode
    bool adaptive = true;            // adaptive resolution while moving
};

using FlyRunner = int (*)(const FlyOptions& options, std::ostream& out, std::ostream& err);

// Null unless the executable links the window (main.cpp sets it).
extern FlyRunner flyRunner;

}  // namespace leapscope
