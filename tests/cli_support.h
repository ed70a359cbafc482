#pragma once
// Helpers of the CLI tests (tests/<part>/test_cli.cpp): a scratch directory for input and
// output files, running `sdtk ... --json`, the documented keys, and failures that must
// exit with a code and name the file, key or option.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <string>
#include <unistd.h>
#include <vector>

#include "support.h"

namespace sdtk::test {

/// A scratch directory per test process (`prefix` + pid under the temp directory), removed
/// at exit.
class Scratch {
 public:
  explicit Scratch(const std::string& prefix)
      : dir_(std::filesystem::temp_directory_path() / (prefix + std::to_string(getpid()))) {
    std::filesystem::create_directories(dir_);
  }
  ~Scratch() { std::filesystem::remove_all(dir_); }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  /// Writes `text` to the file `name` in the directory and returns its path.
  std::string file(const std::string& name, const std::string& text) const {
    const auto p = (dir_ / name).string();
    std::ofstream(p) << text;
    return p;
  }
  /// The path of `name` in the directory (not created).
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

 private:
  std::filesystem::path dir_;
};

/// Runs `sdtk <args>`, requires exit 0 and returns stdout parsed as exactly one JSON document.
inline nlohmann::json run_json(const std::string& args) {
  const auto r = run_cli(args);
  INFO("sdtk " << args << "\n" << r.out);
  REQUIRE(r.exit_code == 0);
  return nlohmann::json::parse(r.out);  // throws unless stdout is exactly one JSON document
}

inline void require_keys(const nlohmann::json& j, std::initializer_list<const char*> keys) {
  for (const char* k : keys) {
    INFO("key " << k);
    CHECK(j.contains(k));
  }
}

/// Runs a command that must fail with `code` and a message (stdout and stderr) naming each
/// of `words`.
inline void check_error(const std::string& args, int code, std::initializer_list<std::string> words) {
  const auto r = run_cli(args, true);
  INFO("sdtk " << args << "\n" << r.out);
  CHECK(r.exit_code == code);
  for (const auto& w : words) CHECK_THAT(r.out, Catch::Contains(w));
}

/// One refused command line of a table-driven CLI test: its name (the section), the
/// arguments, the exit code and words the message must contain.
struct Refusal {
  std::string name;
  std::string args;
  int code;
  std::vector<std::string> words;
};

/// Runs every row in its own section. With `out_option` ("--out", "-o") the row also gets
/// that option with a fresh path in `scratch`, which must not exist afterwards: nothing is
/// written on failure.
inline void check_refusals(const Scratch& scratch, const std::vector<Refusal>& rows,
                           const std::string& out_option = "") {
  for (const auto& row : rows) {
    DYNAMIC_SECTION(row.name) {
      const std::string out = scratch.path("out_" + std::to_string(std::hash<std::string>{}(row.name)) + ".yaml");
      const auto r = run_cli(row.args + (out_option.empty() ? "" : " " + out_option + " " + out), true);
      INFO("sdtk " << row.args << "\n" << r.out);
      CHECK(r.exit_code == row.code);
      for (const auto& w : row.words) CHECK_THAT(r.out, Catch::Contains(w));
      CHECK_FALSE(std::filesystem::exists(out));
    }
  }
}

}  // namespace sdtk::test
