// c2d, d2c and lqrd refuse what they cannot honour (issue 11 item 3, issue 13 item 3): options
// that do not apply (exit 1, saying why), values out of range, file problems (exit 2 with the
// path and key), results that overflowed (exit 3 naming the step), and nothing is written then.
#include <catch2/catch.hpp>
#include <filesystem>

#include "cli_support.h"

using Catch::Contains;
using sdtk::test::check_refusals;
using sdtk::test::run_cli;

namespace {

const sdtk::test::Scratch& scratch() {
  static const sdtk::test::Scratch s("sdtk_discretize_inputs_");
  return s;
}

}  // namespace

TEST_CASE("c2d, d2c and lqrd refuse options that do not apply") {
  const auto plant = scratch().file("p.yaml", "A: [[0, 1], [0, 0]]\nB: [[0], [1]]\n");
  const auto model = scratch().file("m.yaml", "parameters:\n  Kf: 100\n");
  const auto controller = scratch().file("k.yaml", "Dk: [[1, 2]]\nTs: 0\n");
  const auto discrete = scratch().file("d.yaml", "A: [[0.5]]\nB: [[1]]\nTs: 0.01\n");
  const auto weights_r =
      scratch().file("wr.yaml", "Q: [[1,0,0,0,0],[0,1,0,0,0],[0,0,1,0,0],[0,0,0,1,0],[0,0,0,0,1]]\nR: [[2]]\n");
  check_refusals(
      scratch(),
      {
          {"c2d --prewarp with tustin",
           "c2d --Ts 0.01 --method tustin --prewarp 10",
           1,
           {"--prewarp", "--method prewarp"}},
          {"c2d --prewarp with zoh", "c2d --Ts 0.01 --prewarp 10", 1, {"--prewarp", "--method prewarp"}},
          {"c2d --prewarp above Nyquist", "c2d --Ts 0.01 --method prewarp --prewarp 1e6", 1, {"--prewarp", "Nyquist"}},
          {"c2d --controller with --plant",
           "c2d --Ts 0.01 --controller " + controller + " --plant " + plant,
           1,
           {"--controller", "--plant"}},
          {"c2d --model with --plant",
           "c2d --Ts 0.01 --model " + model + " --plant " + plant,
           1,
           {"--model", "--plant"}},
          {"c2d --model with --controller",
           "c2d --Ts 0.01 --model " + model + " --controller " + controller,
           1,
           {"--model", "--controller"}},
          {"c2d --delay with --controller", "c2d --Ts 0.01 --delay 0.01 --controller " + controller, 1, {"--delay"}},
          {"d2c --prewarp with zoh", "d2c --plant " + discrete + " --prewarp 5", 1, {"--prewarp", "--method prewarp"}},
          {"d2c --prewarp with tustin", "d2c --plant " + discrete + " --method tustin --prewarp 5", 1, {"--prewarp"}},
          {"d2c a method it cannot invert", "d2c --plant " + discrete + " --method foh", 1, {"--method"}},
          {"lqrd --rho when the weights file has R",
           "lqrd --weights " + weights_r + " --rho 3",
           1,
           {"--rho", "the weights file sets R"}},
          {"lqrd --model with --plant", "lqrd --plant " + plant + " --model " + model, 1, {"--model", "--plant"}},
      },
      "--out");
}

TEST_CASE("c2d and lqrd validate numeric values") {
  check_refusals(
      scratch(),
      {
          {"c2d --Ts nan", "c2d --Ts nan", 1, {"--Ts", "not finite"}},
          {"c2d --Ts negative", "c2d --Ts -0.002", 1, {"--Ts", "out of range"}},
          {"c2d --Ts zero", "c2d --Ts 0", 1, {"--Ts"}},
          {"c2d --Ts inf", "c2d --Ts inf", 1, {"--Ts"}},
          {"c2d --delay negative", "c2d --Ts 0.01 --delay -1", 1, {"--delay"}},
          {"c2d --prewarp nan", "c2d --Ts 0.01 --method prewarp --prewarp nan", 1, {"--prewarp"}},
          {"c2d --delay 1e9 is not an integer overflow", "c2d --Ts 0.01 --delay 1e9", 2, {"SDTK_MAX_MATRIX_DIM"}},
          {"c2d --delay 1e9 with tustin", "c2d --Ts 0.01 --method tustin --delay 1e9", 2, {"SDTK_MAX_MATRIX_DIM"}},
          {"lqrd --Ts negative", "lqrd --Ts -1", 1, {"--Ts"}},
          {"lqrd --rho nan", "lqrd --rho nan", 1, {"--rho"}},
      },
      "--out");
  // The 1e9 s refusal never prints a wrapped-around period.
  const auto r = run_cli("c2d --Ts 0.01 --delay 1e9", true);
  CHECK_THAT(r.out, !Contains("-1021474836"));
}

