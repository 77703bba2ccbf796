#include "app/fly/fly_options.h"

namespace leapscope {

FlyRunner flyRunner = nullptr;

}  // namespace leapscope
