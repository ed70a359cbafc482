#pragma once
// Fitting the rotor model (motor_model.h) to one or several logs with Ceres [Ceres]: the
// simulation (output) error criterion [Ljung1999], started from an equation-error (ARX least squares)
// estimate, trust region with bounds delta > 0, Kf > 0, automatic differentiation through
// the exact lag propagation, and the covariance from ceres::Covariance scaled by the
// residual variance sigma^2 = SSR / (N - p).
//
// Shared by all logs: delta (rad/s) and Kf (output per command unit). Per log: offset and
// initial state x0 (command logs) or the step times and amplitude (step logs), and the
// input delay (command logs, estimated unless fixed). With several logs the residuals of
// each log are divided by its own robust noise scale, so logs in different units weigh
// alike.
#include <Eigen/Dense>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "sdtk/identify/log.h"
#include "sdtk/model/enum_names.h"
#include "sdtk/identify/motor_model.h"

namespace sdtk::identify {

enum class Loss { kSquared, kHuber, kCauchy };
inline constexpr EnumNames<Loss, 3> kLossNames{
    {{Loss::kSquared, "squared"}, {Loss::kHuber, "huber"}, {Loss::kCauchy, "cauchy"}}};
/// "squared", "huber", "cauchy"; loss_from_string throws InputError (naming --loss) listing them.
const char* to_string(Loss loss);
Loss loss_from_string(const std::string& s);

struct FitOptions {
  Loss loss = Loss::kSquared;     ///< Huber / Cauchy for logs with spikes (scale 1.345 / 2.385 sigma)
  std::optional<double> delay_s;  ///< fixed input delay (s); unset: grid + continuous estimate
  double max_delay_s = 0.1;       ///< search range of the estimated delay, s
  int max_iterations = 200;
  /// A positive-scale parameter (delta, Kf, a step amplitude) is identifiable when the lower
  /// end of its 95 % interval is at least half its value: the log then fixes it to within a
  /// factor of two from below, which a design with the fitted model needs. That is a
  /// relative standard error max(std, std_colored) / value of at most 1 / (2 * 1.96); above
  /// it (or at its upper bound) it is reported as not identifiable.
  double max_relative_std = 0.5 / 1.959963984540054;
  /// Scaled-Jacobian singular values below this fraction of the largest make the
  /// parameters in their directions not identifiable (rank-deficient).
  double rank_tolerance = 1e-8;
  int autocorrelation_lags = 20;
  /// Ceres' own log (glog: per-iteration lines, warnings) on stderr; otherwise only its
  /// errors. glog is initialised on the first fit unless the program did it already.
  bool verbose = false;

