// The headless commands of the leapscope executable (render, verify, make-colon, ...).
//
// Exit codes: 0 success, 1 verification failed, 2 bad usage or bad input. Every error message
// names the file or option and the problem. Outputs are written atomically, and only once all
// inputs have been read and checked, so a failing command never damages an existing file.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace leapscope {

constexpr int kExitOk = 0;
constexpr int kExitVerifyFailed = 1;
constexpr int kExitBadInput = 2;

// Runs the command line (without the program name). Output goes to `out`, messages to `err`.
int runCommandLine(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

// "Linux x86_64, <cpu model>, N hardware threads" for benchmark reports.
std::string machineDescription();

}  // namespace leapscope
