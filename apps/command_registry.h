#pragma once
// Each command group (apps/<group>_commands.cpp) adds its subcommands to the CLI11 app
// through one registration, so groups stay independent of each other and of main().
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sdtk/model/qball_x4.h"

namespace sdtk::cli {

using CommandGroup = std::function<void(CLI::App&)>;

/// Adds a group; returns a dummy so that it can initialize a static.
int register_commands(CommandGroup group);
/// All registered groups, in registration order.
const std::vector<CommandGroup>& command_groups();

/// --model FILE if given (a QBall-X4 parameter file), else Table 3.1.
qball::Parameters model_or_default(const std::string& model_path);

/// Prints a JSON object to stdout with 2-space indentation and a trailing newline.
void print_json(const nlohmann::json& j);

}  // namespace sdtk::cli

#define SDTK_CONCAT_INNER(a, b) a##b
#define SDTK_CONCAT(a, b) SDTK_CONCAT_INNER(a, b)
#define SDTK_REGISTER_COMMANDS(fn) \
  static const int SDTK_CONCAT(sdtk_registered_, __LINE__) = ::sdtk::cli::register_commands(fn)
