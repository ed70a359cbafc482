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

}  // namespace sdtk::cli
