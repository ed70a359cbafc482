// The table of every CAREX / DAREX case in docs/riccati.md: for each example and parameter
// value of tests/support/riccati_cases.h, sdtk's relative residual and path, SB02OD's, the
// second method's (Newton with line search from the QZ solution), rcond and the outcome under
// the rule of issue 12 (rule_violation). Markdown on stdout; exit 1 if a case breaks the rule.
//
//   bench_riccati_cases [DATA_DIR]     (default: the shared SLICOT benchmark folder)
#include <fmt/format.h>

#include "riccati_cases.h"

namespace {

std::string cell(const sdtk::slicot::Outcome& o) {
  return o.residual ? fmt::format("{:.1e}", *o.residual) : fmt::format("({})", o.note);
}

const char* method_name(sdtk::RiccatiMethod m) { return m == sdtk::RiccatiMethod::kDoubling ? "SDA" : "QZ"; }

}  // namespace

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : std::string(SDTK_SHARED_DIR) + "/data/slicot-benchmark";
  int broken = 0, solved = 0, refused = 0, skipped = 0;
  fmt::print("| example | parameters | n | m | sdtk | path | SB02OD | Newton-LS | rcond | outcome |\n");
  fmt::print("|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& c : sdtk::slicot::all_cases(dir)) {
    const auto r = sdtk::slicot::run_case(c);
    if (!r.generator_error.empty()) {
      ++skipped;
      fmt::print("| {} | {} | - | - | - | - | - | - | - | generator refuses ({}) |\n", c.name, c.parameters,
                 r.generator_error);
      continue;
    }
    const std::string violation = sdtk::slicot::rule_violation(r);
    std::string outcome = r.ours.residual ? "solved" : "refused: " + r.ours.note;
    if (!violation.empty()) {
      outcome = "**FAILS: " + violation + "**";
      ++broken;
    }
    r.ours.residual ? ++solved : ++refused;
    const double rcond = r.ours.residual ? r.ours.rcond : r.sb02od.rcond;
    fmt::print("| {} | {} | {} | {} | {} | {} | {} | {} | {:.1e} | {} |\n", c.name, c.parameters, r.n, r.m,
               cell(r.ours), r.ours.residual ? method_name(r.method) : "-", cell(r.sb02od), cell(r.second), rcond,
               outcome);
  }
  fmt::print(
      "\n{} cases: {} solved, {} refused with a typed error, {} parameter values the generator refuses, "
      "{} breaking the rule.\n",
      solved + refused + skipped, solved, refused, skipped, broken);
  return broken == 0 ? 0 : 1;
}
