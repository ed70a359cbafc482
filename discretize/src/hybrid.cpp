#include "sdtk/discretize/hybrid.h"

#include <boost/numeric/odeint.hpp>
#include <boost/numeric/odeint/external/eigen/eigen.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "sdtk/model/error.h"

namespace sdtk {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr double kSettlingBand = 0.02;
constexpr double kDivergence = 100.0;
constexpr double kFlipped_rad = 1.5;  // past ~86 degrees of pitch the vehicle is lost

}  // namespace

HybridMetricsTracker::HybridMetricsTracker(std::vector<MetricsSegment> segments, double scale)
    : segments_(std::move(segments)), scale_(scale) {
  if (segments_.empty()) throw InputError("HybridMetricsTracker: no segment");
  if (!(scale_ > 0.0) || !std::isfinite(scale_))
    throw InputError(fmt::format("HybridMetricsTracker: scale {} must be positive", scale_));
}

bool HybridMetricsTracker::add(double t, double X, double X_ref, double tilt_rad) {
  if (!std::isfinite(X) || std::abs(X) > kDivergence * scale_ || !(std::abs(tilt_rad) < kFlipped_rad)) {
    set_diverged(t);
    return false;
  }
  max_tilt_ = std::max(max_tilt_, std::abs(tilt_rad));
  if (std::abs(X - X_ref) > kSettlingBand * scale_) last_outside_ = t;
  while (segment_ + 1 < segments_.size() && segments_[segment_ + 1].from_s <= t) ++segment_;
  const MetricsSegment& g = segments_[segment_];
  if (g.step != 0.0)
    m_.overshoot_percent =
        std::max(m_.overshoot_percent, (g.step > 0 ? X - g.target : g.target - X) / std::abs(g.step) * 100.0);
  return true;
}

void HybridMetricsTracker::add_command(double u) { m_.peak_u = std::max(m_.peak_u, std::abs(u)); }

void HybridMetricsTracker::add_saturated(double dt) { saturated_ += dt; }

void HybridMetricsTracker::set_diverged(double t) {
  if (!m_.diverged) m_.diverged_at_s = t;
  m_.diverged = true;
}

void HybridMetricsTracker::add_chord_error(double e) { m_.intersample_error_m = std::max(m_.intersample_error_m, e); }

HybridMetrics HybridMetricsTracker::finish(double end_t, bool vehicle) {
  if (!m_.diverged && last_outside_ < end_t) m_.settling_time_s = last_outside_;
  m_.simulated_s = m_.diverged ? *m_.diverged_at_s : end_t;
  if (vehicle) {
    m_.saturated_s = saturated_;
    m_.max_tilt_rad = max_tilt_;
  }
  return m_;
}

namespace {

// Tighter than the nonlinear runs: the linear loop is cheap and its cost integral is
// compared with the exact sampled-data cost.
constexpr double kLinearAbsolute = 1e-12, kLinearRelative = 1e-10;
constexpr double kLinearStateBlowup = 1e6;  // ||x||_inf beyond this times ||x0||_inf: diverged
constexpr double kContinuousOutput_s = 1e-3;

void check_linear(const GeneralizedPlant& plant, const StateSpace& k, const LinearSimulationSetup& s) {
  const char* what = "simulate_linear";
  plant.validate(fmt::format("{}: plant", what));
  if (plant.is_discrete()) throw InputError(fmt::format("{}: the plant must be continuous (Ts = 0)", what));
  if (plant.D22.size() != 0 && plant.D22.cwiseAbs().maxCoeff() != 0.0)
    throw InputError(fmt::format("{}: D22 must be 0", what));
  k.validate(fmt::format("{}: controller", what));
  if (k.inputs() != plant.measurements() || k.outputs() != plant.controls())
    throw InputError(
        fmt::format("{}: the controller has {} inputs and {} outputs; the plant has {} measurements "
                    "and {} controls",
                    what, k.inputs(), k.outputs(), plant.measurements(), plant.controls()));
  if (s.x0.size() != plant.states() || !all_finite(s.x0) || s.x0(0) == 0.0)
    throw InputError(
        fmt::format("{}: x0 has {} entries for {} states and must be finite with x0(0) != 0 (the "
                    "metrics are relative to it)",
                    what, s.x0.size(), plant.states()));
  if (!(s.duration_s > 0.0) || !std::isfinite(s.duration_s))
    throw InputError(fmt::format("{}: duration {} s must be positive", what, s.duration_s));
  if (s.cost) {
    const auto n = plant.states(), m = plant.controls();
    const auto& c = *s.cost;
    if (c.Q.rows() != n || c.Q.cols() != n || c.R.rows() != m || c.R.cols() != m ||
        (c.N.size() != 0 && (c.N.rows() != n || c.N.cols() != m)))
      throw InputError(fmt::format("{}: cost weights do not fit {} states and {} controls", what, n, m));
  }
}

}  // namespace

