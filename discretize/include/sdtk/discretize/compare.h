#pragma once
// The method comparison behind `sdtk compare`: one continuous plant and design, a set of
// sample rates, and for each way of getting a discrete controller (emulation by ZOH,
// Tustin, prewarped Tustin; direct design by dlqr, lqrd, discrete H2) the numbers that
// decide which one to fly: poles and spectral radius of the sampled loop, the largest
// stable period, the exact sampled-data cost, the hybrid H2 norm (sampled_data.h), for the
// H2 designs the sampled-data L2-induced norm (sampled_hinf.h), and a hybrid simulation of
// each controller: on the design's vehicle model when it has one (CompareDesign::vehicle, a
// callback; the nonlinear QBall-X4 X axis of lab/axis_hybrid.h for the QBall-X4 designs),
// else of its linear plant (hybrid.h), and, with a parameter uncertainty, on plants rebuilt
// from drawn parameter scales (CompareDesign::plant_of, margins.h). Nothing here knows a
// particular vehicle: the QBall-X4 designs, their vehicle and their parameter model are the
// lab part's (lab/include/sdtk/lab/); the stages of compare() are in compare_stages.h.
#include <Eigen/Dense>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "sdtk/discretize/hybrid.h"
#include "sdtk/discretize/margins.h"
#include "sdtk/discretize/sampled_data.h"
#include "sdtk/discretize/sampled_hinf.h"
#include "sdtk/model/enum_names.h"
#include "sdtk/model/io.h"
#include "sdtk/model/waypoints.h"