TEST_CASE("c2d and d2c of a plant that overflows exit 3 naming the step and write nothing") {
  const auto big = scratch().file("big.yaml", "A: [[1e308]]\nB: [[1]]\n");
  const auto huge_b = scratch().file("huge_b.yaml", "A: [[0.5]]\nB: [[1.5e308]]\nTs: 1\n");
  check_refusals(scratch(),
                 {
                     {"c2d zoh of A = 1e308", "c2d --Ts 0.01 --plant " + big, 3, {"matrix exponential", "overflowed"}},
                     {"c2d zoh of A = 1e308 with --json", "c2d --Ts 0.01 --json --plant " + big, 3, {"overflowed"}},
                     {"c2d euler of A = 1e308 at Ts = 10 s",
                      "c2d --Ts 10 --method euler --plant " + big,
                      3,
                      {"c2d euler", "not finite"}},
                     {"d2c zoh of a huge B", "d2c --plant " + huge_b, 3, {"d2c", "not finite"}},
                 },
                 "--out");
}

TEST_CASE("c2d, d2c and lqrd name the file and key of a bad input file") {
  const auto dir = scratch().path("a_folder");
  std::filesystem::create_directories(dir);
  const auto lower = scratch().file("lower.yaml", "A: [[0]]\nB: [[1]]\nts: 0.01\n");
  const auto dup = scratch().file("dup.yaml", "A: [[0]]\nB: [[1]]\nB: [[2]]\n");
  const auto list_ts = scratch().file("list_ts.yaml", "A: [[0.5]]\nB: [[1]]\nTs: [1]\n");
  const auto weights = scratch().file("w.yaml", "Q: [[1]]\nr: [[1]]\n");
  check_refusals(
      scratch(),
      {
          {"c2d --plant a directory", "c2d --Ts 0.01 --plant " + dir, 2, {dir, "is a directory"}},
          {"c2d --plant missing",
           "c2d --Ts 0.01 --plant " + scratch().path("none.yaml"),
           2,
           {"none.yaml: no such file"}},
          {"c2d --model a directory", "c2d --Ts 0.01 --model " + dir, 2, {dir, "is a directory"}},
          {"c2d --controller a directory", "c2d --Ts 0.01 --controller " + dir, 2, {dir, "is a directory"}},
          {"c2d lowercase ts", "c2d --Ts 0.01 --plant " + lower, 2, {lower + ":3: unknown key 'ts'", "Ts"}},
          {"c2d duplicate key", "c2d --Ts 0.01 --plant " + dup, 2, {dup + ":3: duplicate key 'B'"}},
          {"d2c Ts a list", "d2c --plant " + list_ts, 2, {list_ts + ":3: key 'Ts'"}},
          {"lqrd weights unknown key", "lqrd --weights " + weights, 2, {weights + ":2: unknown key 'r'", "Q, R, N"}},
          {"lqrd weights a directory", "lqrd --weights " + dir, 2, {dir, "is a directory"}},
      },
      "--out");
  // --out itself: a folder, or a file in a folder that does not exist.
  CHECK(run_cli("c2d --Ts 0.01 --out " + dir, true).exit_code == 2);
  const auto r = run_cli("c2d --Ts 0.01 --out " + scratch().path("nope/x.yaml"), true);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.out, Contains("nope/x.yaml: cannot write file"));
}

TEST_CASE("lqrd takes --weights, and the old --Q still works with a deprecation note") {
  const auto w = scratch().file("w5.yaml", "Q: [[1,0,0,0,0],[0,1,0,0,0],[0,0,1,0,0],[0,0,0,1,0],[0,0,0,0,1]]\n");
  const auto a = run_cli("lqrd --json --weights " + w);
  const auto b = run_cli("lqrd --json --Q " + w, true);
  REQUIRE(a.exit_code == 0);
  REQUIRE(b.exit_code == 0);
  CHECK_THAT(b.out, Contains("--Q is deprecated"));
  CHECK(nlohmann::json::parse(a.out)["K"] == nlohmann::json::parse(b.out.substr(b.out.find('{')))["K"]);
  CHECK(run_cli("lqrd --weights " + w + " --Q " + w, true).exit_code == 1);
  // --rho still applies when the file has no R.
  CHECK(run_cli("lqrd --json --weights " + w + " --rho 2").exit_code == 0);
}
