#include "sdtk/identify/fit.h"

#include <algorithm>
#include <array>
#include <ceres/ceres.h>
#include <chrono>
#include <cmath>
#include <deque>
#include <fmt/format.h>
#include <glog/logging.h>
#include <limits>
#include <mutex>

#include "lag_propagation.h"
#include "sdtk/identify/error.h"
#include "sdtk/model/error.h"

namespace sdtk::identify {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kZ95 = 1.959963984540054;

double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double percentile(const Eigen::VectorXd& x, double q) {
  std::vector<double> v(x.data(), x.data() + x.size());
  const auto at = v.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), at, v.end());
  return *at;
}

/// 1.4826 median |r - median r|: the noise scale, insensitive to spikes.
double robust_scale(const Eigen::VectorXd& r) {
  const double m = median(std::vector<double>(r.data(), r.data() + r.size()));
  std::vector<double> dev(r.size());
  for (Eigen::Index i = 0; i < r.size(); ++i) dev[i] = std::abs(r[i] - m);
  return 1.4826 * median(dev);
}

double mean_step(const MotorLog& log) { return (log.t[log.size() - 1] - log.t[0]) / static_cast<double>(log.size() - 1); }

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

struct LogStart {
  double delta, gain, offset, delay_s;
  std::vector<double> steps;
};

LogStart command_log_start(const MotorLog& log, const FitOptions& o) {
  const double dt = mean_step(log);
  const int d_max = o.delay_s ? static_cast<int>(std::lround(*o.delay_s / dt))
                              : static_cast<int>(std::floor(o.max_delay_s / dt));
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

// The parameter blocks hold value / scale (scales of the order of each parameter) so that
// the Jacobian columns are comparable: Kf of a flight log is ~1e-4 per command unit, the
// command ~1e4, and unscaled the covariance would be decided by that ratio.

/// Simulation-error residuals of a command log: blocks delta, Kf, offset, x0, delay.
struct CommandLogResidual {
  const MotorLog* log;
  double inv_scale;                 ///< 1 / the log's noise scale
  std::array<double, 5> scale;      ///< of the blocks
  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    const T delta = p[0][0] * scale[0];
    const T Kf = p[1][0] * scale[1];
    const T offset = p[2][0] * scale[2];
    const T x0 = p[3][0] * scale[3];
    const T delay = p[4][0] * scale[4];
    const double* t = log->t.data();
    const double* u = log->u.data();
    const double* y = log->y.data();
    const int n = static_cast<int>(log->size());
    detail::propagate_lag(
        t, n, delta, x0, T(u[0]), n - 1, [&](int i) { return delay + t[i + 1]; },
        [&](int i) { return T(u[i + 1]); }, [&](int k, const T& x) { r[k] = (Kf * x + offset - y[k]) * inv_scale; });
    return true;
  }
};

/// Step log: blocks delta, gain (Kf, times command_change, or the amplitude), offset, step times.
struct StepLogResidual {
  const MotorLog* log;
  double inv_scale;
  double command_change;  ///< 1 when the gain block is the amplitude itself
  std::vector<double> scale;
  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    const T delta = p[0][0] * scale[0];
    const T amplitude = p[1][0] * (scale[1] * command_change);
    const T offset = p[2][0] * scale[2];
    const double* y = log->y.data();
    const int n = static_cast<int>(log->size());
    detail::propagate_lag(
        log->t.data(), n, delta, T(0.0), T(0.0), static_cast<int>(scale.size()) - 3,
        [&](int i) { return p[3 + i][0] * scale[3 + i]; }, [&](int i) { return T(i % 2 == 0 ? 1.0 : 0.0); },
        [&](int k, const T& x) { r[k] = (amplitude * x + offset - y[k]) * inv_scale; });
    return true;
  }
};

constexpr int kStride = 8;

/// Distance from delay `tau` to the next delay (upward for dir > 0, downward otherwise) at
/// which a command edge of the log crosses a sample instant: the model output is only
/// piecewise smooth in the delay, with a kink there. Infinite when there is none (downward:
/// none above zero, the delay's lower bound).
double distance_to_kink(const MotorLog& log, double tau, int dir) {
  const double* t = log.t.data();
  const Eigen::Index n = log.size();
  const double tol = 1e-9 * mean_step(log);
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index m = 0; m + 1 < n; ++m) {
    if (log.u[m + 1] == log.u[m]) continue;  // no edge: the held command does not change
    const double p = t[m + 1] + tau;
    if (dir > 0) {
      const double* j = std::upper_bound(t, t + n, p + tol);
      if (j != t + n) best = std::min(best, *j - p);
    } else {
      const double* j = std::lower_bound(t, t + n, p - tol);
      if (j != t && tau - (p - *(j - 1)) > tol) best = std::min(best, p - *(j - 1));
    }
  }
  return best;
}

