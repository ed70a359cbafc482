// The runtime commands refuse what they cannot honour before any DDS entity or folder exists
// (issue 11 item 3, issue 13 item 3): options that do not apply (exit 1, saying why), values out
// of range, missing files (exit 2 with the path, not CLI11's exit 1), and no temporary folder
// is left behind by a command that fails.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>

#include "cli_support.h"

namespace fs = std::filesystem;
using Catch::Contains;
using sdtk::test::run_cli;

namespace {

const sdtk::test::Scratch& scratch() {
  static const sdtk::test::Scratch s("sdtk_runtime_inputs_");
  return s;
}

/// Runs `args` with TMPDIR set to a fresh folder and returns the result and what that folder
/// holds afterwards.
struct TmpRun {
  sdtk::test::CliResult result;
  std::vector<std::string> left;
};
TmpRun run_with_tmpdir(const std::string& args, const std::string& name) {
  const fs::path tmp = scratch().path("tmp_" + name);
  fs::create_directories(tmp);
  const char* saved = std::getenv("TMPDIR");
  const std::string old = saved ? saved : "";
  setenv("TMPDIR", tmp.c_str(), 1);
  TmpRun r{run_cli(args, true), {}};
  if (saved) setenv("TMPDIR", old.c_str(), 1);
  else unsetenv("TMPDIR");
  for (const auto& e : fs::directory_iterator(tmp)) r.left.push_back(e.path().filename().string());
  return r;
}

}  // namespace

TEST_CASE("run controller, plant and demo refuse options that do not apply") {
  const auto k = scratch().file("k.yaml", "Dk: [[1]]\nTs: 0.002\n");
  const auto other = scratch().file("other.yaml", "Dk: [[1]]\nTs: 0.002\n");
  struct Row {
    const char* name;
    std::string args;
    std::vector<std::string> words;
  };
  for (const auto& row : std::vector<Row>{
           {"--receive-priority with --wake clock",
            "run controller --controller " + k + " --wake clock --receive-priority 10",
            {"--receive-priority", "--wake arrival"}},
           {"--receive-priority with --lockstep",
            "run controller --controller " + k + " --lockstep --receive-priority 10",
            {"--receive-priority"}},
           {"--wake with --lockstep",
            "run controller --controller " + k + " --lockstep --wake clock",
            {"--wake", "--lockstep"}},
           {"--max-age with --lockstep",
            "run controller --controller " + k + " --lockstep --max-age 0.01",
            {"--max-age", "--lockstep"}},
           {"--waypoint-hold without --waypoints",
            "run controller --controller " + k + " --waypoint-hold 3",
            {"--waypoint-hold", "--waypoints"}},
           {"--waypoint-ramp without --waypoints",
            "run controller --controller " + k + " --waypoint-ramp 1",
            {"--waypoint-ramp"}},
           {"--max-age -1", "run controller --controller " + k + " --max-age -1", {"--max-age"}},
           {"--rate nan", "run controller --controller " + k + " --rate nan", {"--rate"}},
           {"--hold-periods negative", "run controller --controller " + k + " --hold-periods -1", {"--hold-periods"}},
           {"plant --drop-probability 2", "run plant --drop-probability 2", {"--drop-probability"}},
           {"plant --noise negative", "run plant --noise -0.1", {"--noise"}},
           {"plant --duration 0", "run plant --duration 0", {"--duration"}},
           {"plant --wait nan", "run plant --wait nan", {"--wait"}},
           {"demo --design with --controller",
            "run demo --structure single --controller " + other + " --design lqr",
            {"--design", "--controller"}},
           {"demo --save-controller with --controller",
            "run demo --structure single --controller " + other + " --save-controller " + scratch().path("s.yaml"),
            {"--save-controller"}},
           {"demo --design bogus", "run demo --structure single --design bogus", {"--design"}},
       }) {
    DYNAMIC_SECTION(row.name) {
      const TmpRun r = run_with_tmpdir(row.args, "rules");
      INFO(r.result.out);
      CHECK(r.result.exit_code == 1);
      for (const auto& w : row.words) CHECK_THAT(r.result.out, Contains(w));
      CHECK(r.left.empty());
    }
  }
}

