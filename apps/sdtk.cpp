// sdtk: discrete-time, sampled-data control toolkit. Exit codes: 0 success, 1 usage error,
// 2 bad input (file, key, dimension), 3 numerical failure (a solver precondition), 4 other.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <algorithm>
#include <iostream>
#include <set>
#include <string_view>

#include "command_registry.h"
#include "sdtk/model/error.h"
#include "sdtk/model/qball_model.h"

namespace sdtk::cli {

namespace {
std::vector<CommandGroup>& groups() {
  static std::vector<CommandGroup> all;
  return all;
}

// A partial model file is allowed, but the user is told which values are not from it (once
// per file and run).
void note_model_provenance(const std::string& path, const std::vector<std::string>& from_file) {
  static std::set<std::string> noted;
  if (!noted.insert(path).second) return;
  static const char* const kTable31[] = {"Kf", "Ky", "delta", "m", "l", "Ixx", "Iyy", "Izz", "g"};
  std::string defaults;
  for (const char* k : kTable31)
    if (std::find(from_file.begin(), from_file.end(), k) == from_file.end())
      defaults += (defaults.empty() ? "" : ", ") + std::string(k);
  if (defaults.empty()) return;
  std::string given;
  for (const auto& k : from_file) given += (given.empty() ? "" : ", ") + k;
  fmt::print(stderr, "sdtk: note: {} sets {}; {} from Table 3.1\n", path, given.empty() ? "no parameter" : given,
             defaults);
}
}  // namespace

int register_commands(CommandGroup group) {
  groups().push_back(std::move(group));
  return 0;
}

const std::vector<CommandGroup>& command_groups() { return groups(); }

qball::Parameters model_or_default(const std::string& model_path) {
  if (model_path.empty()) return qball::Parameters{};
  std::vector<std::string> from_file;
  const qball::Parameters p = load_qball_parameters(model_path, &from_file);
  note_model_provenance(model_path, from_file);
  return p;
}

void print_json(const nlohmann::json& j) { std::cout << j.dump(2) << "\n"; }

}  // namespace sdtk::cli

int main(int argc, char** argv) {
  CLI::App app{"sdtk: design, discretize, identify and run sampled-data controllers (QBall-X4 by default)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "sdtk 0.1.0");
  for (const auto& group : sdtk::cli::command_groups()) group(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // CLI11 prints the message (or the help); its own codes (105, 106, ...) all mean usage here.
    if (app.exit(e) == 0) return 0;
    if (std::string_view(SDTK_MISSING_PARTS) != "" && app.get_subcommands().empty())
      fmt::print(stderr,
                 "sdtk: this build leaves out the part(s) {} and their commands; configure with "
                 "-DSDTK_BUILD_<PART>=ON (scripts/test builds everything)\n",
                 SDTK_MISSING_PARTS);
    return 1;
  } catch (const sdtk::InputError& e) {
    fmt::print(stderr, "sdtk: error: {}\n", e.what());
    return 2;
  } catch (const sdtk::NumericalError& e) {
    fmt::print(stderr, "sdtk: numerical error: {}\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    fmt::print(stderr, "sdtk: error: {}\n", e.what());
    return 4;
  }
  return 0;
}
