// Stage 2 of compare(): the eligibility checks at the lab rate and the recommendation with
// the numbers behind it (compare_stages.h).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>

#include "sdtk/discretize/compare_stages.h"

namespace sdtk::compare_stages {
namespace {

// "flies the waypoint task (saturated 0.12 s, max |theta| 0.08 rad)" or why it was not checked.
std::string vehicle_sentence(const Comparison& c, const DesignSummary& s, const RateResult& at) {
  if (const auto& t = at.simulation_task)
    return fmt::format("flies the {:.3g} s waypoint task (max |theta| {:.3g} rad, a motor at its limit {:.3g} s)",
                       t->simulated_s, t->max_tilt_rad.value_or(0.0), t->saturated_s.value_or(0.0));
  if (!c.options.simulate) return "not checked on the vehicle (no simulation)";
  return s.simulated_plant == SimulatedPlant::kLinear ? "checked on the linear plant only (no vehicle task)" : "";
}

std::string offset_sentence(const RateResult& at, SimulatedPlant plant) {
  if (!at.simulation) return "";
  if (at.simulation->diverged)
    return fmt::format(", but diverges from the initial offset at t = {:.3g} s",
                       at.simulation->diverged_at_s.value_or(at.simulation->simulated_s));
  if (at.simulation->settling_time_s)
    return fmt::format(", settles from the initial offset in {:.3g} s on the {}", *at.simulation->settling_time_s,
                       plant == SimulatedPlant::kLinear ? "linear plant" : "nonlinear plant");
  return "";
}

// What the design asks of the vehicle's actuators in the task against what they give (its
// command_limit): "the motors give |u_theta| <= 0.0286 PWM at hover; the task runs ask up to
// 3.48 PWM (122 x)".
std::string limits_sentence(const Comparison& c, const DesignSummary& s) {
  if (s.simulated_plant != SimulatedPlant::kVehicle || !s.command_limit) return "";
  const double available = *s.command_limit;
  // The continuous loop's run is the design's own demand (a diverging sampled run's peak is
  // its runaway, not a demand).
  double asked = 0.0;
  for (const auto& r : c.results)
    if (r.design == s.design && r.method == CompareMethod::kContinuous && r.rates[0].simulation_task)
      asked = r.rates[0].simulation_task->peak_u;
  if (!(asked > available)) return "";
  return fmt::format(
      ". The motors give |u_theta| <= {:.3g} PWM about hover; in the task the continuous design "
      "asks up to {:.3g} PWM ({:.3g} x): it needs more than the actuator limits",
      available, asked, asked / available);
}

}  // namespace

std::string task_failure(const EligibilityContext& x) {
  const auto& t = x.at_lab.simulation_task;
  if (!t || !t->diverged) return "";
  return fmt::format("diverged in the waypoint task at t = {:.3g} s (|theta| {:.3g} rad, peak |u| {:.3g} PWM)",
                     t->diverged_at_s.value_or(t->simulated_s), t->max_tilt_rad.value_or(0.0), t->peak_u);
}

std::string envelope_failure(const EligibilityContext& x) {
  const auto& t = x.at_lab.simulation_task;
  const double limit = x.comparison.options.max_tilt_rad;
  if (!t || !t->max_tilt_rad || *t->max_tilt_rad <= limit) return "";
  return fmt::format("leaves the flight envelope in the waypoint task: |theta| up to {:.3g} rad (limit {:.3g} rad)",
                     *t->max_tilt_rad, limit);
}

std::string saturation_failure(const EligibilityContext& x) {
  const auto& t = x.at_lab.simulation_task;
  const double fraction = x.comparison.options.max_saturated_fraction;
  if (!t || !t->saturated_s || !(t->simulated_s > 0)) return "";
  const double share = *t->saturated_s / t->simulated_s;
  if (share <= fraction) return "";
  return fmt::format(
      "a motor is at its limit for {:.3g} s of the {:.3g} s waypoint task ({:.3g} %, limit {:.3g} %; "
      "peak |u| {:.3g} PWM)",
      *t->saturated_s, t->simulated_s, 100.0 * share, 100.0 * fraction, t->peak_u);
}

std::string first_failure(const std::vector<EligibilityCheck>& checks, const EligibilityContext& x,
                          std::string& check) {
  for (const auto& c : checks) {
    std::string why = c.failure(x);
    if (!why.empty()) {
      check = c.name;
      return why;
    }
  }
  return "";
}

// Why a method stable at the lab rate may still not be flown: a delay margin under one
// period (the loop would not survive one more sample of latency) or, with uncertainty,
// instability in more than 1 % of the parameter draws. nullopt when it qualifies.
std::optional<std::string> margin_shortfall(const RateResult& at, const CompareOptions& o) {
  const auto& dm = at.delay_margin;
  if (!dm || dm->outcome == MarginOutcome::kUnstable) return "without a delay margin";
  if (dm->outcome == MarginOutcome::kFound && *dm->delay_s < at.Ts_s)
    return fmt::format("delay margin {:.3g} ms < one period", 1e3 * *dm->delay_s);
  if (!o.uncertainty.empty() && (!at.robust || at.robust->stable_fraction < kMinStableFraction))
    return fmt::format("stable in only {:.1f} % of the draws", at.robust ? 100.0 * at.robust->stable_fraction : 0.0);
  return std::nullopt;
}

// ", delay margin 6.8 ms (3.4 periods), gain margin [0.41, 3.2], stable in 100 % of 500 draws (...)".
std::string margins_phrase(const RateResult& at) {
  std::string out;
  if (const auto& dm = at.delay_margin; dm && dm->outcome != MarginOutcome::kUnstable) {
    const double tau = dm->outcome == MarginOutcome::kCapped ? dm->cap_s : *dm->delay_s;
    out += fmt::format(", delay margin {}{:.4g} ms ({:.3g} periods)",
                       dm->outcome == MarginOutcome::kCapped ? ">= " : "", 1e3 * tau, tau / at.Ts_s);
  }
  if (const auto& g = at.gain_margin; g && g->outcome != MarginOutcome::kUnstable)
    out += fmt::format(", gain margin [{:.4g}, {}]", g->lower, g->upper ? fmt::format("{:.4g}", *g->upper) : "inf");
  if (const auto& r = at.robust) {
    out += fmt::format(", stable in {:.1f} % of {} parameter draws", 100.0 * r->stable_fraction, r->samples);
    if (r->h2_norm_p95) out += fmt::format(" (H2 norm p95 {:.6g})", *r->h2_norm_p95);
    else if (r->cost_p95) out += fmt::format(" (cost p95 {:.6g})", *r->cost_p95);
  }
  return out;
}

Recommendation recommend_design(const Comparison& c, const DesignSummary& s,
                                const std::vector<EligibilityCheck>& checks) {
  const std::size_t li = c.lab_index();
  Recommendation rec;
  rec.design = s.design;
  rec.criterion = s.continuous_h2 ? "h2_norm" : "cost_ratio";
  const auto criterion = [&](const RateResult& r) { return value_or_null(s.continuous_h2 ? r.h2_norm : r.cost_ratio); };
  const MethodResult* best = nullptr;
  const MethodResult* smallest = nullptr;
  std::vector<std::string> others;
  for (const auto& r : c.results) {
    if (r.design != s.design || r.method == CompareMethod::kContinuous) continue;
    const RateResult& at = r.rates[li];
    std::string check;
    const std::string why = first_failure(checks, {c, s, r, at}, check);
    if (!why.empty()) {
      rec.excluded.push_back({r.method, check, why});
      others.push_back(fmt::format("{} {}", to_string(r.method), why));
      continue;
    }
    others.push_back(fmt::format("{} {:.6g}", to_string(r.method), *criterion(at)));
    // Methods come in order of simplicity; a later one must be better by more than 0.1 %.
    if (!best || *criterion(at) < *criterion(best->rates[li]) * (1.0 - 1e-3)) best = &r;
    if (!smallest || *criterion(at) < *criterion(smallest->rates[li])) smallest = &r;
  }
  if (!best) {
    rec.reason = fmt::format("no sampled {} controller is fit to fly at {:g} Hz: {}", s.design, c.options.lab_rate_hz,
                             fmt::join(others, "; "));
    rec.reason += limits_sentence(c, s);
  } else {
    const RateResult& at = best->rates[li];
    rec.method = best->method;
    const std::string standing =
        smallest == best
            ? fmt::format("has the smallest {}, {:.6g}", rec.criterion, *criterion(at))
            : fmt::format("has {} {:.6g}, within 0.1 % of the smallest ({} {:.6g}) and simpler", rec.criterion,
                          *criterion(at), to_string(smallest->method), *criterion(smallest->rates[li]));
    rec.reason = fmt::format(
        "at {:g} Hz {} {} among the methods fit to fly (all: {}; continuous {:.6g}), "
        "spectral radius {:.6g}",
        c.options.lab_rate_hz, to_string(best->method), standing, fmt::join(others, "; "),
        s.continuous_h2 ? *s.continuous_h2 : 1.0, at.spectral_radius.value_or(0.0));
    if (const std::string v = vehicle_sentence(c, s, at); !v.empty()) rec.reason += ", " + v;
    rec.reason += offset_sentence(at, s.simulated_plant);
    if (best->Ts_max_s)
      rec.reason += fmt::format(", stable up to Ts = {:.4g} s ({:.3g} times the lab period)", *best->Ts_max_s,
                                *best->Ts_max_s * c.options.lab_rate_hz);
    rec.reason += margins_phrase(at);
  }
  return rec;
}

}  // namespace sdtk::compare_stages

namespace sdtk {

std::vector<EligibilityCheck> default_eligibility_checks() {
  return {{"stable",
           [](const EligibilityContext& x) -> std::string {
             if (x.method.skipped) return x.method.note;
             const auto& v = x.summary.continuous_h2 ? x.at_lab.h2_norm : x.at_lab.cost_ratio;
             if (x.at_lab.stable && compare_stages::value_or_null(v)) return "";
             return x.at_lab.spectral_radius
                        ? fmt::format("unstable (spectral radius {:.6g})", *x.at_lab.spectral_radius)
                        : fmt::format("no discrete controller ({})", x.at_lab.note);
           }},
          {"task", compare_stages::task_failure},
          {"envelope", compare_stages::envelope_failure},
          {"saturation", compare_stages::saturation_failure},
          {"margins", [](const EligibilityContext& x) -> std::string {
             return compare_stages::margin_shortfall(x.at_lab, x.comparison.options).value_or("");
           }}};
}

std::vector<Recommendation> recommend(const Comparison& c, const std::vector<EligibilityCheck>& checks) {
  std::vector<Recommendation> out;
  for (const auto& s : c.summaries) out.push_back(compare_stages::recommend_design(c, s, checks));
  return out;
}

}  // namespace sdtk
