// Stage 2 of fit_motor: the solve and what its residuals say (fit_stages.h).
#include <ceres/solver.h>
#include <fmt/format.h>

#include "fit_internal.h"
#include "sdtk/identify/error.h"
#include "sdtk/identify/fit_stages.h"

namespace sdtk::identify::stages {
namespace {

ceres::Solver::Options solver_options(const FitOptions& options) {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = options.max_iterations;
  o.function_tolerance = 1e-10;
  o.parameter_tolerance = 1e-10;
  o.num_threads = 1;
  o.logging_type = options.verbose ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
  return o;
}

FitTermination termination(ceres::TerminationType type) {
  switch (type) {
    case ceres::CONVERGENCE:
    case ceres::USER_SUCCESS: return FitTermination::kConverged;
    case ceres::NO_CONVERGENCE: return FitTermination::kIterationLimit;
    case ceres::FAILURE:
    case ceres::USER_FAILURE: break;
  }
  return FitTermination::kFailure;
}

/// First lag at which the residual autocorrelation falls inside its 95 % band (1 if white).
int decorrelation_lag(const Eigen::VectorXd& r, int max_lag) {
  const Eigen::ArrayXd c = r.array() - r.mean();
  const double c0 = c.square().sum();
  const double band = detail::kZ95 / std::sqrt(static_cast<double>(r.size()));
  for (int k = 1; k < max_lag; ++k)
    if (std::abs((c.head(c.size() - k) * c.tail(c.size() - k)).sum() / c0) < band) return k;
  return max_lag;
}

ResidualStatistics residual_statistics(const Eigen::VectorXd& y, const Eigen::VectorXd& yhat, int lags) {
  ResidualStatistics s;
  const Eigen::VectorXd r = y - yhat;
  s.samples = static_cast<int>(r.size());
  s.rms = std::sqrt(r.squaredNorm() / static_cast<double>(r.size()));
  s.fit_percent = 100.0 * (1.0 - r.norm() / (y.array() - y.mean()).matrix().norm());
  const Eigen::ArrayXd c = r.array() - r.mean();
  const double c0 = c.square().sum();
  const int L = std::min<int>(lags, static_cast<int>(r.size()) - 1);
  s.autocorrelation.resize(std::max(L, 0));
  s.band95 = detail::kZ95 / std::sqrt(static_cast<double>(r.size()));
  for (int k = 1; k <= L; ++k) {
    s.autocorrelation[k - 1] = (c.head(c.size() - k) * c.tail(c.size() - k)).sum() / c0;
    if (std::abs(s.autocorrelation[k - 1]) > s.band95) ++s.outside_band;
  }
  return s;
}

}  // namespace

FitSummary solve(FitProblem& problem, const FitOptions& options) {
  const ceres::Solver::Options o = solver_options(options);
  FitSummary summary;
  ceres::Solver::Summary ceres_summary;
  problem.reweight();
  summary.solves = (problem.logs().size() > 1 || options.loss != Loss::kSquared) ? 2 : 1;
  for (int stage = 0; stage < summary.solves; ++stage) {
    if (stage > 0) problem.reweight();
    ceres::Solve(o, &problem.ceres(), &ceres_summary);
    if (stage == 0) summary.initial_cost = ceres_summary.initial_cost;
    summary.iterations += static_cast<int>(ceres_summary.iterations.size()) - 1;
    if (!std::isfinite(ceres_summary.final_cost))
      throw FitError(fmt::format("identify: the cost is not finite ({})", ceres_summary.message));
  }
  summary.final_cost = ceres_summary.final_cost;
  summary.termination = termination(ceres_summary.termination_type);
  summary.message = ceres_summary.message;
  for (const auto& p : problem.parameters()) p.estimate->value = p.value();
  return summary;
}

ResidualSummary assess_residuals(FitProblem& problem, const FitOptions& options) {
  FitResult& result = problem.report();
  const std::vector<MotorLog>& logs = problem.logs();
  result.parameters = static_cast<int>(problem.free_parameters().size());
  ResidualSummary out;
  out.block_length.assign(logs.size(), 1);
  double weighted_ssr = 0.0, ssr = 0.0, sst = 0.0;
  std::vector<double> weighted_all;
  for (std::size_t i = 0; i < logs.size(); ++i) {
    LogFit& lf = result.logs[i];
    lf.values = problem.log_values(i);
    const Eigen::VectorXd yhat = simulate_output(logs[i], problem.delta(), problem.Kf(), lf.values);
    lf.residuals = residual_statistics(logs[i].y, yhat, options.autocorrelation_lags);
    const Eigen::VectorXd r = logs[i].y - yhat;
    weighted_ssr += r.squaredNorm() / (lf.weight_scale * lf.weight_scale);
    ssr += r.squaredNorm();
    sst += (logs[i].y.array() - logs[i].y.mean()).square().sum();
    result.samples += static_cast<int>(r.size());
    for (Eigen::Index k = 0; k < r.size(); ++k) weighted_all.push_back(r[k] / lf.weight_scale);
    out.block_length[i] = 2 * decorrelation_lag(r, std::max<int>(1, static_cast<int>(r.size()) / 20));
  }
  result.rms = std::sqrt(ssr / result.samples);
  result.fit_percent = 100.0 * (1.0 - std::sqrt(ssr / sst));
  out.dof = result.samples - result.parameters;
  if (out.dof <= 0)
    throw FitError(fmt::format("identify: {} samples for {} parameters", result.samples, result.parameters));
  result.sigma = options.loss == Loss::kSquared
                     ? std::sqrt(weighted_ssr / out.dof)
                     : detail::robust_scale(Eigen::Map<Eigen::VectorXd>(weighted_all.data(), weighted_all.size()));
  return out;
}

}  // namespace sdtk::identify::stages
