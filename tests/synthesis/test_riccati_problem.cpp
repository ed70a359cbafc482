// The Riccati problem reader (synthesis/riccati_problem.h) under the readers' input rules
// (README "Limits and input rules"); moved here with the reader from model/io.h. Its shape and
// symmetry refusals are checked through `sdtk care/dare --problem` in test_cli.cpp.
#include <catch2/catch.hpp>

#include "cli_support.h"
#include "sdtk/model/error.h"
#include "sdtk/synthesis/riccati_problem.h"

using Catch::Contains;

TEST_CASE("The Riccati problem reader refuses an unknown key") {
  static const sdtk::test::Scratch scratch("sdtk_riccati_problem_");
  const auto p = scratch.file("unknown_problem.yaml", "bogus_key: 1\n");
  CHECK_THROWS_AS(sdtk::load_riccati_problem(p), sdtk::InputError);
  CHECK_THROWS_WITH(sdtk::load_riccati_problem(p), Contains("unknown key 'bogus_key'"));
}