Estimate named(std::string name, std::string unit, double value = kNaN) {
  Estimate e;
  e.name = std::move(name);
  e.unit = std::move(unit);
  e.value = value;
  return e;
}

/// One scalar parameter block (holding value / scale) with its report metadata.
struct Parameter {
  double* block;
  double scale;
  Estimate* estimate;
  bool positive_scale;  ///< tested against max_relative_std
  std::optional<double> lower, upper;  ///< bounds of the value
  double value() const { return *block * scale; }
};

/// First lag at which the residual autocorrelation falls inside its 95 % band (1 if white).
int decorrelation_lag(const Eigen::VectorXd& r, int max_lag) {
  const Eigen::ArrayXd c = r.array() - r.mean();
  const double c0 = c.square().sum();
  const double band = kZ95 / std::sqrt(static_cast<double>(r.size()));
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
  s.band95 = kZ95 / std::sqrt(static_cast<double>(r.size()));
  for (int k = 1; k <= L; ++k) {
    s.autocorrelation[k - 1] = (c.head(c.size() - k) * c.tail(c.size() - k)).sum() / c0;
    if (std::abs(s.autocorrelation[k - 1]) > s.band95) ++s.outside_band;
  }
  return s;
}

/// Ceres logs through glog, which prints "WARNING: Logging before InitGoogleLogging() is
/// written to STDERR" before the first message of a program that never initialised it.
/// Initialise it once, to stderr only (no log files in /tmp), quiet below ERROR unless
/// `verbose`; a host program that initialised glog itself keeps its own settings.
void configure_solver_logging(bool verbose) {
  static std::once_flag once;
  static bool owned = false;
  std::call_once(once, [] {
    if (google::IsGoogleLoggingInitialized()) return;
    FLAGS_logtostderr = true;
    google::InitGoogleLogging("sdtk");
    owned = true;
  });
  if (!owned) return;
  FLAGS_minloglevel = verbose ? google::GLOG_INFO : google::GLOG_ERROR;
  FLAGS_v = verbose ? 1 : 0;  // Ceres' per-iteration lines are VLOG(1)
}

}  // namespace

const char* to_string(Loss loss) {
  switch (loss) {
    case Loss::kSquared: return "squared";
    case Loss::kHuber: return "huber";
    case Loss::kCauchy: return "cauchy";
  }
  return "?";
}

Loss loss_from_string(const std::string& s) {
  if (s == "squared") return Loss::kSquared;
  if (s == "huber") return Loss::kHuber;
  if (s == "cauchy") return Loss::kCauchy;
  throw InputError(fmt::format("--loss '{}' is not one of squared, huber, cauchy", s));
}