namespace sdtk {

enum class CompareMethod { kContinuous, kZoh, kTustin, kPrewarp, kDlqr, kLqrd, kDh2, kDh2Current };
/// The `method` names of the JSON and the figures; "dh2c" is the current-estimator form.
inline constexpr EnumNames<CompareMethod, 8> kCompareMethodNames{{{CompareMethod::kContinuous, "continuous"},
                                                                  {CompareMethod::kZoh, "zoh"},
                                                                  {CompareMethod::kTustin, "tustin"},
                                                                  {CompareMethod::kPrewarp, "prewarp"},
                                                                  {CompareMethod::kDlqr, "dlqr"},
                                                                  {CompareMethod::kLqrd, "lqrd"},
                                                                  {CompareMethod::kDh2, "dh2"},
                                                                  {CompareMethod::kDh2Current, "dh2c"}}};
inline const char* to_string(CompareMethod method) { return enum_name(kCompareMethodNames, method); }
/// True for zoh, tustin and prewarp (a continuous controller discretized at each Ts).
bool is_emulation(CompareMethod method);

struct CompareDesign;
struct CompareOptions;

/// What compare() asks a vehicle simulation (CompareDesign::vehicle) for: the runs of one
/// controller of one design.
struct VehicleRunRequest {
  const CompareDesign& design;    ///< x0(0): the initial offset of the tracked output
  const StateSpace& controller;   ///< the continuous design's (Ts = 0) or a sampled one (Ts > 0)
  const CompareOptions& options;  ///< simulation_s, computation_delay, seed, task
  bool record = false;            ///< keep the trajectories (the continuous loop and the lab rate)
};

/// The runs of one controller on the vehicle, in the RateResult fields they fill.
struct VehicleRuns {
  /// From the initial offset for options.simulation_s, undisturbed (simulation, response).
  HybridResult offset;
  /// The same with the vehicle's disturbances (simulation_disturbed); nullopt when there is
  /// no such run (compare() asks for none for the continuous controller).
  std::optional<HybridMetrics> disturbed;
  /// The waypoint task options.task (simulation_task, response_task).
  HybridResult task;
};

/// A vehicle model compare() flies each controller of a design on, in place of the linear
/// plant.
struct VehicleSimulation {
  /// What the metrics are of, in the report's words ("nonlinear QBall-X4"; DesignSummary::vehicle).
  std::string name;
  /// Called by compare() for each design before any work: throws InputError when the
  /// vehicle cannot be flown by the design (plant or measurement that do not fit). May be empty.
  std::function<void(const CompareDesign&)> check;
  /// The runs of request.controller: called once for the continuous controller (record
  /// true, `disturbed` not used) and once for each sampled method and rate whose
  /// discretization succeeded (record true at the lab rate), concurrently from compare()'s
  /// worker threads (it must not share mutable state between calls). What it throws, compare()
  /// rethrows.
  std::function<VehicleRuns(const VehicleRunRequest&)> simulate;
  /// The largest |u| the vehicle's actuators give about its operating point, in the
  /// controller's units (the QBall-X4: the smaller side of the motor range about hover).
  /// nullopt: the recommendation then does not compare the continuous design's demand in the
  /// task with it. The vehicle's model (its parameters) is the simulation's own: the
  /// callbacks carry it.
  std::optional<double> command_limit;
};

/// One continuous design with what its comparison needs.
struct CompareDesign {
  std::string name;        ///< "lqr" or "h2" (the `design` key of the JSON)
  GeneralizedPlant plant;  ///< continuous; the controller measures y = C2 x (+ D21 w)
  StateSpace controller;   ///< continuous: xk' = Ak xk + Bk y, u = Ck xk + Dk y
  QuadraticCost cost;      ///< weights of the cost numbers (and of dlqr / lqrd)
  Eigen::VectorXd x0;      ///< initial plant state of the cost
  /// Methods in report order. State feedback designs (static gain): continuous, zoh, dlqr,
  /// lqrd (Tustin of a static gain is the gain itself). Output feedback: continuous, zoh,
  /// tustin, prewarp, dh2.
  std::vector<CompareMethod> methods;
  bool report_h2 = false;  ///< compute h2 norms (the plant's B1, D21 are its noise model)
  /// When set (and CompareOptions::simulate), every controller is flown on this vehicle
  /// model: its runs give simulation, simulation_disturbed and simulation_task (the
  /// vehicle checks of the recommendation). Absent: the linear plant (A, B2, C2, no
  /// disturbance) is simulated with simulate_linear from x0, the metrics taken on the first
  /// state, when x0(0) != 0 (no disturbed run, no task: the vehicle checks pass with
  /// "checked on the linear plant only"); with x0(0) = 0 nothing is simulated.
  std::optional<VehicleSimulation> vehicle;
  /// The design's parameter model, for the robustness draws (CompareOptions::uncertainty):
  /// the uncertain parameters' names (the uncertainty must be over exactly these, in this
  /// order; {"delta", "Kf"} for the QBall-X4 designs) and the plant rebuilt with parameter i
  /// scaled by scale(i) (parameter_names.size() entries, each > 0; all ones: the nominal
  /// plant), called concurrently from compare()'s worker threads. Empty for plants without
  /// a parameter model (no draws).
  std::vector<std::string> parameter_names;
  std::function<GeneralizedPlant(const Eigen::VectorXd& scale)> plant_of;
};

/// LQR state feedback u = -K x for a continuous plant (n states, m inputs; its C weights the
/// states): Q = C'C, R = rho I (output_weights), the full state measured, cost plant
/// z = [C x; sqrt(rho) u]; x0 = 0.5 on the first state, 0 elsewhere; methods continuous, zoh,
/// dlqr, lqrd; simulated as the linear plant. Throws InputError for a discrete plant,
/// RiccatiError when the LQR has no stabilizing solution.
CompareDesign lqr_design(const StateSpace& plant, double rho = 1.0);
/// lqr_design's generalized plant of a continuous plant (n states, m inputs): A, B2 = B,
/// C1 = [C; 0], D12 = [0; sqrt(rho) I_m], C2 = I_n, no noise input (B1, D11, D21 empty),
/// D22 = 0. Precondition: rho >= 0.
GeneralizedPlant lqr_plant(const StateSpace& plant, double rho);
/// The H2 controller of a continuous generalized plant (h2_synthesis), cost z'z (Q = C1'C1,
/// R = D12'D12, N = C1'D12), x0 = 0.5 on the first state; methods continuous, zoh, tustin,
/// prewarp, dh2, dh2c, with H2 norms; simulated as the linear plant. Throws InputError for a
/// discrete plant, H2Error when the synthesis' assumptions fail.
CompareDesign h2_design(const GeneralizedPlant& plant);
/// Gain crossover of the loop broken at the plant input, L(s) = -K(s) P22(s): the largest
/// frequency (rad/s) where the largest singular value of L(jw) falls through 1, searched on
/// 0.1 .. 1e5 rad/s (600 log-spaced points) and refined by bisection. nullopt when |L| never crosses 1.
std::optional<double> crossover_frequency(const GeneralizedPlant& plant, const StateSpace& controller);

/// 10 Hz to 1 kHz log-spaced (4 per decade), plus lab_rate_hz and 100 Hz (OptiTrack),
/// sorted descending, duplicates removed.
std::vector<double> default_rates_hz(double lab_rate_hz);

struct CompareOptions {
  std::vector<double> rates_hz;    ///< sample rates, Hz (> 0)
  double lab_rate_hz = 500.0;      ///< the rate the report recommends for (in rates_hz)
  bool computation_delay = false;  ///< one sample of delay in every sampled loop
  std::uint64_t seed = 1;          ///< of the disturbed simulation
  /// The vehicle model the designs were made with, as the caller describes it: written as
  /// the JSON's `model` (the CLI: the QBall-X4 model's to_json, model/qball_model.h; docs/compare.md).
  /// null: none named.
  nlohmann::json model_json;
  double simulation_s = 15.0;  ///< simulated time of the initial offset, s
  bool simulate = true;
  WaypointTask task;  ///< the lab's task (simulation_task), its own duration
  /// A method whose task run at the lab rate has a motor at its limit for longer than this
  /// fraction of the run is not recommended.
  double max_saturated_fraction = 0.05;
  /// The flight envelope: a task run tilting past this (rad) is not recommended.
  double max_tilt_rad = 0.5;
  StabilityLimitSearch stability_search;
  DelayMarginOptions delay_margin;
  GainMarginOptions gain_margin;
  /// When set, every sampled controller is also evaluated on robust_samples plants rebuilt
  /// by its design's plant_of from parameter scales drawn by draw_scales (margins.h, seeded
  /// by `seed`); every design needs a parameter model over uncertainty.names.
  ParameterUncertainty uncertainty;
  int robust_samples = 500;
  /// Throws InputError naming the field for a fraction outside [0, 1] or a tilt outside
  /// (0, 1.5] rad (1.5 rad counts as flipped).
  void validate() const;
};

struct RateResult {
  double Ts_s = 0;  ///< 0 for the continuous design
  bool stable = false;
  std::optional<double> spectral_radius;  ///< nullopt for continuous or no discretization
  Eigen::VectorXcd poles;                 ///< z-plane (s-plane for continuous)
  std::optional<double> cost, cost_ratio, h2_norm;
  /// H2 designs, stable loops: the sampled-data L2-induced norm (upper end of the bracket
  /// of sampled_data_hinf_norm, 1e-6 relative); the continuous loop's H-infinity norm for Ts 0.
  std::optional<double> hinf_norm;
  /// simulation: the initial offset; simulation_task: the waypoint task (vehicle models only).
  std::optional<HybridMetrics> simulation, simulation_disturbed, simulation_task;
  std::optional<DelayMargin> delay_margin;  ///< sampled loops with a controller (margins.h)
  std::optional<GainMargin> gain_margin;
  std::optional<RobustStatistics> robust;      ///< with CompareOptions::uncertainty
  std::vector<TrajectoryPoint> response;       ///< undisturbed, at the lab rate (and continuous)
  std::vector<TrajectoryPoint> response_task;  ///< the task, at the lab rate (and continuous)
  std::string note;                            ///< why a value is missing (discretization failed, ...)
};

struct MethodResult {
  std::string design;
  CompareMethod method = CompareMethod::kContinuous;
  std::optional<double> Ts_max_s;  ///< emulation only; nullopt also when unbounded
  bool Ts_max_unbounded = false;   ///< no instability up to the search's Ts_max_s
  /// The method does not apply to this design (prewarp without a gain crossover): nothing
  /// is computed for it, `note` says why.
  bool skipped = false;
  std::string note;               ///< why skipped, or why Ts_max is missing
  std::vector<RateResult> rates;  ///< in CompareOptions::rates_hz order (one entry, Ts 0, for continuous)
};

/// What a design's simulation metrics are of. The names are the words of the recommendation's
/// reason and the report ("simulation of the linear plant").
enum class SimulatedPlant {
  kNone,     ///< no simulation (--no-simulate, or neither a vehicle nor a linear-simulable plant)
  kLinear,   ///< the design's linear plant from its initial offset
  kVehicle,  ///< the design's vehicle model (CompareDesign::vehicle, named in DesignSummary::vehicle)
};
inline constexpr EnumNames<SimulatedPlant, 3> kSimulatedPlantNames{{{SimulatedPlant::kNone, "none"},
                                                                    {SimulatedPlant::kLinear, "linear plant"},
                                                                    {SimulatedPlant::kVehicle, "vehicle"}}};
inline const char* to_string(SimulatedPlant p) { return enum_name(kSimulatedPlantNames, p); }

struct DesignSummary {
  std::string design;
  double continuous_cost = 0;                              ///< J of the continuous loop from x0 (x0'P x0 for LQR)
  std::optional<double> continuous_h2;                     ///< H2 norm of the continuous loop
  std::optional<double> continuous_hinf;                   ///< H-infinity norm of the continuous loop (H2 designs)
  std::optional<double> prewarp_rad_s;                     ///< the crossover used for prewarp
  SimulatedPlant simulated_plant = SimulatedPlant::kNone;  ///< what the simulation metrics are of
  std::string vehicle;                                     ///< VehicleSimulation::name for kVehicle, else empty
  std::optional<double> command_limit;                     ///< VehicleSimulation::command_limit, when it has one
};

/// A sampled method that the recommendation does not consider, and why.
struct Exclusion {
  CompareMethod method = CompareMethod::kZoh;
  std::string check;   ///< the EligibilityCheck's name
  std::string reason;  ///< its sentence, with the numbers
};

/// For one design at the lab rate: the method to fly and the numbers behind the choice.
struct Recommendation {
  std::string design;
  std::optional<CompareMethod> method;  ///< nullopt: no sampled method passes every check
  std::string criterion;                ///< "cost_ratio" or "h2_norm"
  std::string reason;                   ///< one sentence built from the numbers
  std::vector<Exclusion> excluded;      ///< in method order, the first failed check of each
};

struct Comparison {
  CompareOptions options;
  std::vector<DesignSummary> summaries;
  std::vector<MethodResult> results;
  std::vector<Recommendation> recommendations;
  /// The index of options.lab_rate_hz in options.rates_hz, which is that of the lab rate in
  /// each sampled method's `rates`. Throws InputError when the lab rate is not among the
  /// rates (compare() refuses such options, so never for its result).
  std::size_t lab_index() const;
};

/// Called after each unit of work with (done, total, what).
using CompareProgress = std::function<void(int, int, const std::string&)>;

/// Runs the comparison. Throws InputError for empty or non-positive rates, a lab rate not
/// among them, or a design whose parts do not fit; NumericalError when a continuous design
/// is not stabilizing. A discrete design that fails at one rate (no stabilizing DARE,
/// Tustin singular) is reported as not stable there, with a note.
Comparison compare(const std::vector<CompareDesign>& designs, const CompareOptions& options,
                   const CompareProgress& progress = {});

inline constexpr double kMinStableFraction = 0.99;

/// What an eligibility check sees: one sampled method of one design at the lab rate.
struct EligibilityContext {
  const Comparison& comparison;
  const DesignSummary& summary;
  const MethodResult& method;
  const RateResult& at_lab;
};

/// One condition a method must meet at the lab rate to be recommended. `failure` returns
/// the empty string when the method passes, else a sentence fragment with the numbers
/// ("diverged in the waypoint task at t = 0.41 s"). Checks run in order; the first failure
/// excludes the method.
struct EligibilityCheck {
  std::string name;
  std::function<std::string(const EligibilityContext&)> failure;
};

/// The checks recommend() uses by default, in this order:
///   "stable": the sampled loop is stable and its criterion finite;
///   "task": the waypoint task run (simulation_task) did not diverge;
///   "envelope": its max |theta| is at most options.max_tilt_rad;
///   "saturation": its saturated_s is at most options.max_saturated_fraction of the run;
///   "margins": a delay margin of at least one sample period and, with uncertainty, a
///   stable fraction of at least kMinStableFraction over the parameter draws.
/// The vehicle checks pass when there is no task run (linear plants, --no-simulation); the
/// reason sentence then says the vehicle was not checked.
std::vector<EligibilityCheck> default_eligibility_checks();

/// The recommendation rule: among the sampled methods passing every check at the lab rate,
/// the one with the smallest H2 norm (designs that report it) or cost ratio. Methods are
/// taken in the design's order (simplest first: emulations, then direct designs); a later
/// one replaces the best so far only when it is better by more than 0.1 %. With no
/// eligible method, `method` is nullopt and the reason lists each method's failure.
std::vector<Recommendation> recommend(const Comparison& c,
                                      const std::vector<EligibilityCheck>& checks = default_eligibility_checks());

/// The JSON object of `sdtk compare --json` (keys documented in docs/compare.md).
nlohmann::json to_json(const Comparison& c);

}  // namespace sdtk
