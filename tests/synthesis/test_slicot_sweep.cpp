// Every CAREX / DAREX example at every parameter value of the sweep (tests/support/riccati_cases.h),
// solved by care / dare, SB02OD and Newton with line search from the QZ solution, judged by
// rule_violation (issue 12). The table of docs/riccati.md is printed by bench_riccati_cases
// from the same cases.
#include <catch2/catch.hpp>
#include <fmt/format.h>

#include <set>
#include <string>

#include "riccati_cases.h"
#include "support.h"

namespace {

// The cases that still break the rule (issue 12, docs/riccati.md), each by "name (parameters)".
// They are reported, not hidden: a case listed here must still be solved or refused with a
// typed error, and any other case that breaks the rule fails the test. None is open now.
const std::set<std::string> kOpenCases = {};

std::string cell(const sdtk::slicot::Outcome& o) {
  return o.residual ? fmt::format("{:.2e}", *o.residual) : "(" + o.note + ")";
}

void check_collection(bool continuous) {
  const auto cases = sdtk::slicot::all_cases(sdtk::test::shared_path("data/slicot-benchmark"));
  int solved = 0, refused = 0, generator_refused = 0;
  for (const auto& c : cases) {
    if (c.continuous != continuous) continue;
    const auto r = sdtk::slicot::run_case(c);
    if (!r.generator_error.empty()) {
      ++generator_refused;
      continue;
    }
    r.ours.residual ? ++solved : ++refused;
    INFO(c.name << " (" << c.parameters << "), n = " << r.n << ": sdtk " << cell(r.ours) << ", SB02OD "
                << cell(r.sb02od) << ", Newton-LS " << cell(r.second));
    const std::string violation = sdtk::slicot::rule_violation(r);
    const std::string key = fmt::format("{} ({})", c.name, c.parameters);
    if (kOpenCases.count(key)) {
      WARN("open case (issue 12): " << key << ": " << violation);
      continue;
    }
    CHECK(violation == "");
  }
  // The sweep must actually run: most cases solved, every generator refusal accounted for.
  CHECK(solved > 3 * refused);
  CHECK(generator_refused < solved);
}

}  // namespace

TEST_CASE("every CAREX example and parameter value meets the rule against SB02OD and Newton",
          "[riccati][slicot][sweep]") {
  check_collection(true);
}

TEST_CASE("every DAREX example and parameter value meets the rule against SB02OD and Newton",
          "[riccati][slicot][sweep]") {
  check_collection(false);
}
