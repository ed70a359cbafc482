#pragma once
// The --structure cascade branch of `sdtk compare` (options, their applicability, the run).
#include <CLI/CLI.hpp>
#include <memory>
#include <string>

namespace sdtk::cli {

/// The options only the cascade analysis has (cascade_analysis.h).
struct CascadeCli {
  std::string structure = "single";
  double inner_rate_hz = 500.0, outer_rate_hz = 100.0, waypoint_hold_s = 5.0;
  std::string inner_design = "lqr";  // what run demo flies (lab::CascadeOptions)
  bool no_sweep = false;
};

/// Adds --structure, --inner-rate, --outer-rate, --inner-design, --waypoint-hold, --no-sweep
/// to the compare subcommand.
std::shared_ptr<CascadeCli> add_cascade_options(CLI::App* compare);

/// The shared compare options the cascade analysis uses.
struct CascadeRun {
  std::string model, out;
  double duration_s = 15.0;
  bool simulate = true, json = false;
};

/// With --structure cascade: refuses (CLI::ValidationError, exit 1) every given compare
/// option that does not apply to it, runs the analysis, prints it and returns true. Without
/// it: refuses the cascade-only options and returns false.
bool run_cascade_if_selected(const CLI::App& compare, const CascadeCli& options, const CascadeRun& run);

#ifndef SDTK_HAVE_LAB
// A build without lab (it is built with runtime) has no cascade_commands.cpp: --structure
// stays, so that `--structure cascade` says which part is missing instead of "not expected".
inline std::shared_ptr<CascadeCli> add_cascade_options(CLI::App* compare) {
  auto c = std::make_shared<CascadeCli>();
  compare->add_option("--structure", c->structure, "single (this build leaves out lab, which the cascade needs)")
      ->check(CLI::IsMember({"single", "cascade"}));
  return c;
}
inline bool run_cascade_if_selected(const CLI::App&, const CascadeCli& options, const CascadeRun&) {
  if (options.structure == "cascade")
    throw CLI::ValidationError("--structure", "cascade needs the part lab, which this build leaves out: configure "
                                              "with -DSDTK_BUILD_RUNTIME=ON (lab is built with runtime)");
  return false;
}
#endif

}  // namespace sdtk::cli
