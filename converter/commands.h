// converter/commands.h — each vid2rig subcommand registers its own options and action on the CLI11 app,
// so main.cc stays a table of commands and a command's flags live next to the code that runs it.
#pragma once

#include <CLI/CLI.hpp>

namespace vid2rig {

// Each Add*Command adds a subcommand whose callback stores its exit code in *exit_code.
void AddConvertCommand(CLI::App& app, int* exit_code);
void AddValidateCommand(CLI::App& app, int* exit_code);
void AddSynthCommand(CLI::App& app, int* exit_code);
void AddEvalCommand(CLI::App& app, int* exit_code);

// "Output formats: ..." help text from the format tables, and the exit codes.
std::string FormatsHelp();

}  // namespace vid2rig
