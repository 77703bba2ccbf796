// The error every file reader and writer throws: what() names the file, then where in it (a key
// path such as "poses[3].t", when there is one), then the problem, e.g.
// "path.json: poses[3].t: times must increase".
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>

namespace leapscope {

class FileError : public std::runtime_error {
  public:
    FileError(const std::filesystem::path& file, const std::string& problem)
        : std::runtime_error(file.string() + ": " + problem), file_(file), problem_(problem) {}

    const std::filesystem::path& file() const { return file_; }
    // The message without the file name (the key path, when there is one, and the problem).
    const std::string& problem() const { return problem_; }

  private:
    std::filesystem::path file_;
    std::string problem_;
};

}  // namespace leapscope
