// `leapscope findings`: lists a findings file (app/findings.h) and, with --check, matches it
// against the ground truth of the synthetic colon: found and missed polyps, false marks.
#pragma once

#include "app/command_line.h"

#include <memory>

namespace leapscope {

std::unique_ptr<Command> makeFindingsCommand();

}  // namespace leapscope
