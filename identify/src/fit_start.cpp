// Stage 1a of fit_motor: each log's start and the shared medians (fit_stages.h).
#include <fmt/format.h>

#include "fit_internal.h"
#include "sdtk/identify/fit_stages.h"
#include "sdtk/model/error.h"

namespace sdtk::identify::stages {
namespace {

using detail::mean_step;

double percentile(const Eigen::VectorXd& x, double q) {
  std::vector<double> v(x.data(), x.data() + x.size());
  const auto at = v.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), at, v.end());
  return *at;
}

/// y[k+1] = a y[k] + b v[k - d] + c by least squares (normal equations, 3 unknowns);
/// returns {a, b, c, mean squared equation error}.
Eigen::Vector4d arx_fit(const Eigen::VectorXd& y, const Eigen::VectorXd& v, int d) {
  Eigen::Matrix3d N = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  const Eigen::Index n = y.size();
  for (Eigen::Index k = d; k + 1 < n; ++k) {
    const Eigen::Vector3d phi(y[k], v[k - d], 1.0);
    N.noalias() += phi * phi.transpose();
    rhs.noalias() += phi * y[k + 1];
  }
  const Eigen::Vector3d theta = N.ldlt().solve(rhs);
  double sse = 0.0;
  for (Eigen::Index k = d; k + 1 < n; ++k) {
    const double e = y[k + 1] - theta[0] * y[k] - theta[1] * v[k - d] - theta[2];
    sse += e * e;
  }
  return {theta[0], theta[1], theta[2], sse / static_cast<double>(n - 1 - d)};
}

/// Bandwidth from the ARX pole a = exp(-delta dt), kept where the lag is visible at all.
double bandwidth_from_pole(double a, double dt) {
  return -std::log(std::clamp(a, std::exp(-5.0), std::exp(-1e-3))) / dt;
}

/// Least squares y = g * x + c; returns {g, c}.
Eigen::Vector2d gain_and_offset(const Eigen::VectorXd& x, const Eigen::VectorXd& y) {
  Eigen::MatrixXd A(x.size(), 2);
  A.col(0) = x;
  A.col(1).setOnes();
  return A.colPivHouseholderQr().solve(y);
}

/// Step times of a step log: mid-level crossings of the output with a hysteresis of a
/// quarter of the range, alternating in direction by construction.
std::vector<double> detect_steps(const MotorLog& log) {
  const double lo = percentile(log.y, 0.05), hi = percentile(log.y, 0.95);
  const double mid = 0.5 * (lo + hi), band = 0.25 * (hi - lo);
  std::vector<double> steps;
  if (!(hi > lo)) return steps;
  bool above = log.y[0] > mid;
  for (Eigen::Index k = 1; k < log.size(); ++k) {
    const bool crossed = above ? log.y[k] < mid - band : log.y[k] > mid + band;
    if (!crossed) continue;
    steps.push_back(log.t[k - 1]);
    above = !above;
  }
  return steps;
}

}  // namespace

LogStart command_log_start(const MotorLog& log, const FitOptions& o) {
  const double dt = mean_step(log);
  const int d_max =
      o.delay_s ? static_cast<int>(std::lround(*o.delay_s / dt)) : static_cast<int>(std::floor(o.max_delay_s / dt));
  const int d_min = o.delay_s ? d_max : 0;
  Eigen::Vector4d best = arx_fit(log.y, log.u, d_min);
  int best_d = d_min;
  for (int d = d_min + 1; d <= std::min<int>(d_max, static_cast<int>(log.size()) / 2); ++d) {
    const Eigen::Vector4d fit = arx_fit(log.y, log.u, d);
    if (fit[3] < best[3]) best = fit, best_d = d;
  }
  LogStart s;
  s.delta = bandwidth_from_pole(best[0], dt);
  s.delay_s = o.delay_s ? *o.delay_s : best_d * dt;
  const Eigen::Vector2d g = gain_and_offset(simulate_lag(log.t, log.u, s.delta, log.u[0], s.delay_s), log.y);
  s.gain = g[0];
  s.offset = g[1];
  return s;
}

LogStart step_log_start(const MotorLog& log) {
  LogStart s;
  s.steps = detect_steps(log);
  if (s.steps.empty())
    throw InputError(fmt::format("{}: no step found in the output of the step log (lines {}-{})", log.name,
                                 log.first_line, log.last_line));
  // The ARX pole is of no use here (the output barely moves between the two or three
  // samples of a fast step), and the step time trades against the bandwidth with a local
  // minimum per sample, so the start is the best of a grid: bandwidths from 10 / log length
  // to 2 / sample period (logarithmic) times shifts of the detected step times by -2 to
  // +0.5 sample periods, with size and offset solved for each.
  const std::vector<double> detected = s.steps;
  const double dt = mean_step(log), T = log.t[log.size() - 1] - log.t[0];
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector2d g = Eigen::Vector2d::Zero();
  LogParameters unit;
  for (int shift = -8; shift <= 2; ++shift) {
    unit.step_times_s = detected;
    for (double& t : unit.step_times_s) t = std::max(log.t[0], t + 0.25 * shift * dt);
    for (int i = 0; i < 40; ++i) {
      const double delta = (10.0 / T) * std::pow((2.0 / dt) / (10.0 / T), i / 39.0);
      const Eigen::VectorXd x = simulate_output(log, delta, 1.0, unit);
      const Eigen::Vector2d gi = gain_and_offset(x, log.y);
      const double sse = (log.y - gi[0] * x - Eigen::VectorXd::Constant(log.size(), gi[1])).squaredNorm();
      if (sse < best) best = sse, g = gi, s.delta = delta, s.steps = unit.step_times_s;
    }
  }
  s.delay_s = 0.0;
  s.gain = g[0];
  s.offset = g[1];
  return s;
}

FitStart fit_start(const std::vector<MotorLog>& logs, const FitOptions& options) {
  FitStart start;
  std::vector<double> deltas, gains;
  start.min_step_s = std::numeric_limits<double>::infinity();
  for (const auto& log : logs) {
    start.logs.push_back(log.spec.has_input() ? command_log_start(log, options) : step_log_start(log));
    deltas.push_back(start.logs.back().delta);
    if (log.spec.has_input()) gains.push_back(start.logs.back().gain);
    else if (log.spec.step_command) gains.push_back(start.logs.back().gain / *log.spec.step_command);
    start.min_step_s = std::min(start.min_step_s, (log.t.tail(log.size() - 1) - log.t.head(log.size() - 1)).minCoeff());
  }
  start.delta = detail::median(deltas);
  start.Kf = gains.empty() ? detail::kNaN : detail::median(gains);
  return start;
}

}  // namespace sdtk::identify::stages
