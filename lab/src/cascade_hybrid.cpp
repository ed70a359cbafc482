#include "sdtk/lab/cascade_hybrid.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "sdtk/model/error.h"
#include "sdtk/model/simulate.h"

namespace sdtk::lab {
namespace {

using Eigen::VectorXd;

constexpr double kSettlingBand_m = 0.01;
constexpr double kFlipped_rad = 1.5;
constexpr double kLost_m = 50.0;
const qball::IntegrationTolerance kTolerance{1e-10, 1e-8};

void check(const QballCascadeSetup& s) {
  s.parameters.validate();
  if (!(s.Ti_s > 0.0) || !std::isfinite(s.Ti_s) || s.ratio < 1)
    throw InputError(
        fmt::format("simulate_qball_cascade: Ti = {} s must be positive and the ratio {} >= 1", s.Ti_s, s.ratio));
  if (!(s.duration_s > 0.0) || !std::isfinite(s.duration_s) || !s.initial_offset.allFinite())
    throw InputError(fmt::format("simulate_qball_cascade: duration {} s must be positive", s.duration_s));
  for (std::size_t i = 0; i < s.loops.size(); ++i) {
    const QballCascadeLoop& l = s.loops[i];
    const std::string what = fmt::format("simulate_qball_cascade: loop {}", i);
    l.controller.validate(what);
    const double Ts = l.inner ? s.Ti_s : s.ratio * s.Ti_s;
    if (std::abs(l.controller.Ts - Ts) > 1e-9 * Ts)
      throw InputError(fmt::format("{}: controller Ts = {} s, expected {} s", what, l.controller.Ts, Ts));
    if (l.controller.inputs() != static_cast<int>(l.measured.size()) || l.controller.outputs() != 1)
      throw InputError(
          fmt::format("{}: the controller has {} inputs and {} outputs; it measures {} states and has one "
                      "output",
                      what, l.controller.inputs(), l.controller.outputs(), l.measured.size()));
    if (!(l.output_limit > 0.0))
      throw InputError(fmt::format("{}: output limit {} must be positive", what, l.output_limit));
    for (int m : l.measured)
      if (m < 0 || m >= qball::kStates) throw InputError(fmt::format("{}: state index {} out of range", what, m));
    const bool to_input = l.input >= 0 && l.input < qball::kInputs;
    bool target_measured = false;
    for (const auto& other : s.loops)
      for (int m : other.measured) target_measured = target_measured || (other.inner && m == l.set_point_of);
    if (to_input == (l.set_point_of >= 0) || (!to_input && !target_measured))
      throw InputError(
          fmt::format("{}: the output must go to one QBall-X4 input (0..3) or to the set-point of a state "
                      "an inner loop measures",
                      what));
  }
}

// The position set-point at t (the last waypoint whose t_s <= t).
const CascadeWaypoint* active_waypoint(const std::vector<CascadeWaypoint>& w, double t) {
  const CascadeWaypoint* at = nullptr;
  for (const auto& p : w)
    if (p.t_s <= t + 1e-12) at = &p;
  return at;
}

struct LoopState {
  VectorXd x;
  double output = 0.0;
};

}  // namespace

std::vector<CascadeWaypoint> thesis_waypoints(double hold_s) {
  if (!(hold_s > 0.0) || !std::isfinite(hold_s))
    throw InputError(fmt::format("thesis_waypoints: hold {} s must be positive", hold_s));
  const double corners[5][2] = {{0.3, 0.3}, {-0.3, 0.3}, {-0.3, -0.3}, {0.3, -0.3}, {0.0, 0.0}};
  std::vector<CascadeWaypoint> w;
  for (int i = 0; i < 5; ++i) w.push_back({i * hold_s, corners[i][0], corners[i][1], 0.0});
  return w;
}

QballCascadeResult simulate_qball_cascade(const QballCascadeSetup& s) {
  check(s);
  const double Ti = s.Ti_s;
  const auto steps = static_cast<long>(std::ceil(s.duration_s / Ti - 1e-9));
  // Not a structured binding: the lambdas below capture x, which clang 14 (the sanitizer and
  // fuzz builds' compiler) does not allow for a binding.
  const auto trim = qball::hover(s.parameters);
  qball::State x = trim.first;
  const qball::Input u_hover = trim.second;
  x += s.initial_offset;
  std::vector<LoopState> state(s.loops.size());
  for (std::size_t i = 0; i < s.loops.size(); ++i) state[i].x = VectorXd::Zero(s.loops[i].controller.states());
  qball::State set_point = qball::State::Zero();
  QballCascadeResult r;
  const CascadeWaypoint* previous = nullptr;
  double last_outside = 0.0, change = 0.0;
  const auto distance_to = [&](double X, double Y, double Z) {
    return std::sqrt((x(0) - X) * (x(0) - X) + (x(5) - Y) * (x(5) - Y) + (x(10) - Z) * (x(10) - Z));
  };
  const auto step_loops = [&](bool inner) {
    for (std::size_t i = 0; i < s.loops.size(); ++i) {
      const QballCascadeLoop& l = s.loops[i];
      if (l.inner != inner) continue;
      VectorXd e(l.measured.size());
      for (std::size_t j = 0; j < l.measured.size(); ++j) e(j) = x(l.measured[j]) - set_point(l.measured[j]);
      state[i].output =
          std::clamp((l.controller.C * state[i].x + l.controller.D * e)(0), -l.output_limit, l.output_limit);
      state[i].x = l.controller.A * state[i].x + l.controller.B * e;
      if (l.set_point_of >= 0) set_point(l.set_point_of) = state[i].output;
    }
  };
  for (long k = 0; k <= steps; ++k) {
    const double t = k * Ti;
    const CascadeWaypoint* w = active_waypoint(s.waypoints, t);
    if (w != previous) {
      if (previous && k > 0) r.waypoint_error_m.push_back(distance_to(previous->X_m, previous->Y_m, previous->Z_m));
      previous = w;
      change = t;
      last_outside = t;
    }
    if (w) {
      set_point(0) = w->X_m;
      set_point(5) = w->Y_m;
      set_point(10) = w->Z_m;
    }
    const double tilt = std::max(std::abs(x(2)), std::abs(x(7)));
    r.max_tilt_rad = std::max(r.max_tilt_rad, tilt);
    const double distance = distance_to(set_point(0), set_point(5), set_point(10));
    if (!x.allFinite() || !(tilt < kFlipped_rad) || std::abs(x(0)) > kLost_m || std::abs(x(5)) > kLost_m ||
        std::abs(x(10)) > kLost_m) {
      r.diverged = true;
      break;
    }
    if (distance > kSettlingBand_m) last_outside = t;
    if (k == steps) break;
    if (k % s.ratio == 0) step_loops(false);
    step_loops(true);
    qball::Input u = u_hover;
    for (std::size_t i = 0; i < s.loops.size(); ++i)
      if (s.loops[i].input >= 0) u(s.loops[i].input) += state[i].output;
    r.peak_u = std::max({r.peak_u, std::abs(u(0)), std::abs(u(1))});
    if (s.record) r.trajectory.push_back({t, x(0), x(5), x(10), x(2), x(7), u(0), u(1)});
    x = qball::advance(s.parameters, x, u, Ti, qball::State::Zero(), kTolerance);
  }
  if (previous && !r.diverged) r.waypoint_error_m.push_back(distance_to(previous->X_m, previous->Y_m, previous->Z_m));
  if (!r.diverged && last_outside < steps * Ti) r.settling_time_s = last_outside - change;
  return r;
}

}  // namespace sdtk::lab
