#pragma once
// The stages fit_motor (fit.h) runs in turn, public so that each is tested on its own:
//   1. set-up:      fit_start (each log's start and the shared medians), then FitProblem
//                   (scaled parameter blocks, residual functors, bounds, fixed delays);
//   2. solve:       solve (the staged, reweighted trust-region solve) and assess_residuals
//                   (residual statistics, sigma, the decorrelation block lengths);
//   3. uncertainty: uncertainty (rank test, white and colored covariance, identifiability,
//                   the delta-Kf correlation);
//   4. delay:       delay_intervals (a delay's 95 % interval continued across the kinks of
//                   the output in the delay).
// Each stage writes its part of the report (FitProblem::report) and returns what the next
// stage needs. Ceres stays out of this header (its glog CHECK macros would clash with a
// test framework's): the problem is held through forward declarations.
#include <Eigen/Dense>
#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include "sdtk/identify/fit.h"

namespace ceres {
class Problem;
class CostFunction;
class LossFunctionWrapper;
}  // namespace ceres

namespace sdtk::identify::stages {

/// One log's start. Command logs: the equation-error (ARX least squares) estimate over the
/// delay grid 0..max_delay_s (or at the fixed delay). Step logs: the best of a grid of
/// bandwidths times shifts of the detected step times (`steps`, s); delay_s = 0.
struct LogStart {
  double delta = 0.0;   ///< rad/s
  double gain = 0.0;    ///< output per command unit (command log) or the amplitude (step log)
  double offset = 0.0;  ///< output units
  double delay_s = 0.0;
  std::vector<double> steps;
};
/// Precondition: log.validate() passed, log has an input. Exact for a noise-free log whose
/// delay is a whole number of samples.
LogStart command_log_start(const MotorLog& log, const FitOptions& options);
/// Precondition: log.validate() passed. Throws InputError when no step is found.
LogStart step_log_start(const MotorLog& log);

/// Stage 1a: the starts of all logs and the shared values (medians over the logs).
struct FitStart {
  std::vector<LogStart> logs;
  double delta = 0.0;       ///< rad/s
  double Kf = 0.0;          ///< NaN when no log determines Kf (step logs without step_command)
  double min_step_s = 0.0;  ///< shortest sample interval over all logs (bounds delta)
};
/// Precondition: logs non-empty and each validated, options validated.
FitStart fit_start(const std::vector<MotorLog>& logs, const FitOptions& options);

/// One scalar parameter block (holding value / scale, so that the Jacobian columns are
/// comparable) with the estimate it reports to.
struct Parameter {
  double* block = nullptr;
  double scale = 1.0;
  Estimate* estimate = nullptr;
  bool positive_scale = false;         ///< tested against max_relative_std
  std::optional<double> lower, upper;  ///< bounds of the value
  double value() const { return *block * scale; }
};

struct CommandLogResidual;
struct StepLogResidual;

/// Stage 1b: the Ceres problem of the simulation-error criterion over the logs, started
/// at `start`, with the report it fills (names, units, values). Holds references to `logs`,
/// which must outlive it. Not copyable or movable (the parameters point into it).
class FitProblem {
 public:
  FitProblem(const std::vector<MotorLog>& logs, const FitStart& start, const FitOptions& options);
  ~FitProblem();
  FitProblem(const FitProblem&) = delete;
  FitProblem& operator=(const FitProblem&) = delete;

  const std::vector<MotorLog>& logs() const { return logs_; }
  ceres::Problem& ceres() { return *problem_; }
  int num_residuals() const;
  /// The result being assembled: each stage writes its part.
  FitResult& report() { return report_; }
  const FitResult& report() const { return report_; }
  /// All parameters in the problem (Kf is absent when no log determines it).
  const std::vector<Parameter>& parameters() const { return params_; }
  /// Those not held constant (a fixed delay is constant), in the problem's order.
  std::vector<const Parameter*> free_parameters();
  /// The delay block of command log `i`. Precondition: logs()[i] has an input.
  const Parameter& delay(std::size_t i) const { return log_params_[i][4]; }
  double delta() const { return delta_.value(); }
  double Kf() const { return Kf_.value(); }  ///< meaningless when report().Kf is not estimated
  /// Log i's own parameters at the current blocks (for simulate_output).
  LogParameters log_values(std::size_t i) const;
  /// Divides each log's residuals by its robust noise scale at the current parameters
  /// (written to the report's weight_scale) and sets the robust loss in those units.
  void reweight();

