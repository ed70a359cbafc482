// The synthesis commands refuse what they cannot honour (issue 11 item 3, issue 13 item 3):
// options that do not apply or are out of range (exit 1, naming the option), file problems
// and unknown or duplicate file keys (exit 2 with file and line); no controller file is written.
#include <catch2/catch.hpp>
#include <filesystem>

#include "cli_support.h"

using Catch::Contains;
using sdtk::test::check_refusals;
using sdtk::test::run_cli;

namespace {

const sdtk::test::Scratch& scratch() {
  static const sdtk::test::Scratch s("sdtk_synthesis_inputs_");
  return s;
}

const char* kProblem = "A: [[0, 1], [0, 0]]\nB: [[0], [1]]\nQ: [[1, 0], [0, 1]]\nR: [[1]]\n";

}  // namespace

TEST_CASE("h2, lqr and dlqr refuse values out of range and options that do not apply") {
  const auto plant = scratch().file("p.yaml", "A: [[0, 1], [0, 0]]\nB: [[0], [1]]\n");
  const auto model = scratch().file("m.yaml", "parameters:\n  Kf: 100\n");
  check_refusals(
      scratch(),
      {
          {"h2 --Ts nan", "h2 --Ts nan", 1, {"--Ts", "not finite"}},
          {"h2 --Ts negative", "h2 --Ts -0.002", 1, {"--Ts", "out of range"}},
          {"h2 --form on a continuous plant", "h2 --form predictor", 1, {"--form", "continuous"}},
          {"h2 --model with --plant", "h2 --model " + model + " --plant " + plant, 1, {"--model", "--plant"}},
          {"dlqr --Ts 0 is not the default", "dlqr --Ts 0", 1, {"--Ts"}},
          {"dlqr --Ts nan", "dlqr --Ts nan", 1, {"--Ts"}},
          {"lqr --model with --plant", "lqr --model " + model + " --plant " + plant, 1, {"--model", "--plant"}},
          {"dlqr --model with --plant", "dlqr --Ts 0.01 --model " + model + " --plant " + plant, 1, {"--model"}},
          {"lqr --rho nan", "lqr --rho nan", 1, {"--rho"}},
          {"lqr --rho negative", "lqr --rho -1", 1, {"--rho"}},
      },
      "--out");
}

TEST_CASE("care, dare, lqe, dlqe and h2norm refuse options that do not apply") {
  const auto problem = scratch().file("problem.yaml", kProblem);
  const auto plant = scratch().file("p.yaml", "A: [[0, 1], [0, 0]]\nB: [[0], [1]]\n");
  const auto model = scratch().file("m.yaml", "parameters:\n  Kf: 100\n");
  check_refusals(scratch(),
                 {
                     {"dare --Ts with --problem", "dare --problem " + problem + " --Ts 0.01", 1, {"--Ts", "--problem"}},
                     {"dare --Ts negative", "dare --Ts -5", 1, {"--Ts"}},
                     {"care --model with --problem", "care --model " + model + " --problem " + problem, 1, {"--model"}},
                     {"dlqe --Ts 0", "dlqe --Ts 0", 1, {"--Ts"}},
                     {"lqe --qn negative", "lqe --qn -1", 1, {"--qn"}},
                     {"lqe --rn nan", "lqe --rn nan", 1, {"--rn"}},
                     {"lqe --model with --plant", "lqe --model " + model + " --plant " + plant, 1, {"--model"}},
                     {"h2norm --model with --plant", "h2norm --model " + model + " --plant " + plant, 1, {"--model"}},
                 });
}

TEST_CASE("Synthesis input files: unknown and duplicate keys, directories, missing files") {
  const auto dir = scratch().path("folder");
  std::filesystem::create_directories(dir);
  const auto problem_e = scratch().file("problem_e.yaml", std::string(kProblem) + "e: [[1, 0], [0, 1]]\n");
  const auto problem_dup = scratch().file("problem_dup.yaml", std::string(kProblem) + "Q: [[2, 0], [0, 2]]\n");
  const auto weights = scratch().file("weights.yaml", "Q: [[1, 0], [0, 1]]\nR: [[1]]\nQ: [[3, 0], [0, 3]]\n");
  const auto noise = scratch().file("noise.yaml", "Qn: [[1, 0], [0, 1]]\nRn: [[1, 0], [0, 1]]\nqn: 1\n");
  const auto plant = scratch().file("p.yaml", "A: [[0, 1], [0, 0]]\nB: [[0], [1]]\n");
  const auto gplant = scratch().file("g.yaml",
                                     "A: [[-1]]\nB1: [[1]]\nB2: [[1]]\nC1: [[1]]\nC2: [[1]]\nD12: [[1]]\n"
                                     "D21: [[1]]\nd22: [[0]]\n");
  check_refusals(
      scratch(),
      {
          {"care problem with e",
           "care --problem " + problem_e,
           2,
           {problem_e + ":5: unknown key 'e'", "(did you mean 'E'?"}},
          {"care problem duplicate Q",
           "care --problem " + problem_dup,
           2,
           {problem_dup + ":5: duplicate key 'Q' (first at line 3)"}},
          {"care problem a directory", "care --problem " + dir, 2, {dir, "is a directory"}},
          {"lqr weights duplicate",
           "lqr --plant " + plant + " --weights " + weights,
           2,
           {weights + ":3: duplicate key 'Q'"}},
          {"lqe noise unknown key",
           "lqe --plant " + plant + " --noise " + noise,
           2,
           {noise + ":3: unknown key 'qn'", "G, Qn, Rn, Nn"}},
          {"h2 generalized plant unknown key", "h2 --plant " + gplant, 2, {gplant + ":8: unknown key 'd22'"}},
          {"h2 --plant missing", "h2 --plant " + scratch().path("none.yaml"), 2, {"none.yaml: no such file"}},
          {"lqr --model a directory", "lqr --model " + dir, 2, {dir, "is a directory"}},
      });
}