  /// Checks each field: delay_s (when set) finite and >= 0, max_delay_s finite and > 0,
  /// max_iterations >= 1, max_relative_std finite and > 0, rank_tolerance in (0, 1),
  /// autocorrelation_lags >= 1. Throws InputError naming the first field that fails.
  void validate() const;
};

/// How the solve ended (Ceres' TerminationType, without the user callbacks sdtk does not use).
enum class FitTermination {
  kConverged,       ///< a function, gradient or parameter tolerance was reached
  kIterationLimit,  ///< max_iterations ran out first: the estimate need not be a minimum
  kFailure,         ///< Ceres stopped on a numerical failure (the message says which)
};
inline constexpr EnumNames<FitTermination, 3> kFitTerminationNames{
    {{FitTermination::kConverged, "converged"},
     {FitTermination::kIterationLimit, "iteration_limit"},
     {FitTermination::kFailure, "failure"}}};
/// "converged", "iteration_limit", "failure".
const char* to_string(FitTermination termination);

/// The solver's side of a fit, in the manner of ceres::Solver::Summary.
struct FitSummary {
  FitTermination termination = FitTermination::kFailure;
  std::string message;  ///< Ceres' message of the last solve
  int solves = 0;       ///< 1, or 2 when the weights are re-estimated (several logs, robust loss)
  int iterations = 0;   ///< Ceres' iterations over all solves
  /// Ceres' cost (1/2 sum of rho of the squared weighted residuals) before the first and
  /// after the last solve; the weights of the two solves differ, so compare within a solve.
  double initial_cost = std::numeric_limits<double>::quiet_NaN();
  double final_cost = std::numeric_limits<double>::quiet_NaN();
  double time_s = 0.0;  ///< wall time of the whole fit including the covariance
  bool converged() const { return termination == FitTermination::kConverged; }
  /// One line: solves, iterations, initial and final cost, termination, time.
  std::string brief_report() const;
};

/// One estimated quantity. `std` is from ceres::Covariance times sigma^2 (white residuals);
/// `std_colored` from the sandwich covariance over blocks of correlated residuals; the
/// interval and the identifiability test use the larger. When `identifiable` is false,
/// `reason` says why; a rank-deficient direction has no standard error (NaN).
struct Estimate {
  std::string name;
  std::string unit;
  double value = 0.0;
  double std = 0.0;
  double std_colored = 0.0;
  /// value -+ 1.96 max(std, std_colored); for a delay whose interval reaches a kink of the
  /// output in the delay (an edge crossing a sample instant), continued across it (asymmetric)
  double ci95_low = 0.0, ci95_high = 0.0;
  bool estimated = true;  ///< false: held fixed (given by the user, or absent)
  bool identifiable = true;
  std::string reason;
};

struct ResidualStatistics {
  int samples = 0;
  double rms = 0.0;                 ///< output units
  double fit_percent = 0.0;         ///< NRMSE fit, 100 (1 - |y - yhat| / |y - mean y|)
  Eigen::VectorXd autocorrelation;  ///< lags 1..L of the (unweighted) residual
  double band95 = 0.0;              ///< 1.96 / sqrt(N): whiteness band
  int outside_band = 0;             ///< lags with |rho| > band95
};

struct LogFit {
  std::string name;
  LogKind kind = LogKind::kStand;
  std::vector<Estimate> parameters;  ///< offset, x0, delay  |  amplitude, offset, step_time_i
  LogParameters values;              ///< the same as values, for simulate_output
  ResidualStatistics residuals;
  double weight_scale = 1.0;  ///< noise scale the residuals were divided by (output units)
};

struct FitResult {
  Estimate delta;  ///< rad/s
  Estimate Kf;     ///< output units per command unit (not estimated if no log determines it)
  /// Correlation of the delta and Kf estimates from the white-residual covariance (NaN
  /// unless both are estimated with a standard error): with their larger std it makes the
  /// joint covariance `covariance` of fit.json, which `compare --uncertainty` draws from.
  double delta_Kf_correlation = std::numeric_limits<double>::quiet_NaN();
  std::vector<LogFit> logs;
  double start_delta = 0.0, start_Kf = 0.0;  ///< the equation-error start
  int parameters = 0;                        ///< number estimated
  int samples = 0;
  double sigma = 0.0;        ///< residual standard deviation of the weighted residuals
  double rms = 0.0;          ///< over all logs, output units (meaningful for one unit)
  double fit_percent = 0.0;  ///< over all logs
  Loss loss = Loss::kSquared;
  FitSummary summary;  ///< how the solve ended, iterations, wall time
};

/// Fits the logs: the stages of fit_stages.h in turn (set-up, solve, residuals, uncertainty,
/// delay interval). Throws InputError for invalid options (FitOptions::validate), an empty
/// list or an invalid log (MotorLog::validate) and FitError (error.h) when the problem cannot
/// be set up or solved (non-finite cost, fewer samples than parameters).
FitResult fit_motor(const std::vector<MotorLog>& logs, const FitOptions& options = {});

/// The result as JSON: {"parameters": {"delta": E, "Kf": E}, "logs": [...], "fit": {...},
/// "start": {...}}, each E = {value, std, ci95: [low, high], identifiable, unit, ...}
/// and "covariance": {"parameters": the estimated of delta and Kf, "values", "matrix"} with
/// matrix = S R S, S = diag(max(std, std_colored)) and R the correlation above (the keys
/// are documented in docs/identify.md). NaN is written as null.
nlohmann::json to_json(const FitResult& result);

/// A readable multi-line summary of the result.
std::string summary(const FitResult& result);

}  // namespace sdtk::identify