FitResult fit_motor(const std::vector<MotorLog>& logs, const FitOptions& options) {
  const auto clock_start = std::chrono::steady_clock::now();
  configure_solver_logging(options.verbose);
  if (logs.empty()) throw InputError("identify: no log given");
  if (options.delay_s && !(*options.delay_s >= 0.0))
    throw InputError(fmt::format("identify: delay {} s must be >= 0", *options.delay_s));
  for (const auto& log : logs) log.validate();

  // Starts: each log's equation-error estimate; the shared values are their medians.
  std::vector<LogStart> starts;
  std::vector<double> deltas, gains;
  bool kf_determined = false;
  double dt_min = std::numeric_limits<double>::infinity();
  for (const auto& log : logs) {
    starts.push_back(log.spec.has_input() ? command_log_start(log, options) : step_log_start(log));
    deltas.push_back(starts.back().delta);
    if (log.spec.has_input()) {
      gains.push_back(starts.back().gain);
      kf_determined = true;
    } else if (log.spec.step_command) {
      gains.push_back(starts.back().gain / *log.spec.step_command);
      kf_determined = true;
    }
    dt_min = std::min(dt_min, (log.t.tail(log.size() - 1) - log.t.head(log.size() - 1)).minCoeff());
  }

  FitResult result;
  result.loss = options.loss;
  result.start_delta = median(deltas);
  result.start_Kf = kf_determined ? median(gains) : kNaN;
  result.delta = named("delta", "rad/s", result.start_delta);
  result.Kf = named("Kf", "", kf_determined ? std::max(std::abs(result.start_Kf), 1e-300) : kNaN);
  const LogSpec& first_spec = logs.front().spec;
  result.Kf.unit = first_spec.output_unit + " per " + first_spec.input_unit;
  if (!kf_determined) {
    result.Kf.estimated = false;
    result.Kf.identifiable = false;
    result.Kf.reason = "no log determines Kf: step logs without a known command change (step_command)";
  }

  std::vector<std::unique_ptr<ceres::LossFunctionWrapper>> losses;  // outlives the problem
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  std::deque<double> storage;  // stable addresses for the parameter blocks
  std::vector<Parameter> params;
  auto add = [&](double value, double scale, Estimate* e, bool positive_scale, std::optional<double> lo,
                 std::optional<double> hi) {
    scale = std::abs(scale) > 0 && std::isfinite(scale) ? std::abs(scale) : 1.0;
    storage.push_back(value / scale);
    params.push_back({&storage.back(), scale, e, positive_scale, lo, hi});
    return params.back();
  };
  const Parameter delta = add(result.delta.value, result.delta.value, &result.delta, true, 1e-6, 100.0 / dt_min);
  const Parameter Kf = add(result.Kf.value, result.Kf.value, &result.Kf, true, 1e-12 * std::abs(result.Kf.value),
                           std::nullopt);

  result.logs.resize(logs.size());
  std::vector<std::vector<Parameter>> log_params(logs.size());
  // The functors, owned by their cost functions, keep the weights that set_weights updates.
  std::vector<CommandLogResidual*> command_costs(logs.size(), nullptr);
  std::vector<StepLogResidual*> step_costs(logs.size(), nullptr);
  for (std::size_t i = 0; i < logs.size(); ++i) {
    const MotorLog& log = logs[i];
    LogFit& lf = result.logs[i];
    lf.name = log.name;
    lf.kind = log.spec.kind;
    const LogStart& s = starts[i];
    const std::string& out_unit = log.spec.output_unit;
    const double y_scale = std::sqrt((log.y.array() - log.y.mean()).square().mean());
    const double dt = mean_step(log);
    std::vector<Parameter>& b = log_params[i];
    b = {delta, Kf};
    ceres::CostFunction* cost = nullptr;
    if (log.spec.has_input()) {
      lf.parameters = {named("offset", out_unit), named("x0", log.spec.input_unit), named("delay", "s")};
      const double u_scale = std::max(log.u.cwiseAbs().maxCoeff(), 1e-300);
      b.push_back(add(s.offset, y_scale, &lf.parameters[0], false, std::nullopt, std::nullopt));
      // Kf x + offset matches the start when x0 = u[0] (the log starts at rest)
      b.push_back(add(log.u[0], u_scale, &lf.parameters[1], false, std::nullopt, std::nullopt));
      b.push_back(add(s.delay_s, dt, &lf.parameters[2], false, 0.0,
                      options.delay_s ? std::nullopt : std::optional(options.max_delay_s)));
      command_costs[i] = new CommandLogResidual{&log, 1.0, {}};
      for (int k = 0; k < 5; ++k) command_costs[i]->scale[k] = b[k].scale;
      auto* c = new ceres::DynamicAutoDiffCostFunction<CommandLogResidual, kStride>(command_costs[i]);
      for (int k = 0; k < 5; ++k) c->AddParameterBlock(1);
      c->SetNumResiduals(static_cast<int>(log.size()));
      cost = c;
    } else {
      const bool known_command = log.spec.step_command.has_value();
      lf.parameters.reserve(2 + s.steps.size());
      if (!known_command) {
        lf.parameters.push_back(named("amplitude", out_unit));
        b[1] = add(s.gain, s.gain, &lf.parameters.back(), true, std::nullopt, std::nullopt);
      }
      lf.parameters.push_back(named("offset", out_unit));
      b.push_back(add(s.offset, y_scale, &lf.parameters.back(), false, std::nullopt, std::nullopt));
      for (std::size_t j = 0; j < s.steps.size(); ++j) {
        lf.parameters.push_back(named(fmt::format("step_time_{}", j + 1), "s"));
        b.push_back(add(s.steps[j], dt, &lf.parameters.back(), false, log.t[0], log.t[log.size() - 1]));
      }
      step_costs[i] = new StepLogResidual{&log, 1.0, known_command ? *log.spec.step_command : 1.0, {}};
      for (const auto& q : b) step_costs[i]->scale.push_back(q.scale);
      auto* c = new ceres::DynamicAutoDiffCostFunction<StepLogResidual, kStride>(step_costs[i]);
      for (std::size_t k = 0; k < b.size(); ++k) c->AddParameterBlock(1);
      c->SetNumResiduals(static_cast<int>(log.size()));
      cost = c;
    }
    losses.push_back(std::make_unique<ceres::LossFunctionWrapper>(nullptr, ceres::TAKE_OWNERSHIP));
    std::vector<double*> blocks;
    for (const auto& q : b) blocks.push_back(q.block);
    problem.AddResidualBlock(cost, losses.back().get(), blocks);
  }
  // Kf is absent from the problem when only step logs without a known command are fitted.
  std::erase_if(params, [&](const Parameter& p) {
    if (problem.HasParameterBlock(p.block)) return false;
    p.estimate->estimated = false;
    return true;
  });
  for (const auto& p : params) {
    if (p.lower) problem.SetParameterLowerBound(p.block, 0, *p.lower / p.scale);
    if (p.upper) problem.SetParameterUpperBound(p.block, 0, *p.upper / p.scale);
  }
  if (options.delay_s)
    for (std::size_t i = 0; i < logs.size(); ++i)
      if (logs[i].spec.has_input()) problem.SetParameterBlockConstant(log_params[i][4].block);

  auto log_values = [&](std::size_t i) {
    LogParameters v;
    const auto& b = log_params[i];
    if (logs[i].spec.has_input()) {
      v.offset = b[2].value();
      v.x0 = b[3].value();
      v.delay_s = b[4].value();
    } else {
      v.amplitude = b[1].value() * (logs[i].spec.step_command ? *logs[i].spec.step_command : 1.0);
      v.offset = b[2].value();
      for (std::size_t j = 3; j < b.size(); ++j) v.step_times_s.push_back(b[j].value());
    }
    return v;
  };
  // Each log's residuals are divided by its robust noise scale, and the robust loss works
  // in those units; the scales are taken at the start, then again after a first solve
  // when they matter (several logs, or a robust loss).
  auto set_weights = [&]() {
    for (std::size_t i = 0; i < logs.size(); ++i) {
      const Eigen::VectorXd r = logs[i].y - simulate_output(logs[i], delta.value(), Kf.value(), log_values(i));
      double scale = robust_scale(r);
      if (!(scale > 0.0)) scale = std::max(std::sqrt(r.squaredNorm() / r.size()), 1e-300);
      result.logs[i].weight_scale = scale;
      if (command_costs[i]) command_costs[i]->inv_scale = 1.0 / scale;
      if (step_costs[i]) step_costs[i]->inv_scale = 1.0 / scale;
      ceres::LossFunction* loss = nullptr;
      if (options.loss == Loss::kHuber) loss = new ceres::HuberLoss(1.345);
      if (options.loss == Loss::kCauchy) loss = new ceres::CauchyLoss(2.385);
      losses[i]->Reset(loss, ceres::TAKE_OWNERSHIP);
    }
  };

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = 1e-10;
  solver_options.parameter_tolerance = 1e-10;
  solver_options.num_threads = 1;
  solver_options.logging_type = options.verbose ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
  ceres::Solver::Summary summary;
  set_weights();
  const int stages = (logs.size() > 1 || options.loss != Loss::kSquared) ? 2 : 1;
  for (int stage = 0; stage < stages; ++stage) {
    if (stage > 0) set_weights();
    ceres::Solve(solver_options, &problem, &summary);
    result.iterations += static_cast<int>(summary.iterations.size()) - 1;
    if (!std::isfinite(summary.final_cost))
      throw FitError(fmt::format("identify: the cost is not finite ({})", summary.message));
  }
  result.converged = summary.termination_type == ceres::CONVERGENCE;
  result.termination = summary.message;

  // Residual statistics, unweighted per log and weighted overall.
  std::vector<const Parameter*> free_params;
  for (const auto& p : params)
    if (!problem.IsParameterBlockConstant(p.block)) free_params.push_back(&p);
  result.parameters = static_cast<int>(free_params.size());
  double weighted_ssr = 0.0, ssr = 0.0, sst = 0.0;
  std::vector<double> weighted_all;
  std::vector<int> block_length(logs.size(), 1);
  for (std::size_t i = 0; i < logs.size(); ++i) {
    LogFit& lf = result.logs[i];
    lf.values = log_values(i);
    const Eigen::VectorXd yhat = simulate_output(logs[i], delta.value(), Kf.value(), lf.values);
    lf.residuals = residual_statistics(logs[i].y, yhat, options.autocorrelation_lags);
    const Eigen::VectorXd r = logs[i].y - yhat;
    weighted_ssr += r.squaredNorm() / (lf.weight_scale * lf.weight_scale);
    ssr += r.squaredNorm();
    sst += (logs[i].y.array() - logs[i].y.mean()).square().sum();
    result.samples += static_cast<int>(r.size());
    for (Eigen::Index k = 0; k < r.size(); ++k) weighted_all.push_back(r[k] / lf.weight_scale);
    block_length[i] = 2 * decorrelation_lag(r, std::max<int>(1, static_cast<int>(r.size()) / 20));
  }
  result.rms = std::sqrt(ssr / result.samples);
  result.fit_percent = 100.0 * (1.0 - std::sqrt(ssr / sst));
  const int dof = result.samples - result.parameters;
  if (dof <= 0) throw FitError(fmt::format("identify: {} samples for {} parameters", result.samples, result.parameters));
  result.sigma = options.loss == Loss::kSquared
                     ? std::sqrt(weighted_ssr / dof)
                     : robust_scale(Eigen::Map<Eigen::VectorXd>(weighted_all.data(), weighted_all.size()));

  for (auto& p : params) p.estimate->value = p.value();

  // Rank test on the column-normalized Jacobian: directions it cannot see are reported as
  // not identifiable and held fixed while ceres::Covariance computes the rest.
  ceres::Problem::EvaluateOptions eval;
  for (const auto* p : free_params) eval.parameter_blocks.push_back(p->block);
  ceres::CRSMatrix crs;
  std::vector<double> residuals;
  problem.Evaluate(eval, nullptr, &residuals, nullptr, &crs);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) J(r, crs.cols[k]) = crs.values[k];
  const Eigen::Index p_free = J.cols();
  std::vector<bool> rank_deficient(p_free, false);
  Eigen::VectorXd norms = J.colwise().norm().transpose();
  if (p_free > 0) {
    for (Eigen::Index j = 0; j < p_free; ++j) J.col(j) /= norms[j] > 0 ? norms[j] : 1.0;
    const Eigen::MatrixXd R = Eigen::HouseholderQR<Eigen::MatrixXd>(J).matrixQR().topRows(p_free)
                                  .triangularView<Eigen::Upper>();
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(R, Eigen::ComputeFullV);
    const Eigen::VectorXd& sv = svd.singularValues();
    for (Eigen::Index q = 0; q < p_free; ++q)
      if (norms[q] == 0) rank_deficient[q] = true;
    for (Eigen::Index j = 0; j < sv.size(); ++j) {
      if (sv[j] > options.rank_tolerance * sv[0]) continue;
      for (Eigen::Index q = 0; q < p_free; ++q)
        if (std::abs(svd.matrixV()(q, j)) > 0.1) rank_deficient[q] = true;
    }
  }
  std::vector<const double*> covariance_blocks;
  std::vector<Eigen::Index> kept;  // columns of J in covariance_blocks
  for (Eigen::Index q = 0; q < p_free; ++q) {
    if (rank_deficient[q]) {
      problem.SetParameterBlockConstant(free_params[q]->block);
    } else {
      covariance_blocks.push_back(free_params[q]->block);
      kept.push_back(q);
    }
  }
  Eigen::MatrixXd C, C_colored;
  bool covariance_ok = false;
  if (!covariance_blocks.empty()) {
    ceres::Covariance::Options copt;
    copt.num_threads = 1;
    ceres::Covariance covariance(copt);
    std::vector<std::pair<const double*, const double*>> pairs;
    for (std::size_t a = 0; a < covariance_blocks.size(); ++a)
      for (std::size_t c = a; c < covariance_blocks.size(); ++c)
        pairs.emplace_back(covariance_blocks[a], covariance_blocks[c]);
    covariance_ok = covariance.Compute(pairs, &problem);
    if (covariance_ok) {
      C.resize(covariance_blocks.size(), covariance_blocks.size());
      covariance_ok = covariance.GetCovarianceMatrix(covariance_blocks, C.data());
      C *= result.sigma * result.sigma;
    }
    // Colored residuals: the sandwich (J'J)^-1 M (J'J)^-1 with M summed over blocks of
    // `block_length` samples (twice the lag at which the residual decorrelates), which
    // reduces to sigma^2 (J'J)^-1 for white residuals.
    const Eigen::Index m = static_cast<Eigen::Index>(kept.size());
    Eigen::MatrixXd Jk(J.rows(), m);
    for (Eigen::Index c = 0; c < m; ++c) Jk.col(c) = J.col(kept[c]);
    const Eigen::MatrixXd Rk = Eigen::HouseholderQR<Eigen::MatrixXd>(Jk).matrixQR().topRows(m)
                                   .triangularView<Eigen::Upper>();
    const Eigen::MatrixXd Rinv = Rk.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(m, m));
    Eigen::MatrixXd meat = Eigen::MatrixXd::Zero(m, m);
    const Eigen::Map<const Eigen::VectorXd> rw(residuals.data(), residuals.size());
    Eigen::Index row = 0;
    for (std::size_t i = 0; i < logs.size(); ++i) {
      const Eigen::Index n = logs[i].size(), B = block_length[i];
      for (Eigen::Index first = 0; first < n; first += B) {
        const Eigen::Index len = std::min(B, n - first);
        const Eigen::VectorXd score = Jk.middleRows(row + first, len).transpose() * rw.segment(row + first, len);
        meat.noalias() += score * score.transpose();
      }
      row += n;
    }
    if (!covariance_ok) {
      // Ceres' rank test works on the unscaled Jacobian and refuses columns that are merely
      // small (a lag far faster than the sampling); the normalized QR gives the same
      // sigma^2 (J'J)^-1, and the relative-error test below then flags the weak parameter.
      C = Rinv * Rinv.transpose() * (result.sigma * result.sigma);
      for (Eigen::Index c = 0; c < m; ++c)
        for (Eigen::Index d = 0; d < m; ++d) C(c, d) /= norms[kept[c]] * norms[kept[d]];
      covariance_ok = true;
    }
    const double dof_correction = static_cast<double>(result.samples) / dof;
    C_colored = Rinv * Rinv.transpose() * meat * Rinv * Rinv.transpose() * dof_correction;
    for (Eigen::Index c = 0; c < m; ++c)  // back from normalized columns to the blocks
      for (Eigen::Index d = 0; d < m; ++d) C_colored(c, d) /= norms[kept[c]] * norms[kept[d]];
  }
  for (Eigen::Index q = 0; q < p_free; ++q)
    if (rank_deficient[q]) problem.SetParameterBlockVariable(free_params[q]->block);

  for (auto& p : params) {
    Estimate& e = *p.estimate;
    if (!e.estimated) {  // absent from the problem
      e.std = e.std_colored = e.ci95_low = e.ci95_high = kNaN;
      continue;
    }
    const auto free_it = std::find(free_params.begin(), free_params.end(), &p);
    if (free_it == free_params.end()) {
      e.estimated = false;
      e.std = e.std_colored = 0.0;
      e.ci95_low = e.ci95_high = e.value;
      continue;
    }
    const Eigen::Index q = free_it - free_params.begin();
    if (rank_deficient[q] || !covariance_ok) {
      e.identifiable = false;
      e.std = e.std_colored = e.ci95_low = e.ci95_high = kNaN;
      e.reason = covariance_ok ? "rank-deficient Jacobian: the log does not determine it"
                               : "the covariance could not be computed (rank-deficient problem)";
      continue;
    }
    const Eigen::Index j = std::find(kept.begin(), kept.end(), q) - kept.begin();
    e.std = p.scale * std::sqrt(std::max(C(j, j), 0.0));
    e.std_colored = p.scale * std::sqrt(std::max(C_colored(j, j), 0.0));
    const double half = kZ95 * std::max(e.std, e.std_colored);
    e.ci95_low = e.value - half;
    e.ci95_high = e.value + half;
    const double relative = std::max(e.std, e.std_colored) / std::abs(e.value);
    const double tol = 1e-6 * std::max(1.0, std::abs(e.value));
    if (p.positive_scale && relative > options.max_relative_std) {
      e.identifiable = false;
      e.reason = fmt::format("relative standard error {:.3g} exceeds {:.3g}", relative, options.max_relative_std);
    } else if (p.positive_scale && p.upper && e.value > *p.upper - tol) {
      e.identifiable = false;
      e.reason = "at its upper bound: the log does not resolve it";
    }
  }
  // The delta-Kf correlation of the white-residual covariance (scale-free: the blocks' scales cancel).
  const auto kept_column = [&](const Estimate* e) -> std::optional<Eigen::Index> {
    for (std::size_t c = 0; c < kept.size(); ++c)
      if (free_params[kept[c]]->estimate == e) return static_cast<Eigen::Index>(c);
    return std::nullopt;
  };
  if (const auto jd = kept_column(&result.delta), jk = kept_column(&result.Kf); covariance_ok && jd && jk)
    result.delta_Kf_correlation = C(*jd, *jk) / std::sqrt(C(*jd, *jd) * C(*jk, *jk));
  // The delay's interval across kinks. The output is piecewise smooth in the delay: a
  // command edge that crosses a sample instant switches that sample's sensitivity on or off,
  // so the Jacobian at the estimate describes the cost only up to the nearest such delay.
  // When the interval reaches past it, each end is found on the piecewise-linear model of
  // the residual (the Jacobian recomputed beyond every kink it crosses), with the other
  // parameters profiled out (projected away) as in the covariance: the end is where the
  // projected residual change |P (r(tau) - r(tau_hat))| reaches the length that gives the
  // linearized half-width at the estimate. Without this a true delay just past a whole number
  // of samples was covered by 90 % of the 95 % intervals (PRBS, 1000 seeds, 10.3 ms at 100 Hz).
  for (std::size_t i = 0; i < logs.size() && covariance_ok; ++i) {
    if (!logs[i].spec.has_input()) continue;
    const Parameter& d = log_params[i][4];
    Estimate& e = result.logs[i].parameters[2];
    const auto fq = std::find_if(free_params.begin(), free_params.end(), [&](const Parameter* p) { return p->block == d.block; });
    if (fq == free_params.end() || !e.identifiable || !(e.std > 0.0)) continue;
    const Eigen::Index q = fq - free_params.begin();
    const double tau_hat = d.value(), half = e.ci95_high - tau_hat;
    const double dist_up = distance_to_kink(logs[i], tau_hat, 1), dist_down = distance_to_kink(logs[i], tau_hat, -1);
    if (!(dist_up < half) && !(dist_down < half)) continue;
    // projector onto the complement of the other kept parameters' columns
    std::vector<Eigen::Index> others;
    for (Eigen::Index c : kept)
      if (c != q) others.push_back(c);
    Eigen::MatrixXd X(J.rows(), static_cast<Eigen::Index>(others.size()));
    for (Eigen::Index c = 0; c < X.cols(); ++c) X.col(c) = J.col(others[c]);
    const Eigen::HouseholderQR<Eigen::MatrixXd> qrX(X);
    const Eigen::MatrixXd Q = qrX.householderQ() * Eigen::MatrixXd::Identity(X.rows(), X.cols());
    auto project = [&](Eigen::VectorXd v) {
      if (Q.cols() > 0) v -= Q * (Q.transpose() * v);
      return v;
    };
    // d residual / d delay (s) at a delay, from Ceres' own evaluation
    auto delay_column = [&](double tau) {
      const double saved = *d.block;
      *d.block = tau / d.scale;
      ceres::CRSMatrix jac;
      problem.Evaluate(eval, nullptr, nullptr, nullptr, &jac);
      *d.block = saved;
      Eigen::VectorXd col = Eigen::VectorXd::Zero(jac.num_rows);
      for (int r = 0; r < jac.num_rows; ++r)
        for (int k = jac.rows[r]; k < jac.rows[r + 1]; ++k)
          if (jac.cols[k] == q) col[r] = jac.values[k] / d.scale;
      return col;
    };
    const Eigen::VectorXd j_hat = project(J.col(q) * (norms[q] / d.scale));
    const double target = half * j_hat.norm();
    const double eps = 1e-6 * mean_step(logs[i]);
    for (const int dir : {1, -1}) {
      double tau = tau_hat, dist = dir > 0 ? dist_up : dist_down;
      if (!(dist < half)) continue;
      Eigen::VectorXd v = Eigen::VectorXd::Zero(J.rows()), j = j_hat;
      double end = dir > 0 ? std::numeric_limits<double>::infinity() : -std::numeric_limits<double>::infinity();
      for (int crossing = 0; crossing <= 16; ++crossing) {
        const double jj = j.squaredNorm(), vj = v.dot(j), vv = v.squaredNorm();
        if (jj > 0.0) {
          const double b = (-vj + std::sqrt(std::max(vj * vj - jj * (vv - target * target), 0.0))) / jj;
          if (b <= dist || crossing == 16) {
            end = tau + dir * b;
            break;
          }
        }
        if (!std::isfinite(dist)) break;  // no information beyond: the interval is unbounded
        v += j * dist;
        tau += dir * dist;
        j = project(delay_column(tau + dir * eps));
        dist = distance_to_kink(logs[i], tau, dir);
      }
      (dir > 0 ? e.ci95_high : e.ci95_low) = end;
    }
  }
  result.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - clock_start).count();
  return result;
}

