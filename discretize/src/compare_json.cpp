// Stage 3 of compare(): the JSON of `sdtk compare --json` (compare_stages.h; the keys are
// documented in docs/compare.md). Every optional number is written as a finite value or null.
#include <algorithm>
#include <cmath>

#include "sdtk/discretize/compare_stages.h"
#include "sdtk/model/io.h"

namespace sdtk::compare_stages {
namespace {

nlohmann::json summary_json(const DesignSummary& s) {
  return {{"design", s.design},
          {"continuous_cost", s.continuous_cost},
          {"continuous_h2_norm", number_json(s.continuous_h2)},
          {"continuous_hinf_norm", number_json(s.continuous_hinf)},
          {"prewarp_rad_s", number_json(s.prewarp_rad_s)}};
}

nlohmann::json method_json(const MethodResult& r) {
  nlohmann::json rates = nlohmann::json::array();
  for (const auto& x : r.rates) rates.push_back(rate_json(x));
  return {{"design", r.design},
          {"method", to_string(r.method)},
          {"Ts_max", number_json(r.Ts_max_s)},
          {"Ts_max_unbounded", r.Ts_max_unbounded},
          {"skipped", r.skipped},
          {"note", r.note},
          {"rates", rates}};
}

nlohmann::json recommendation_json(const Recommendation& rec) {
  nlohmann::json excluded = nlohmann::json::array();
  for (const auto& e : rec.excluded)
    excluded.push_back({{"method", to_string(e.method)}, {"check", e.check}, {"reason", e.reason}});
  return {{"design", rec.design},
          {"method", rec.method ? nlohmann::json(to_string(*rec.method)) : nlohmann::json(nullptr)},
          {"criterion", rec.criterion},
          {"reason", rec.reason},
          {"excluded", excluded}};
}

}  // namespace

std::optional<double> value_or_null(const std::optional<double>& v) {
  return v && std::isfinite(*v) ? v : std::nullopt;
}

nlohmann::json number_json(const std::optional<double>& v) {
  return value_or_null(v) ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

nlohmann::json metrics_json(const std::optional<HybridMetrics>& m) {
  if (!m) return nullptr;
  return {{"settling_time_s", number_json(m->settling_time_s)},
          {"overshoot_percent", m->overshoot_percent},
          {"peak_u", m->peak_u},
          {"intersample_error_m", m->intersample_error_m},
          {"diverged", m->diverged},
          {"diverged_at_s", number_json(m->diverged_at_s)},
          {"saturated_s", number_json(m->saturated_s)},
          {"max_tilt_rad", number_json(m->max_tilt_rad)},
          {"simulated_s", m->simulated_s}};
}

nlohmann::json delay_margin_json(const std::optional<DelayMargin>& m) {
  if (!m || m->outcome == MarginOutcome::kUnstable) return nullptr;
  return m->outcome == MarginOutcome::kCapped ? m->cap_s : *m->delay_s;
}

nlohmann::json gain_margin_json(const std::optional<GainMargin>& g) {
  if (!g || g->outcome == MarginOutcome::kUnstable) return nullptr;
  return nlohmann::json::array({g->lower, number_json(g->upper)});
}

nlohmann::json robust_json(const std::optional<RobustStatistics>& r) {
  if (!r) return nullptr;
  return {{"samples", r->samples},
          {"stable_fraction", r->stable_fraction},
          {"cost_p50", number_json(r->cost_p50)},
          {"cost_p95", number_json(r->cost_p95)},
          {"h2_norm_p50", number_json(r->h2_norm_p50)},
          {"h2_norm_p95", number_json(r->h2_norm_p95)}};
}

nlohmann::json options_json(const Comparison& c) {
  nlohmann::json j;
  j["lab_rate_hz"] = c.options.lab_rate_hz;
  j["rates_hz"] = c.options.rates_hz;
  j["computation_delay"] = c.options.computation_delay;
  j["seed"] = c.options.seed;
  j["simulation_s"] = c.options.simulate ? nlohmann::json(c.options.simulation_s) : nlohmann::json(nullptr);
  j["uncertainty"] =
      c.options.uncertainty.empty()
          ? nlohmann::json(nullptr)
          : nlohmann::json{{"source", c.options.uncertainty.source},
                           {"samples", c.options.robust_samples},
                           {"relative_covariance", matrix_to_json(c.options.uncertainty.relative_covariance)}};
  j["delay_margin_cap_samples"] = c.options.delay_margin.max_delay_samples;
  j["gain_margin_search"] = {c.options.gain_margin.min_gain, c.options.gain_margin.max_gain};
  j["task"] = {{"waypoints_m", c.options.task.xy},
               {"hold_s", c.options.task.hold_s},
               {"ramp_s", c.options.task.ramp_s},
               {"duration_s", c.options.task.duration_s()}};
  j["max_saturated_fraction"] = c.options.max_saturated_fraction;
  j["max_tilt_rad"] = c.options.max_tilt_rad;
  j["model"] = c.options.model_json;  // the caller's (the CLI's QBall-X4 model unless --plant)
  return j;
}

nlohmann::json rate_json(const RateResult& x) {
  return {{"Ts", x.Ts_s},
          {"rate_hz", x.Ts_s > 0 ? nlohmann::json(1.0 / x.Ts_s) : nlohmann::json(nullptr)},
          {"stable", x.stable},
          {"spectral_radius", number_json(x.spectral_radius)},
          {"poles", eigenvalues_to_json(x.poles)},
          {"cost", number_json(x.cost)},
          {"cost_ratio", number_json(x.cost_ratio)},
          {"h2_norm", number_json(x.h2_norm)},
          {"hinf_norm", number_json(x.hinf_norm)},
          {"simulation", metrics_json(x.simulation)},
          {"simulation_disturbed", metrics_json(x.simulation_disturbed)},
          {"delay_margin_s", delay_margin_json(x.delay_margin)},
          {"delay_margin_capped", x.delay_margin && x.delay_margin->outcome == MarginOutcome::kCapped},
          {"gain_margin", gain_margin_json(x.gain_margin)},
          {"robust", robust_json(x.robust)},
          {"simulation_task", metrics_json(x.simulation_task)},
          {"note", x.note}};
}

}  // namespace sdtk::compare_stages

namespace sdtk {

nlohmann::json to_json(const Comparison& c) {
  using namespace compare_stages;
  nlohmann::json j = options_json(c);
  j["summaries"] = nlohmann::json::array();
  for (const auto& s : c.summaries) j["summaries"].push_back(summary_json(s));
  j["designs"] = nlohmann::json::array();
  for (const auto& r : c.results) j["designs"].push_back(method_json(r));
  j["recommendations"] = nlohmann::json::array();
  for (const auto& rec : c.recommendations) j["recommendations"].push_back(recommendation_json(rec));
  return j;
}

}  // namespace sdtk
