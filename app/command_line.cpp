#include "app/command_line.h"

#include <CLI/CLI.hpp>
#include <tbb/global_control.h>

#include <new>
#include <ostream>
#include <stdexcept>

namespace leapscope {

namespace {

// The command `leapscope` runs when none is named.
constexpr const char* kDefaultCommand = "fly";

bool isHelpFlag(const std::string& a) { return a == "-h" || a == "--help" || a == "--help-all"; }

}  // namespace

CommandLine::CommandLine()
    : root_(std::make_unique<CLI::App>(
          "leapscope: virtual endoscopy by CPU ray casting with exact light-weight space "
          "leaping (Lakare & Kaufman 2004).\nExit codes: 0 success, 1 verification "
          "failed, 2 bad usage or bad input.\nWith no command, 'leapscope' opens the "
          "fly-through window on the built-in synthetic colon (leapscope fly).",
          "leapscope")) {
    root_->require_subcommand(1);
    root_->set_help_all_flag("--help-all",
                             "Print this help and every command's options, then exit");
    root_->footer("Run 'leapscope COMMAND --help' for a command's options.\n");
}

CommandLine::~CommandLine() = default;

void CommandLine::add(std::unique_ptr<Command> command) {
    CLI::App* app = command->add(*root_);
    commands_.push_back({std::move(command), app});
}

int CommandLine::run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
    if (const int code = parse(args, out, err); code >= 0) return code;
    for (const Entry& e : commands_) {
        if (e.app->parsed()) return runParsed(*e.command, out, err);
    }
    return kExitBadInput;  // not reached: the root requires one command
}

// Returns an exit code when there is nothing left to run (help shown, or bad usage), else -1.
int CommandLine::parse(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
    std::vector<const char*> argv{"leapscope"};
    const bool optionFirst =
        !args.empty() && args[0].size() > 1 && args[0][0] == '-' && !isHelpFlag(args[0]);
    if (args.empty() || optionFirst) argv.push_back(kDefaultCommand);
    if (!args.empty() && !optionFirst && args[0][0] != '-') {
        // CLI11 would only say "A subcommand is required": name the word and the commands.
        std::string names;
        bool known = false;
        for (const Entry& e : commands_) {
            known = known || e.app->get_name() == args[0];
            names += (names.empty() ? "" : ", ") + e.app->get_name();
        }
        if (!known) {
            err << "leapscope: unknown command '" << args[0] << "' (the commands: " << names
                << ")\nRun 'leapscope --help' for what they do.\n";
            return kExitBadInput;
        }
    }
    for (const std::string& a : args) argv.push_back(a.c_str());
    try {
        root_->parse(static_cast<int>(argv.size()), argv.data());
    } catch (const CLI::CallForHelp&) {
        out << root_->help();  // the named command's help, when there is one
        return kExitOk;
    } catch (const CLI::CallForAllHelp&) {
        out << root_->help("", CLI::AppFormatMode::All);
        return kExitOk;
    } catch (const CLI::ParseError& e) {
        err << "leapscope: " << e.what() << "\n";
        if (root_->get_subcommands().empty()) err << "Run 'leapscope --help' for the commands.\n";
        return kExitBadInput;
    }
    return -1;
}

int CommandLine::runParsed(Command& command, std::ostream& out, std::ostream& err) {
    std::unique_ptr<tbb::global_control> threads;
    if (command.threads() > 0) {
        threads = std::make_unique<tbb::global_control>(
            tbb::global_control::max_allowed_parallelism, command.threads());
    }
    try {
        return command.run(out, err);
    } catch (const std::bad_alloc&) {
        err << "leapscope: out of memory: the volume or image asked for does not fit in this "
               "machine's memory\n";
        return kExitBadInput;
    } catch (const std::exception& e) {
        // FileError (scenes, volumes, images, every output), CLI::ValidationError (an option
        // checked after parsing), ...: each names the file or option and the problem.
        err << "leapscope: " << e.what() << "\n";
        return kExitBadInput;
    }
}

}  // namespace leapscope