namespace {

nlohmann::json number_or_null(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

nlohmann::json estimate_json(const Estimate& e) {
  nlohmann::json j = {{"value", number_or_null(e.value)},
                      {"std", number_or_null(e.std)},
                      {"std_colored", number_or_null(e.std_colored)},
                      {"ci95", {number_or_null(e.ci95_low), number_or_null(e.ci95_high)}},
                      {"identifiable", e.identifiable},
                      {"estimated", e.estimated},
                      {"unit", e.unit}};
  if (!e.reason.empty()) j["reason"] = e.reason;
  return j;
}

nlohmann::json residuals_json(const ResidualStatistics& s) {
  return {{"samples", s.samples},
          {"rms", s.rms},
          {"fit_percent", s.fit_percent},
          {"autocorrelation", std::vector<double>(s.autocorrelation.data(), s.autocorrelation.data() + s.autocorrelation.size())},
          {"autocorrelation_band95", s.band95},
          {"autocorrelation_outside_band", s.outside_band},
          {"white", s.outside_band <= std::max<int>(1, static_cast<int>(0.05 * s.autocorrelation.size()))}};
}

std::string estimate_line(const Estimate& e) {
  if (!std::isfinite(e.value)) return fmt::format("  {:<12} not estimated: {}\n", e.name, e.reason);
  std::string line = fmt::format("  {:<12} {:>12.6g} {}", e.name, e.value, e.unit);
  if (!e.estimated) return line + " (fixed)\n";
  if (!std::isfinite(e.std)) return line + fmt::format("   NOT IDENTIFIABLE: {}\n", e.reason);
  line += fmt::format("   std {:.3g} (colored {:.3g})   95% [{:.6g}, {:.6g}]", e.std, e.std_colored, e.ci95_low,
                      e.ci95_high);
  if (!e.identifiable) line += fmt::format("   NOT IDENTIFIABLE: {}", e.reason);
  return line + "\n";
}

// The joint covariance of the estimated of delta and Kf: the std each interval uses, with the
// white-residual correlation; null where a standard error does not exist.
nlohmann::json covariance_json(const FitResult& r) {
  std::vector<const Estimate*> listed;
  for (const Estimate* e : {&r.delta, &r.Kf})
    if (e->estimated) listed.push_back(e);
  nlohmann::json names = nlohmann::json::array(), values = nlohmann::json::array(), matrix = nlohmann::json::array();
  for (const Estimate* a : listed) {
    names.push_back(a->name);
    values.push_back(number_or_null(a->value));
    nlohmann::json row = nlohmann::json::array();
    for (const Estimate* b : listed) {
      const double correlation = a == b ? 1.0 : r.delta_Kf_correlation;
      row.push_back(number_or_null(correlation * std::max(a->std, a->std_colored) * std::max(b->std, b->std_colored)));
    }
    matrix.push_back(row);
  }
  return {{"parameters", names}, {"values", values}, {"matrix", matrix}};
}

}  // namespace

nlohmann::json to_json(const FitResult& r) {
  nlohmann::json logs = nlohmann::json::array();
  for (const auto& lf : r.logs) {
    nlohmann::json params = nlohmann::json::object();
    for (const auto& e : lf.parameters) params[e.name] = estimate_json(e);
    logs.push_back({{"file", lf.name},
                    {"kind", to_string(lf.kind)},
                    {"parameters", params},
                    {"residuals", residuals_json(lf.residuals)},
                    {"noise_scale", lf.weight_scale}});
  }
  return {{"parameters", {{"delta", estimate_json(r.delta)}, {"Kf", estimate_json(r.Kf)}}},
          {"covariance", covariance_json(r)},
          {"logs", logs},
          {"fit",
           {{"samples", r.samples},
            {"parameters_estimated", r.parameters},
            {"sigma", r.sigma},
            {"rms", r.rms},
            {"fit_percent", r.fit_percent},
            {"iterations", r.iterations},
            {"time_s", r.time_s},
            {"converged", r.converged},
            {"termination", r.termination},
            {"loss", to_string(r.loss)}}},
          {"start", {{"delta", number_or_null(r.start_delta)}, {"Kf", number_or_null(r.start_Kf)}}}};
}

std::string summary(const FitResult& r) {
  std::string s = fmt::format("Rotor model f(s) = Kf delta/(s + delta) u, fitted to {} log(s), {} samples, {} parameters\n",
                              r.logs.size(), r.samples, r.parameters);
  s += fmt::format("Start (equation error; a grid for step logs): delta {:.6g} rad/s, Kf {:.6g}\n", r.start_delta, r.start_Kf);
  s += "Shared:\n" + estimate_line(r.delta) + estimate_line(r.Kf);
  for (const auto& lf : r.logs) {
    s += fmt::format("{} ({} log):\n", lf.name, to_string(lf.kind));
    for (const auto& e : lf.parameters) s += estimate_line(e);
    const auto& res = lf.residuals;
    s += fmt::format("  RMS {:.4g}, fit {:.2f} %, residual autocorrelation: {} of {} lags outside +-{:.3f}{}\n", res.rms,
                     res.fit_percent, res.outside_band, res.autocorrelation.size(), res.band95,
                     res.outside_band > 1 ? " (not white: the intervals are optimistic)" : "");
  }
  s += fmt::format("Fit: RMS {:.4g}, {:.2f} %, sigma {:.4g} (weighted), {} iterations, {:.3f} s, {} ({})\n", r.rms,
                   r.fit_percent, r.sigma, r.iterations, r.time_s, r.converged ? "converged" : "NOT converged",
                   r.termination);
  return s;
}

}  // namespace sdtk::identify
