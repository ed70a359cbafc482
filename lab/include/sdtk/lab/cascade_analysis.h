#pragma once
// `sdtk compare --structure cascade`: the QBall-X4 cascade of lab/cascade.h analysed as the
// two-rate loop it is (discretize/multirate.h): per axis the exact stability, sampled-data
// cost and delay margins of the inner loop at Ti and the outer loop at To = N Ti around the
// full axis plant, every pair of discretization methods (the recommendation per loop), the
// nonlinear two-rate simulation of the whole vehicle (cascade_hybrid.h), and a sweep over
// (inner, outer) rate pairs. The CLI (apps/cascade_report.cpp) prints and writes it.
//
// What is flown: design_cascade (cascade.h) judges each loop at its own rate with a continuous
// neighbour (the per-loop picks); the two-rate loop then decides. Each axis flies its
// recommended pair (the rule over every pair, with the delay-margin and nonlinear checks), the
// per-loop picks only where no pair passes. design_flight_cascade is that design, the one
// `sdtk run demo` and `--save-flight` fly.
#include <optional>
#include <string>
#include <vector>

#include "sdtk/lab/cascade_hybrid.h"
#include "sdtk/discretize/compare.h"
#include "sdtk/discretize/multirate.h"
#include "sdtk/lab/cascade.h"

namespace sdtk::lab {

/// The four axes of the cascade: X/pitch (x_position), Y/roll (y_position), altitude (the
/// outer altitude loop, its u_z passed through the on-board node at Ti) and yaw (inner only).
enum class CascadeAxis { kX, kY, kAltitude, kYaw };
/// The axes' JSON and file names: each outer loop with the inner loop it commands.
inline constexpr EnumNames<CascadeAxis, 4> kCascadeAxisNames{{{CascadeAxis::kX, "x_pitch"},
                                                              {CascadeAxis::kY, "y_roll"},
                                                              {CascadeAxis::kAltitude, "altitude"},
                                                              {CascadeAxis::kYaw, "yaw"}}};
inline const char* to_string(CascadeAxis axis) { return enum_name(kCascadeAxisNames, axis); }

struct CascadeAnalysisOptions {
  CascadeOptions design;  ///< rates and weights of the design (lab/cascade.h)
  qball::Parameters parameters;
  /// The nonlinear checks of the recommendation (the offset flight of each winning pair) and,
  /// with `scenarios`, the two scenarios of both designs.
  bool simulate = true;
  bool scenarios = true;
  double simulation_s = 15.0;    ///< initial-offset run
  double waypoint_hold_s = 5.0;  ///< thesis waypoint task, per waypoint
  bool sweep = true;
  std::vector<double> sweep_inner_hz{1000, 500, 250, 200, 100};
  std::vector<double> sweep_outer_hz{200, 100, 50, 25};
  DelayMarginSearch margin_search;
};

/// The cascade of one axis with a pair of methods at the analysed rates.
struct CascadePair {
  std::optional<CompareMethod> inner, outer;  ///< nullopt: the axis has no such loop
  double spectral_radius = 0;
  bool stable = false;
  std::optional<double> cost, cost_ratio;  ///< null when unstable
  std::string note;                        ///< why a pair could not be built
};

struct CascadeAxisResult {
  CascadeAxis axis = CascadeAxis::kX;
  std::optional<CascadeLoop> inner_loop, outer_loop;
  double continuous_cost = 0;                 ///< J of the continuous cascade from x0
  CascadePair per_loop;                       ///< compare's pick for each loop at its own rate (design_cascade)
  CascadePair flown;                          ///< the recommended pair, or per_loop when none passes
  Eigen::VectorXcd poles;                     ///< of the flown lifting (z over one outer period)
  MultirateDelayMargins margins;              ///< of the flown pair
  std::vector<CascadePair> pairs;             ///< every stable-or-not pair of candidate methods
  CascadePair recommended;                    ///< best on the two-rate loop (see recommend rule in the docs)
  MultirateDelayMargins recommended_margins;  ///< of the recommended pair
  std::string reason;
};

struct CascadeScenario {
  std::string name;     ///< "initial_offset" or "waypoints"
  std::string methods;  ///< "flown" (the flight's design) or "per_loop" (design_cascade's picks)
  QballCascadeResult result;
};

struct CascadeSweepPoint {
  double inner_hz = 0, outer_hz = 0;
  CascadeAxis axis = CascadeAxis::kX;
  CascadePair flown;              ///< of the flight's design redone at these rates (design_flight_cascade)
  MultirateDelayMargins margins;  ///< of that cascade (when stable)
  std::string note;               ///< why the design failed at these rates
};

struct CascadeAnalysis {
  CascadeAnalysisOptions options;
  CascadeDesign flown;  ///< design_cascade with each axis' loops switched to its flown pair
  std::vector<CascadeAxisResult> axes;
  std::vector<CascadeScenario> scenarios;
  std::vector<CascadeSweepPoint> sweep;
};

/// Runs the analysis. Throws InputError for bad options, RateRatioError when the outer period
/// is not an integer multiple of the inner one, NumericalError when the design fails.
CascadeAnalysis analyze_cascade(const CascadeAnalysisOptions& options);

/// The cascade the runtime flies: analyze_cascade's `flown` design for these options (no sweep,
/// no scenarios; the nonlinear checks of the recommendation included). Throws as analyze_cascade.
CascadeDesign design_flight_cascade(const qball::Parameters& p, const CascadeOptions& options = {});

}  // namespace sdtk::lab