TEST_CASE("run commands name a missing or directory file with exit 2") {
  const auto dir = scratch().path("folder");
  fs::create_directories(dir);
  const auto missing = scratch().path("missing.yaml");
  for (const auto& [args, words] : std::vector<std::pair<std::string, std::string>>{
           {"run controller --controller " + missing, missing + ": no such file"},
           {"run controller --controller " + dir, dir + ": is a directory"},
           {"run plant --duration 1 --model " + missing, missing + ": no such file"},
           {"run plant --duration 1 --dds-config " + dir, dir + ": is a directory"},
           {"run demo --structure single --controller " + missing, missing + ": no such file"},
           {"run demo --structure single --model " + dir, dir + ": is a directory"},
       }) {
    const TmpRun r = run_with_tmpdir(args, "files");
    INFO(r.result.out);
    CHECK(r.result.exit_code == 2);
    CHECK_THAT(r.result.out, Contains(words));
    CHECK(r.left.empty());
  }
}

TEST_CASE("run demo and bench runtime leave no folder behind when they fail") {
  // Refused before any folder exists.
  TmpRun r = run_with_tmpdir("bench runtime --duration 0", "bench0");
  CHECK(r.result.exit_code == 1);
  CHECK(r.left.empty());
  r = run_with_tmpdir("bench runtime --rounds 0", "bench_rounds");
  CHECK(r.result.exit_code == 1);
  CHECK(r.left.empty());
  r = run_with_tmpdir("bench runtime --rates 100,nan", "bench_nan");
  CHECK(r.result.exit_code == 1);
  CHECK(r.left.empty());
  // A failure after the temporary folder was made (the composed controller cannot be saved):
  // the folder goes again.
  r = run_with_tmpdir("run demo --structure single --save-controller " + scratch().path("no/such/folder/c.yaml"),
                      "demo_save");
  INFO(r.result.out);
  CHECK(r.result.exit_code == 2);
  CHECK_THAT(r.result.out, Contains("no/such/folder/c.yaml: cannot write file"));
  CHECK(r.left.empty());
  // With --out: the folders it created are removed, a folder that existed is kept.
  const auto made = scratch().path("made");
  r = run_with_tmpdir(
      "run demo --structure single --out " + made + "/demo --save-controller " + scratch().path("no/c.yaml"),
      "demo_out");
  CHECK(r.result.exit_code == 2);
  CHECK_FALSE(fs::exists(made));
  const auto existing = scratch().path("existing");
  fs::create_directories(existing);
  r = run_with_tmpdir(
      "run demo --structure single --out " + existing + " --save-controller " + scratch().path("no/c.yaml"),
      "demo_existing");
  CHECK(r.result.exit_code == 2);
  CHECK(fs::exists(existing));
}

TEST_CASE("run demo and bench runtime keep --out-dir as a deprecated spelling of --out") {
  const auto r =
      run_cli("run demo --structure single --out-dir " + scratch().path("x") + " --out " + scratch().path("y"), true);
  CHECK(r.exit_code == 1);  // both spellings at once
  const auto help = run_cli("run demo --structure single --help");
  CHECK_THAT(help.out, Contains("--out"));
  CHECK_THAT(help.out, !Contains("--out-dir"));  // hidden: only the current name is advertised
}

// The run commands' own list parsers (apps/run_commands.cpp), found in the review of every
// user-input parser (docs/testing.md): NaN reached the plant's initial state, an empty field
// of a fault window read element 0 of an empty vector, and a huge sequence number went to
// std::lround. Each is bad input (exit 2) naming the option, before any node starts.
TEST_CASE("run plant refuses non-finite list values and empty window fields") {
  for (const auto& [args, option] : std::vector<std::pair<std::string, std::string>>{
           {"run plant --initial nan,0,0", "--initial"},
           {"run plant --initial 0,inf,0", "--initial"},
           {"run plant --initial 0,,0", "--initial"},
           {"run plant --outage :0.5", "--outage"},
           {"run plant --delay 1::0.02", "--delay"},
           {"run plant --nan-at 1e300", "--nan-at"},
           {"run plant --inf-at 2.5", "--inf-at"},
       }) {
    DYNAMIC_SECTION(args) {
      const auto r = run_cli(args + " --wait 0.1", true);
      INFO(r.out);
      CHECK(r.exit_code == 2);
      CHECK_THAT(r.out, Contains(option));
    }
  }
}
