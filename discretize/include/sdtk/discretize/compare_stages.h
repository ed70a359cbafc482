#pragma once
// The stages compare() (compare.h) runs in turn, public so that each is tested on its own:
//   1. the sweep (compare_sweep.cpp): per design its continuous summary (summarize) and one
//      result slot per method (method_slot); the plants of the parameter draws at each rate
//      (draw_plants); then every (method, rate) evaluation (continuous_result,
//      sampled_result, the emulations' Ts_max) as a task on the machine's cores (sweep,
//      run_parallel);
//   2. the recommendation (recommendation.cpp, recommend() in compare.h): the eligibility
//      checks at the lab rate, the choice among the methods that pass (recommend_design) and
//      the sentence with the numbers behind it;
//   3. the serialization (compare_json.cpp, to_json() in compare.h): each optional number as
//      a finite value or null, the margins, the metrics, the options.
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "sdtk/discretize/compare.h"

namespace sdtk::compare_stages {

/// The static gain u = D y as a state space with no states (Ts 0 for continuous).
StateSpace static_gain(const Eigen::MatrixXd& D, double Ts);
/// v when it holds a finite number, else nullopt (the JSON's null, no criterion).
std::optional<double> value_or_null(const std::optional<double>& v);

// ---- 1. the sweep ----------------------------------------------------------------------

/// The discrete controller of method m at period Ts (> 0), prewarped at `prewarp` rad/s.
/// Throws DiscretizeError for prewarp without a crossover or with w Ts >= pi, InputError for
/// dlqr / lqrd on a design that does not measure the full state (C2 != I) and for kContinuous;
/// the synthesis' errors (RiccatiError, H2Error) pass through.
StateSpace discrete_controller(const CompareDesign& d, CompareMethod m, double Ts, std::optional<double> prewarp);
/// The continuous loop's numbers of design d (validated as compare() does): J from x0, the
/// H2 and H-infinity norms (report_h2), the prewarp crossover (when prewarp is among the
/// methods) and what its simulation is of. Throws NumericalError when the continuous
/// controller does not stabilize the plant.
DesignSummary summarize(const CompareDesign& d, const CompareOptions& o);
/// The empty result of method m of design d: one rate (Ts 0) for kContinuous, else one per
/// o.rates_hz; prewarp without a crossover (summary.prewarp_rad_s empty) comes skipped, its
/// note at every rate.
MethodResult method_slot(const CompareDesign& d, CompareMethod m, const DesignSummary& summary,
                         const CompareOptions& o);
/// The continuous loop (Ts 0): poles, the summary's numbers, its simulations.
RateResult continuous_result(const CompareDesign& d, const DesignSummary& summary, const CompareOptions& o);
/// Method m at period Ts: the sampled loop's poles and spectral radius, for a stable loop its
/// cost (and norms), the margins, the robust statistics over `draws` (nullptr: none) and the
/// simulations (trajectories kept when `record`). A discretization that fails numerically
/// gives a not-stable result whose note says why.
RateResult sampled_result(const CompareDesign& d, CompareMethod m, double Ts, const DesignSummary& summary,
                          const CompareOptions& o, bool record, const std::vector<SampledPlant>* draws);

/// The plants of the parameter draws, prepared at each rate: draws[design][rate][draw];
/// every draw list empty without o.uncertainty.
using DrawnPlants = std::vector<std::vector<std::vector<SampledPlant>>>;
/// The o.robust_samples parameter draws (seed o.seed) sampled at every rate for every
/// design (its plant_of), on the machine's cores.
DrawnPlants draw_plants(const std::vector<CompareDesign>& designs, const CompareOptions& o);

/// Runs every task on the machine's cores, each once; each task must write only its own
/// result. Rethrows the first exception a task threw, after all have run.
void run_parallel(std::vector<std::function<void()>>& tasks);
/// Fills c.results (laid out by method_slot, design by design in method order) with every
/// evaluation: the continuous loops, each method at each rate, the emulations' Ts_max.
/// `progress` is called after each, with the count done and the total.
void sweep(const std::vector<CompareDesign>& designs, const CompareOptions& o, const DrawnPlants& draws, Comparison& c,
           const CompareProgress& progress);

// ---- 2. the recommendation -------------------------------------------------------------

/// The vehicle checks of default_eligibility_checks(), from the waypoint task run at the lab
/// rate (empty: passes, also when there is no task run): "task" (diverged), "envelope" (max
/// |theta| over options.max_tilt_rad), "saturation" (saturated_s over
/// options.max_saturated_fraction of the run).
std::string task_failure(const EligibilityContext& x);
std::string envelope_failure(const EligibilityContext& x);
std::string saturation_failure(const EligibilityContext& x);
/// The first of `checks` that x fails: its sentence, and its name in `check`; the empty
/// string (check untouched) when x passes them all.
std::string first_failure(const std::vector<EligibilityCheck>& checks, const EligibilityContext& x, std::string& check);
/// Why a method stable at the lab rate may still not be flown: a delay margin under one
/// period or, with uncertainty, a stable fraction under kMinStableFraction. nullopt when it
/// qualifies.
std::optional<std::string> margin_shortfall(const RateResult& at, const CompareOptions& o);
/// ", delay margin 6.8 ms (3.4 periods), gain margin [0.41, 3.2], stable in 100 % of 500
/// parameter draws (...)": the margins known at `at`, empty when none is.
std::string margins_phrase(const RateResult& at);
/// The recommendation of the design of summary s over c.results at c.lab_index().
Recommendation recommend_design(const Comparison& c, const DesignSummary& s,
                                const std::vector<EligibilityCheck>& checks);

// ---- 3. the serialization --------------------------------------------------------------

/// A finite number, else null.
nlohmann::json number_json(const std::optional<double>& v);
/// The metrics object (settling_time_s, ..., simulated_s), null when there are none.
nlohmann::json metrics_json(const std::optional<HybridMetrics>& m);
/// The delay margin in s (the cap when capped), null when unstable or not computed.
nlohmann::json delay_margin_json(const std::optional<DelayMargin>& m);
/// [lower, upper] (upper null when unbounded), null when unstable or not computed.
nlohmann::json gain_margin_json(const std::optional<GainMargin>& g);
/// The robust statistics object, null without uncertainty.
nlohmann::json robust_json(const std::optional<RobustStatistics>& r);
/// The top-level keys of the options (lab_rate_hz ... model), without the results.
nlohmann::json options_json(const Comparison& c);
/// One entry of a method's `rates`.
nlohmann::json rate_json(const RateResult& x);

}  // namespace sdtk::compare_stages
