// What `leapscope fly` hands the window: the command (fly_command.cpp, in leapscope_fly_core,
// which has no window dependency) parses the options into FlyOptions and calls its FlyRunner;
// the executable's runner is runFly (fly_app.h, in leapscope_fly, linked only into it).
#pragma once

#include "app/scene.h"

#include <functional>
#include <iosfwd>
#include <string>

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
    bool slices = true;              // the slice views beside the 3-D view (Tab toggles)
    // Batch mode: a left click at this window position halfway through the frames, taken as a
    // mouse click is (3-D view: the slices go to the surface point; a slice: the camera moves).
    bool click = false;
    double clickX = 0.0, clickY = 0.0;
    // Where the findings are kept (read at the start, written on every change).
    std::string findingsFile;
    // Batch mode: F pressed halfway through, then a click at each point on the frames after it
    // (the finding, then the two ends of its diameter).
    std::vector<std::pair<double, double>> mark;
    // Batch mode: record every frame to a movie (app/fly/movie_recorder.h), at movieOut or, when
    // it is empty, at the next leapscope-movie-NNN.mp4 in the current folder.
    bool movie = false;
    std::string movieOut;
    // Batch mode: a soak (app/soak.h). The autopilot flies the centreline there and back every
    // 1,000 frames, every 100th frame is verified, coverage is marked; the report is printed at
    // the end and written as JSON and a chart where asked.
    bool soak = false;
    std::string soakJson, soakPlot;
};

// Runs the window with the options; returns the exit code (command_line.h).
using FlyRunner =
    std::function<int(const FlyOptions& options, std::ostream& out, std::ostream& err)>;

}  // namespace leapscope
