// CSV logs that cannot hurt (issue 11 item 3): a byte-order mark keeps the first row, RFC 4180
// quoting (commas, doubled quotes and line breaks inside quotes), the row and line limits, file
// problems named with the path; and identify / simulate-log options that do not apply
// (issue 13 item 3) refused with exit 1 and nothing written.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fmt/format.h>

#include "cli_support.h"
#include "sdtk/identify/log.h"
#include "sdtk/model/error.h"
#include "sdtk/model/io.h"

namespace fs = std::filesystem;
using Catch::Contains;
using namespace sdtk;
using namespace sdtk::identify;
using test::run_cli;

namespace {

const test::Scratch& scratch() {
  static const test::Scratch s("sdtk_log_inputs_");
  return s;
}

/// Rows t,u,y for k = 0..n-1 with an exciting command.
std::string rows(int n) {
  std::string s;
  for (int k = 0; k < n; ++k) s += fmt::format("{},{},{}\n", 0.01 * k, k % 3 == 0 ? 0.07 : 0.03, 1.0 + 0.1 * k);
  return s;
}

LogSpec tuy() {
  LogSpec s;
  s.time = "t";
  s.input = "u";
  s.output = "y";
  return s;
}

LogSpec by_number() {
  LogSpec s;
  s.time = "1";
  s.input = "2";
  s.output = "3";
  return s;
}

struct LimitsGuard {
  InputLimits saved = input_limits();
  ~LimitsGuard() { set_input_limits(saved); }
};

std::string input_error(const std::string& path, const LogSpec& spec) {
  try {
    read_log(path, spec);
  } catch (const InputError& e) {
    return e.what();
  }
  FAIL("no InputError");
  return {};
}

}  // namespace

TEST_CASE("A CSV log with a byte-order mark keeps its header and first row") {
  const auto with_header = scratch().file("bom_header.csv", "\xEF\xBB\xBFt,u,y\n" + rows(12));
  const MotorLog a = read_log(with_header, tuy());
  CHECK(a.size() == 12);
  CHECK(a.t[0] == 0.0);
  // Headerless: the first data row is not taken for a header and lost.
  const auto headerless = scratch().file("bom_data.csv", "\xEF\xBB\xBF" + rows(12));
  const MotorLog b = read_log(headerless, by_number());
  CHECK(b.size() == 12);
  CHECK(b.first_line == 1);
  // Windows line ends as well.
  std::string crlf = "t,u,y\r\n";
  for (int k = 0; k < 12; ++k) crlf += fmt::format("{},{},{}\r\n", 0.01 * k, k % 2 ? 0.1 : 0.2, k);
  CHECK(read_log(scratch().file("crlf.csv", crlf), tuy()).size() == 12);
}

TEST_CASE("RFC 4180 quoting: commas, doubled quotes and line breaks inside quoted cells") {
  const auto p =
      scratch().file("quoted.csv", "\"time, s\",\"cmd \"\"PWM\"\"\",\"thrust\nN\"\n" +
                                       std::string("\"0\",\"0.07\",1\n") + rows(12).substr(rows(12).find('\n') + 1));
  LogSpec s;
  s.time = "time, s";
  s.input = "cmd \"PWM\"";
  s.output = "thrust\nN";
  const MotorLog log = read_log(p, s);
  CHECK(log.size() == 12);
  CHECK(log.u[0] == 0.07);
  CHECK(log.first_line == 3);  // the header spans lines 1 and 2
  // A quoted header name with a comma is one column, so "time" alone does not exist.
  s.time = "time";
  CHECK_THAT(input_error(p, s), Contains("the header has: time, s, cmd \"PWM\""));
  const auto open = scratch().file("open_quote.csv", "t,u,y\n\"0,0.1,1\n" + rows(12));
  CHECK_THAT(input_error(open, tuy()), Contains(open + ":2: a quoted cell is not closed"));
  const auto stray = scratch().file("stray.csv", "t,u,y\n0,0.1\"x\",1\n" + rows(12));
  CHECK_THAT(input_error(stray, tuy()), Contains(stray + ":2: a quote inside an unquoted cell"));
}

TEST_CASE("The row and line limits of a CSV log are named") {
  LimitsGuard guard;
  InputLimits l = input_limits();
  l.max_log_rows = 100;
  set_input_limits(l);
  const auto p = scratch().file("long.csv", "t,u,y\n" + rows(150));
  CHECK_THAT(input_error(p, tuy()), Contains(p + ":102: more than 100 data rows (limit SDTK_MAX_LOG_ROWS"));
  CHECK(read_log(scratch().file("short.csv", "t,u,y\n" + rows(100)), tuy()).size() == 100);
  l.max_line_bytes = 64;
  set_input_limits(l);
  const auto wide = scratch().file("wide.csv", "t,u,y\n0,1," + std::string(100, '1') + "\n" + rows(12));
  CHECK_THAT(input_error(wide, tuy()), Contains(wide + ":2: line longer than 64 bytes (limit SDTK_MAX_LINE_BYTES)"));
}