 private:
  Parameter add(double value, double scale, Estimate* e, bool positive_scale, std::optional<double> lower,
                std::optional<double> upper);
  Parameter add_offset(const MotorLog& log, const LogStart& s, Estimate* e);  // scaled by the output's RMS
  ceres::CostFunction* add_command_log(std::size_t i, const LogStart& s);
  ceres::CostFunction* add_step_log(std::size_t i, const LogStart& s);
  void set_bounds();

  const std::vector<MotorLog>& logs_;
  const FitOptions options_;
  FitResult report_;
  std::vector<std::unique_ptr<ceres::LossFunctionWrapper>> losses_;  // outlive the problem
  std::unique_ptr<ceres::Problem> problem_;
  std::deque<double> storage_;  // stable addresses for the parameter blocks
  std::vector<Parameter> params_;
  Parameter delta_, Kf_;
  std::vector<std::vector<Parameter>> log_params_;  // delta, Kf (or amplitude), then the log's own
  // Owned by their cost functions; they keep the weights reweight() updates.
  std::vector<CommandLogResidual*> command_costs_;
  std::vector<StepLogResidual*> step_costs_;
};

/// Stage 2a: the solve, once at the start weights, again after reweighting when the weights
/// matter (several logs or a robust loss). Writes the estimates' values. Throws FitError when
/// the cost is not finite.
FitSummary solve(FitProblem& problem, const FitOptions& options);

/// Stage 2b: what the residuals say.
struct ResidualSummary {
  int dof = 0;                    ///< samples - free parameters (> 0)
  std::vector<int> block_length;  ///< per log: twice the lag at which its residual decorrelates
};
/// Writes each log's values and residual statistics, and the overall samples, parameters,
/// rms, fit_percent and sigma (the weighted residual scale: RMS for the squared loss, the
/// robust scale otherwise). Throws FitError when dof <= 0.
ResidualSummary assess_residuals(FitProblem& problem, const FitOptions& options);

/// Stage 3: the covariance of the free parameters.
struct Uncertainty {
  std::vector<const Parameter*> free;  ///< columns of J
  Eigen::MatrixXd J;                   ///< Jacobian of the weighted residuals, columns normalized
  Eigen::VectorXd norms;               ///< the columns' norms before normalization
  std::vector<bool> rank_deficient;    ///< per free parameter
  std::vector<Eigen::Index> kept;      ///< free parameters (columns of J) in the covariance
  Eigen::MatrixXd C;                   ///< white: sigma^2 (J'J)^-1 over kept, in block units
  Eigen::MatrixXd C_colored;           ///< sandwich over blocks of correlated residuals
  bool covariance_ok = false;
  std::vector<double*> blocks;  ///< of the free parameters, for re-evaluating J
};
/// Rank test (singular values of the normalized J below rank_tolerance times the largest),
/// ceres::Covariance over the rest (the normalized QR where Ceres refuses), the colored
/// correction, and each estimate's std, interval and identifiability; the delta-Kf
/// correlation. Precondition: solve and assess_residuals ran.
Uncertainty uncertainty(FitProblem& problem, const ResidualSummary& residuals, const FitOptions& options);

/// Distance (s) from delay `tau` to the next delay (upward for dir > 0, downward otherwise)
/// at which a command edge of the log crosses a sample instant: the model output is only
/// piecewise smooth in the delay, with a kink there. Infinite when there is none (downward:
/// none above zero, the delay's lower bound).
double distance_to_kink(const MotorLog& log, double tau, int dir);

/// Stage 4: for each command log whose estimated delay's interval reaches past a kink, the
/// interval's ends on the piecewise-linear model of the residual in the delay (the other
/// parameters profiled out), written to the report's delay estimate.
void delay_intervals(FitProblem& problem, const Uncertainty& uncertainty);

}  // namespace sdtk::identify::stages
