// The leapscope command line: a root with one subcommand per Command, and what every command
// shares (help, the default command, exit codes, error messages, --threads). The executable
// (app/cmd/leapscope.cpp) assembles it:
//
//   CommandLine commandLine;
//   commandLine.add(std::make_unique<FlyCommand>(runFly));  // app/fly/fly_command.h
//   addHeadlessCommands(commandLine);                        // app/commands.h
//   return commandLine.run(args, std::cout, std::cerr);
//
// Exit codes: 0 success, 1 verification failed, 2 bad usage or bad input. Every error message
// names the file or option and the problem.
#pragma once

#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace leapscope {

constexpr int kExitOk = 0;
constexpr int kExitVerifyFailed = 1;
constexpr int kExitBadInput = 2;

// One command: its options are members, add() registers them on its own subcommand of the root,
// run() does the work once they are parsed. run() reports bad input by throwing (FileError,
// CLI::ValidationError naming the option, ...): CommandLine turns that into exit code 2.
class Command {
  public:
    virtual ~Command() = default;
    // Adds the subcommand with the command's options to `root` and returns it.
    virtual CLI::App* add(CLI::App& root) = 0;
    virtual int run(std::ostream& out, std::ostream& err) = 0;
    // The command's --threads (0: all hardware threads, or the command has no such option).
    virtual int threads() const { return 0; }
};

class CommandLine {
  public:
    CommandLine();
    ~CommandLine();
    CommandLine(const CommandLine&) = delete;
    CommandLine& operator=(const CommandLine&) = delete;

    // Commands are listed in --help, and in the unknown-command message, in the order added.
    void add(std::unique_ptr<Command> command);

    // Parses `args` (without the program name) and runs the command they name. No command, or
    // an option first, means `fly`: `leapscope` and `leapscope --size 800x600` open the window.
    // Output goes to `out`, messages to `err`; returns the exit code.
    int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

  private:
    struct Entry {
        std::unique_ptr<Command> command;
        CLI::App* app;
    };
    int parse(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
    int runParsed(Command& command, std::ostream& out, std::ostream& err);

    std::unique_ptr<CLI::App> root_;
    std::vector<Entry> commands_;
};

}  // namespace leapscope