TEST_CASE("identify names the path of a log or config that is missing or a directory, with exit 2") {
  const auto dir = scratch().path("folder");
  fs::create_directories(dir);
  const auto good = scratch().file("good.csv", "t,u,y\n" + rows(20));
  const auto out = scratch().path("never");
  for (const auto& [args, words] : std::vector<std::pair<std::string, std::string>>{
           {dir, dir + ": is a directory"},
           {scratch().path("none.csv"), "none.csv: no such file"},
           {good + " --config " + dir, dir + ": is a directory"},
           {good + " --config " + scratch().path("none.yaml"), "none.yaml: no such file"},
           {good + " --model " + scratch().path("none.yaml"), "none.yaml: no such file"},
           {good + " --model " + dir, dir + ": is a directory"},
       }) {
    const auto r = run_cli("identify " + args + " --time t --input u --output y --out " + out, true);
    INFO(r.out);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.out, Contains(words));
    CHECK_FALSE(fs::exists(out));
  }
  const auto r = run_cli("simulate-log -o " + scratch().path("s.csv") + " --model " + dir, true);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.out, Contains(dir + ": is a directory"));
}

TEST_CASE("An identify config file refuses unknown keys, duplicates and lists") {
  const auto good = scratch().file("good2.csv", "t,u,y\n" + rows(20));
  const auto unknown = scratch().file("c1.yaml", "time: t\nInput: u\n");
  const auto dup = scratch().file("c2.yaml", "time: t\ninput: u\ntime: x\n");
  const auto list = scratch().file("c3.yaml", "time: [t]\n");
  for (const auto& [cfg, words] : std::vector<std::pair<std::string, std::string>>{
           {unknown, unknown + ":2: unknown key 'Input' (did you mean 'input'?"},
           {dup, dup + ":3: duplicate key 'time' (first at line 1)"},
           {list, list + ":1: key 'time': expected a single value"},
       }) {
    const auto r = run_cli("identify " + good + " --config " + cfg, true);
    INFO(r.out);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.out, Contains(words));
  }
}

TEST_CASE("identify and simulate-log refuse options that do not apply, and values out of range") {
  const auto log = scratch().file("fit.csv", "t,u,y\n" + rows(20));
  const auto step_cfg = scratch().file("step.yaml", "kind: step\n");
  const auto out = scratch().path("never_written");
  struct Row {
    const char* name;
    std::string args;
    std::string word;
  };
  for (const auto& row : std::vector<Row>{
           {"--input with --kind step", "identify " + log + " --kind step --input 2", "--input"},
           {"--input-scale with --kind step", "identify " + log + " --kind step --input-scale 2", "--input-scale"},
           {"--input-scale with a step config", "identify " + log + " --config " + step_cfg + " --input-scale 2",
            "--input-scale"},
           {"--step-command with --kind stand", "identify " + log + " --step-command 0.1", "--step-command"},
           {"--max-delay with a fixed --delay", "identify " + log + " --delay 0.01 --max-delay 0.2", "--max-delay"},
           {"--to before --from", "identify " + log + " --from 0.1 --to 0.05", "--to"},
           {"--time-scale nan", "identify " + log + " --time-scale nan", "--time-scale"},
           {"--max-delay negative", "identify " + log + " --max-delay -1", "--max-delay"},
           {"simulate-log --f0 with prbs", "simulate-log --f0 2", "--f0"},
           {"simulate-log --f1 with steps", "simulate-log --excitation steps --f1 2", "--f1"},
           {"simulate-log --period with chirp", "simulate-log --excitation chirp --period 1", "--period"},
           {"simulate-log --rate nan", "simulate-log --rate nan", "--rate"},
           {"simulate-log --duration negative", "simulate-log --duration -1", "--duration"},
           {"simulate-log --jitter 0.5", "simulate-log --jitter 0.5", "--jitter"},
           {"simulate-log --excitation bogus", "simulate-log --excitation bogus", "--excitation"},
       }) {
    DYNAMIC_SECTION(row.name) {
      const bool identify = row.args.rfind("identify", 0) == 0;
      const auto r = run_cli(row.args + (identify ? " --out " : " -o ") + out, true);
      INFO(r.out);
      CHECK(r.exit_code == 1);
      CHECK_THAT(r.out, Contains(row.word));
      CHECK_FALSE(fs::exists(out));
    }
  }
  // A simulated log longer than the row limit is refused before anything is allocated.
  const auto r = run_cli("simulate-log --rate 1000 --duration 1e9 -o " + out, true);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.out, Contains("SDTK_MAX_LOG_ROWS"));
  CHECK_FALSE(fs::exists(out));
}

// Seen while writing fuzz/fuzz_log_spec.cpp (docs/testing.md): a column number past int's
// range escaped as std::out_of_range from std::stoi (exit 4, no file named), not the range error.
TEST_CASE("A column number too large for an int is out of range like any other") {
  const std::string log = scratch().file("huge_column.csv", "t,u,y\n" + rows(20));
  LogSpec spec = tuy();
  spec.output = "99999999999999999999";
  CHECK_THROWS_WITH(read_log(log, spec), Contains("huge_column.csv:1") &&
                                             Contains("output column number 99999999999999999999 is out of range"));
  spec.output = "4294967299";  // 2^32 + 3: no wrap-around to column 3
  CHECK_THROWS_WITH(read_log(log, spec), Contains("out of range (the file has 3 columns)"));
  test::check_error("identify " + log + " --time t --input u --output 99999999999", 2,
                    {"huge_column.csv", "out of range"});
}
