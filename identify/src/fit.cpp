#include "sdtk/identify/fit.h"

#include <chrono>
#include <cmath>
#include <fmt/format.h>
#include <glog/logging.h>
#include <mutex>

#include "sdtk/identify/fit_stages.h"
#include "sdtk/model/error.h"

namespace sdtk::identify {
namespace {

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

const char* to_string(Loss loss) { return enum_name(kLossNames, loss); }

Loss loss_from_string(const std::string& s) { return parse_enum(kLossNames, s, "--loss"); }

void FitOptions::validate() const {
  if (delay_s && !(std::isfinite(*delay_s) && *delay_s >= 0.0))
    throw InputError(fmt::format("identify: delay_s {} s must be finite and >= 0", *delay_s));
  if (!(std::isfinite(max_delay_s) && max_delay_s > 0.0))
    throw InputError(fmt::format("identify: max_delay_s {} s must be finite and > 0", max_delay_s));
  if (max_iterations < 1) throw InputError(fmt::format("identify: max_iterations {} must be >= 1", max_iterations));
  if (!(std::isfinite(max_relative_std) && max_relative_std > 0.0))
    throw InputError(fmt::format("identify: max_relative_std {} must be finite and > 0", max_relative_std));
  if (!(rank_tolerance > 0.0 && rank_tolerance < 1.0))
    throw InputError(fmt::format("identify: rank_tolerance {} must be in (0, 1)", rank_tolerance));
  if (autocorrelation_lags < 1)
    throw InputError(fmt::format("identify: autocorrelation_lags {} must be >= 1", autocorrelation_lags));
}

const char* to_string(FitTermination termination) { return enum_name(kFitTerminationNames, termination); }

std::string FitSummary::brief_report() const {
  return fmt::format("{} solve(s), {} iterations, cost {:.6g} -> {:.6g}, {} ({}), {:.3f} s", solves, iterations,
                     initial_cost, final_cost, to_string(termination), message, time_s);
}

FitResult fit_motor(const std::vector<MotorLog>& logs, const FitOptions& options) {
  const auto clock_start = std::chrono::steady_clock::now();
  configure_solver_logging(options.verbose);
  options.validate();
  if (logs.empty()) throw InputError("identify: no log given");
  for (const auto& log : logs) log.validate();
  stages::FitProblem problem(logs, stages::fit_start(logs, options), options);
  FitSummary summary = stages::solve(problem, options);
  const stages::ResidualSummary residuals = stages::assess_residuals(problem, options);
  stages::delay_intervals(problem, stages::uncertainty(problem, residuals, options));
  FitResult result = std::move(problem.report());
  result.summary = std::move(summary);
  result.summary.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - clock_start).count();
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
          {"autocorrelation",
           std::vector<double>(s.autocorrelation.data(), s.autocorrelation.data() + s.autocorrelation.size())},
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
            {"iterations", r.summary.iterations},
            {"time_s", r.summary.time_s},
            {"converged", r.summary.converged()},
            {"termination", r.summary.message},
            {"loss", to_string(r.loss)}}},
          {"start", {{"delta", number_or_null(r.start_delta)}, {"Kf", number_or_null(r.start_Kf)}}}};
}

std::string summary(const FitResult& r) {
  std::string s =
      fmt::format("Rotor model f(s) = Kf delta/(s + delta) u, fitted to {} log(s), {} samples, {} parameters\n",
                  r.logs.size(), r.samples, r.parameters);
  s += fmt::format("Start (equation error; a grid for step logs): delta {:.6g} rad/s, Kf {:.6g}\n", r.start_delta,
                   r.start_Kf);
  s += "Shared:\n" + estimate_line(r.delta) + estimate_line(r.Kf);
  for (const auto& lf : r.logs) {
    s += fmt::format("{} ({} log):\n", lf.name, to_string(lf.kind));
    for (const auto& e : lf.parameters) s += estimate_line(e);
    const auto& res = lf.residuals;
    s += fmt::format("  RMS {:.4g}, fit {:.2f} %, residual autocorrelation: {} of {} lags outside +-{:.3f}{}\n",
                     res.rms, res.fit_percent, res.outside_band, res.autocorrelation.size(), res.band95,
                     res.outside_band > 1 ? " (not white: the intervals are optimistic)" : "");
  }
  s += fmt::format("Fit: RMS {:.4g}, {:.2f} %, sigma {:.4g} (weighted), {} iterations, {:.3f} s, {} ({})\n", r.rms,
                   r.fit_percent, r.sigma, r.summary.iterations, r.summary.time_s,
                   r.summary.converged() ? "converged" : "NOT converged", r.summary.message);
  return s;
}

}  // namespace sdtk::identify
