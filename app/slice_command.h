// `leapscope slice`: one 2-D slice of a volume in patient orientation (renderer/reslice.h),
// written as a windowed grey image and, with --raw, as float HU.
#pragma once

#include "app/command_line.h"

#include <memory>

namespace leapscope {

std::unique_ptr<Command> makeSliceCommand();

}  // namespace leapscope
