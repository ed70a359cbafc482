// sdtk compare --structure cascade: options and dispatch (cascade_commands.h).
#include "cascade_commands.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "cascade_report.h"
#include "command_registry.h"

namespace sdtk::cli {

using namespace sdtk::lab;  // the analysis and its types (lab/cascade_analysis.h)
namespace {

constexpr std::array kCascadeOnly{"--inner-rate", "--outer-rate", "--inner-design", "--waypoint-hold", "--no-sweep"};
// compare options that mean the same with --structure cascade.
constexpr std::array kShared{"--model", "--duration", "--no-simulation", "--json", "--out", "--structure", "--help"};

bool given(const CLI::App& app, const char* name) {
  const CLI::Option* o = app.get_option_no_throw(name);
  return o && o->count() > 0;
}

void require_positive(double v, const char* name) {
  if (!(v > 0.0) || !std::isfinite(v)) throw CLI::ValidationError(name, fmt::format("{} must be positive", v));
}

}  // namespace

std::shared_ptr<CascadeCli> add_cascade_options(CLI::App* cmd) {
  auto c = std::make_shared<CascadeCli>();
  cmd->add_option("--structure", c->structure, "single (one loop per design, default) or cascade (two rates, lab/)")
      ->check(CLI::IsMember({"single", "cascade"}))
      ->capture_default_str();
  cmd->add_option("--inner-rate", c->inner_rate_hz, "cascade: on-board (inner) rate, Hz")->capture_default_str();
  cmd->add_option("--outer-rate", c->outer_rate_hz, "cascade: motion-capture (outer) rate, Hz; inner/outer an integer")
      ->capture_default_str();
  cmd->add_option("--inner-design", c->inner_design, "cascade: pitch/roll by h2 or lqr")
      ->check(CLI::IsMember(enum_name_strings(lab::kInnerDesignNames)))
      ->capture_default_str();
  cmd->add_option("--waypoint-hold", c->waypoint_hold_s, "cascade: hold per waypoint of the thesis task, s")
      ->capture_default_str();
  cmd->add_flag("--no-sweep", c->no_sweep, "cascade: skip the sweep over (inner, outer) rate pairs");
  return c;
}

bool run_cascade_if_selected(const CLI::App& cmd, const CascadeCli& c, const CascadeRun& run) {
  if (c.structure != "cascade") {
    for (const char* name : kCascadeOnly)
      if (given(cmd, name)) throw CLI::ValidationError(name, "applies only with --structure cascade");
    return false;
  }
  for (const CLI::Option* o : cmd.get_options()) {
    const std::string name = o->get_name();
    const auto known = [&](const auto& list) { return std::find(list.begin(), list.end(), name) != list.end(); };
    if (o->count() > 0 && !known(kCascadeOnly) && !known(kShared))
      throw CLI::ValidationError(name, "does not apply with --structure cascade");
  }
  require_positive(c.inner_rate_hz, "--inner-rate");
  require_positive(c.outer_rate_hz, "--outer-rate");
  require_positive(c.waypoint_hold_s, "--waypoint-hold");
  require_positive(run.duration_s, "--duration");
  const double N = c.inner_rate_hz / c.outer_rate_hz;
  if (N < 1.0 - 1e-9 || std::abs(N - std::round(N)) > 1e-9 * N)
    throw CLI::ValidationError("--outer-rate", fmt::format("the inner rate {:g} Hz must be an integer multiple of the "
                                                           "outer rate {:g} Hz (ratio {:.6g})",
                                                           c.inner_rate_hz, c.outer_rate_hz, N));
  CascadeAnalysisOptions o;
  o.parameters = model_or_default(run.model);
  o.design.inner_rate_hz = c.inner_rate_hz;
  o.design.outer_rate_hz = c.outer_rate_hz;
  o.design.inner_design = lab::parse_inner_design(c.inner_design);
  o.simulate = run.simulate;
  o.simulation_s = run.duration_s;
  o.waypoint_hold_s = c.waypoint_hold_s;
  o.sweep = !c.no_sweep;
  const CascadeAnalysis a = analyze_cascade(o);
  if (!run.out.empty()) write_cascade_report(a, run.out);
  if (run.json) {
    print_json(to_json(a));
  } else {
    print_cascade(a);
    if (!run.out.empty()) fmt::print("report written to {}/report.md\n", run.out);
  }
  return true;
}

}  // namespace sdtk::cli
