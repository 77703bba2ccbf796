// The headless commands of the leapscope executable: render, verify, make-colon, bench,
// centerline, tradeoff, make-path, info, series, slice, coverage, findings, movie
// (app/fly/fly_command.h adds `fly`).
//
// Every output is checked before the work (app/command_options.h), written to a temporary file
// beside its target, and renamed over the target only once all of the command's outputs are
// written (renderer/util/atomic_file.h): a failing command never damages an existing file.
#pragma once

#include "app/command_line.h"

namespace leapscope {

// Adds the headless commands, in the order above.
void addHeadlessCommands(CommandLine& commandLine);

}  // namespace leapscope
