// `leapscope fly`, the command that opens the window (and what `leapscope` alone runs). Its
// options are parsed here, without a window; the window itself is the runner it is given.
#pragma once

#include "app/command_line.h"
#include "app/fly/fly_options.h"

#include <filesystem>
#include <string>
#include <vector>

namespace leapscope {

struct FlyCommand : Command {
    // An empty runner: this leapscope was built without the window, and `fly` says so (exit 2).
    explicit FlyCommand(FlyRunner window) : runner(std::move(window)) {}

    FlyRunner runner;
    std::string scene, volume, series, path, size, shading, gradient, sampling, leap, screenshot,
        findings, movieOut, soakJson, soakPlot;
    int threadCount = 0, frames = 0;
    double step = 0.0;
    bool verify = false, noAdaptive = false, noSlices = false, movie = false, soak = false;
    std::vector<double> click, mark;

    CLI::App* add(CLI::App& root) override;
    int run(std::ostream& out, std::ostream& err) override;
    int threads() const override { return threadCount; }
    // --findings, else defaultFindingsFile() of the scene or volume.
    std::filesystem::path findingsFile() const;
};

// The scene `fly` flies: a scene file, a bare volume (with the colon preset), or the built-in
// colon, with the options that override it (`series`: the DICOM series of either's volume).
Scene loadFlyScene(const std::string& scene, const std::string& volume, const std::string& series,
                   double step, const std::string& shading, const std::string& gradient,
                   const std::string& sampling, const std::string& leap, std::ostream& err);

// The `fly --help` footer: every key of the window (keys.h) and the headless alternatives.
std::string flyKeysFooter();

}  // namespace leapscope