HybridResult simulate_linear(const GeneralizedPlant& plant, const StateSpace& k, const LinearSimulationSetup& s) {
  namespace odeint = boost::numeric::odeint;
  check_linear(plant, k, s);
  const int n = plant.states(), m = plant.controls(), nk = k.states();
  const MatrixXd Q = s.cost ? s.cost->Q : MatrixXd::Zero(n, n);
  const MatrixXd R = s.cost ? s.cost->R : MatrixXd::Zero(m, m);
  const MatrixXd N = s.cost && s.cost->N.size() != 0 ? s.cost->N : MatrixXd::Zero(n, m);
  const double blowup = kLinearStateBlowup * s.x0.cwiseAbs().maxCoeff();
  const auto running_cost = [&](const VectorXd& x, const VectorXd& u) {
    return x.dot(Q * x) + 2.0 * x.dot(N * u) + u.dot(R * u);
  };
  using Vector = std::vector<double>;
  using Stepper = odeint::runge_kutta_dopri5<Vector>;
  HybridMetricsTracker tracker({{0.0, 0.0, -s.x0(0)}}, std::abs(s.x0(0)));
  HybridResult result;
  // Adds a point; false once the run has diverged (x_1 by the tracker, the whole state here).
  const auto add = [&](double t, const Eigen::Ref<const VectorXd>& x) {
    const bool ok = tracker.add(t, x(0), 0.0, 0.0);
    if (!(x.cwiseAbs().maxCoeff() <= blowup)) {  // also catches NaN
      tracker.set_diverged(t);
      return false;
    }
    return ok;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();

  if (k.is_discrete()) {
    const double Ts = k.Ts;
    const auto periods = static_cast<long>(std::ceil(s.duration_s / Ts - 1e-9));
    Vector z(n + 1, 0.0);  // [x; accumulated cost]
    for (int i = 0; i < n; ++i) z[i] = s.x0(i);
    VectorXd xk = VectorXd::Zero(nk), u = VectorXd::Zero(m), u_previous = VectorXd::Zero(m);
    const auto rhs = [&](const Vector& v, Vector& dv, double) {
      const Eigen::Map<const VectorXd> x(v.data(), n);
      Eigen::Map<VectorXd> dx(dv.data(), n);
      dx = plant.A * x + plant.B2 * u;
      dv[n] = running_cost(x, u);
    };
    std::vector<std::pair<double, double>> inside;  // (t, x_1) at the steps of one period
    bool ok = add(0.0, Eigen::Map<const VectorXd>(z.data(), n));
    for (long period = 0; ok && period < periods; ++period) {
      const double t0 = period * Ts;
      const VectorXd y = plant.C2 * Eigen::Map<const VectorXd>(z.data(), n);
      const VectorXd u_new = k.C * xk + k.D * y;
      xk = k.A * xk + k.B * y;
      u = s.computation_delay ? u_previous : u_new;
      u_previous = u_new;
      tracker.add_command(u.size() ? u.cwiseAbs().maxCoeff() : 0.0);
      inside.clear();
      const double X_start = z[0];
      odeint::integrate_adaptive(odeint::make_controlled<Stepper>(kLinearAbsolute, kLinearRelative), rhs, z, 0.0, Ts,
                                 Ts, [&](const Vector& v, double t) {
                                   inside.emplace_back(t, v[0]);
                                   if (s.record)
                                     result.trajectory.push_back({t0 + t, v[0], nan, u.size() ? u(0) : 0.0});
                                 });
      const double X_end = z[0];
      for (const auto& [t, X] : inside) {
        ok = tracker.add(t0 + t, X, 0.0, 0.0) && ok;
        tracker.add_chord_error(std::abs(X - (X_start + (X_end - X_start) * t / Ts)));
      }
      ok = add(t0 + Ts, Eigen::Map<const VectorXd>(z.data(), n)) && ok;
    }
    result.metrics = tracker.finish(periods * Ts, false);
    if (s.cost) result.cost = z[n];
    return result;
  }

  // Continuous controller: plant, controller state and cost integrated together.
  const int size = n + nk + 1;
  const auto command = [&](const Vector& v) -> VectorXd {
    const Eigen::Map<const VectorXd> x(v.data(), n), xc(v.data() + n, nk);
    return k.C * xc + k.D * (plant.C2 * x);
  };
  const auto rhs = [&](const Vector& v, Vector& dv, double) {
    const Eigen::Map<const VectorXd> x(v.data(), n), xc(v.data() + n, nk);
    Eigen::Map<VectorXd> dx(dv.data(), n), dxc(dv.data() + n, nk);
    const VectorXd y = plant.C2 * x, uc = k.C * xc + k.D * y;
    dx = plant.A * x + plant.B2 * uc;
    dxc = k.A * xc + k.B * y;
    dv[n + nk] = running_cost(x, uc);
  };
  Vector z(size, 0.0);
  for (int i = 0; i < n; ++i) z[i] = s.x0(i);
  const auto steps = static_cast<long>(std::ceil(s.duration_s / kContinuousOutput_s - 1e-9));
  bool ok = true;
  for (long i = 0; ok && i <= steps; ++i) {
    const double t = i * kContinuousOutput_s;
    if (i > 0)
      odeint::integrate_adaptive(odeint::make_controlled<Stepper>(kLinearAbsolute, kLinearRelative), rhs, z,
                                 t - kContinuousOutput_s, t, kContinuousOutput_s);
    const VectorXd uc = command(z);
    ok = add(t, Eigen::Map<const VectorXd>(z.data(), n));
    tracker.add_command(uc.size() ? uc.cwiseAbs().maxCoeff() : 0.0);
    if (s.record) result.trajectory.push_back({t, z[0], nan, uc.size() ? uc(0) : 0.0});
  }
  result.metrics = tracker.finish(steps * kContinuousOutput_s, false);
  if (s.cost) result.cost = z[n + nk];
  return result;
}

}  // namespace sdtk
