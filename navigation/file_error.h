// The error thrown by navigation's file readers and writers (centrelines, recorded paths).
#pragma once

#include <stdexcept>

namespace leapscope {

// what() names the file, then where in it, then the problem, e.g.
// "path.json: poses[3].t: times must increase".
class NavigationFileError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

}  // namespace leapscope
