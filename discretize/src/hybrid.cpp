#include "sdtk/discretize/hybrid.h"

#include <boost/numeric/odeint.hpp>
#include <boost/numeric/odeint/external/eigen/eigen.hpp>
#include <fmt/format.h>

#include <cmath>
#include <array>
#include <random>
#include <vector>

#include "sdtk/discretize/van_loan.h"
#include "sdtk/model/error.h"
#include "sdtk/model/simulate.h"

namespace sdtk {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr int kAxisStates = 5;  // [X, X', theta, theta', v_theta] are the first five states
constexpr double kSettlingBand = 0.02;
constexpr double kDivergence = 100.0;
constexpr double kFlipped_rad = 1.5;  // past ~86 degrees of pitch the vehicle is lost
const qball::IntegrationTolerance kTolerance{1e-10, 1e-8};

void check(const StateSpace& k, const HybridSetup& s, const char* what) {
  k.validate(fmt::format("{}: controller", what));
  s.parameters.validate();
  if (s.measurement.cols() != kAxisStates)
    throw InputError(fmt::format("{}: the measurement matrix has {} columns, expected 5", what, s.measurement.cols()));
  if (k.inputs() != s.measurement.rows() || k.outputs() != 1)
    throw InputError(fmt::format("{}: the controller has {} inputs and {} outputs; expected {} and 1", what,
                                 k.inputs(), k.outputs(), s.measurement.rows()));
  if (!(s.duration_s > 0.0) || !std::isfinite(s.duration_s) || !std::isfinite(s.initial_X_m) || s.initial_X_m == 0.0)
    throw InputError(fmt::format("{}: duration {} s must be positive and X(0) = {} m finite and non-zero", what,
                                 s.duration_s, s.initial_X_m));
}

// Accumulates the metrics over the trajectory, point by point.
class MetricsTracker {
 public:
  explicit MetricsTracker(double X0) : X0_(X0) {}
  // Returns false once the response has diverged.
  bool add(double t, double X, double theta) {
    if (!std::isfinite(X) || std::abs(X) > kDivergence * std::abs(X0_) || !(std::abs(theta) < kFlipped_rad)) {
      m_.diverged = true;
      return false;
    }
    if (std::abs(X) > kSettlingBand * std::abs(X0_)) last_outside_ = t;
    m_.overshoot_percent = std::max(m_.overshoot_percent, -X / X0_ * 100.0);
    return true;
  }
  void add_command(double u) { m_.peak_u = std::max(m_.peak_u, std::abs(u)); }
  void add_chord_error(double e) { m_.intersample_error_m = std::max(m_.intersample_error_m, e); }
  HybridMetrics finish(double end_t) {
    if (!m_.diverged && last_outside_ < end_t) m_.settling_time_s = last_outside_;
    return m_;
  }

 private:
  double X0_;
  double last_outside_ = 0.0;
  HybridMetrics m_;
};

}  // namespace

HybridResult simulate_hybrid(const StateSpace& k, const HybridSetup& s) {
  check(k, s, "simulate_hybrid");
  if (!k.is_discrete()) throw InputError("simulate_hybrid: the controller must be discrete (Ts > 0)");
  const double Ts = k.Ts;
  const auto periods = static_cast<long>(std::ceil(s.duration_s / Ts - 1e-9));
  auto [x, u] = qball::hover(s.parameters);
  x(0) = s.initial_X_m;

  std::mt19937_64 rng(s.seed);
  std::normal_distribution<double> normal;
  const auto& w = s.weights;
  const SampledNoise wind = van_loan_noise(MatrixXd::Constant(1, 1, w.wind_A), MatrixXd::Constant(1, 1, w.wind_B),
                                           MatrixXd::Identity(1, 1), Ts);
  const double wind_decay = wind.Ad(0, 0), wind_std = std::sqrt(wind.Qd(0, 0));
  const double measurement_std = w.W2 / std::sqrt(Ts);
  double wind_state = 0.0;

  VectorXd xk = VectorXd::Zero(k.states()), y(k.inputs());
  double u_previous = 0.0;
  MetricsTracker tracker(s.initial_X_m);
  HybridResult result;
  std::vector<std::array<double, 3>> inside;  // (t, X, theta) at the steps of one period
  bool ok = tracker.add(0.0, x(0), x(2));
  for (long period = 0; ok && period < periods; ++period) {
    const double t0 = period * Ts;
    y = s.measurement * x.head<kAxisStates>();
    qball::State disturbance = qball::State::Zero();
    if (s.disturbances) {
      for (int i = 0; i < y.size(); ++i) y(i) += measurement_std * normal(rng);
      disturbance.head<kAxisStates>() = w.W1 * (w.wind_C * wind_state);
      wind_state = wind_decay * wind_state + wind_std * normal(rng);
    }
    const double u_new = (k.C * xk + k.D * y)(0);
    xk = k.A * xk + k.B * y;
    u(0) = s.computation_delay ? u_previous : u_new;
    u_previous = u_new;
    tracker.add_command(u(0));
    inside.clear();
    const double X_start = x(0);
    x = qball::advance(s.parameters, x, u, Ts, disturbance, kTolerance, [&](double t, const qball::State& xt) {
      inside.push_back({t, xt(0), xt(2)});
      if (s.record) result.trajectory.push_back({t0 + t, xt(0), xt(2), u(0)});
    });
    const double X_end = x(0);
    for (const auto& [t, X, theta] : inside) {
      ok = tracker.add(t0 + t, X, theta) && ok;
      tracker.add_chord_error(std::abs(X - (X_start + (X_end - X_start) * t / Ts)));
    }
    ok = tracker.add(t0 + Ts, X_end, x(2)) && ok;
  }
  result.metrics = tracker.finish(periods * Ts);
  return result;
}

HybridResult simulate_continuous(const StateSpace& k, const HybridSetup& s) {
  namespace odeint = boost::numeric::odeint;
  check(k, s, "simulate_continuous");
  if (k.is_discrete()) throw InputError("simulate_continuous: the controller must be continuous (Ts = 0)");
  if (s.disturbances) throw InputError("simulate_continuous: disturbances are simulated only in the hybrid loop");
  const int nk = k.states();
  const qball::Parameters& p = s.parameters;
  auto [x_hover, u_hover] = qball::hover(p);
  using Vector = std::vector<double>;
  const int size = qball::kStates + nk;
  const auto command = [&](const Vector& z) {
    const Eigen::Map<const VectorXd> v(z.data(), size);
    const VectorXd y = s.measurement * v.head<kAxisStates>();
    return (k.C * v.tail(nk) + k.D * y)(0);
  };
  const auto rhs = [&](const Vector& z, Vector& dz, double) {
    const Eigen::Map<const VectorXd> v(z.data(), size);
    Eigen::Map<VectorXd> dv(dz.data(), size);
    qball::Input u = u_hover;
    u(0) = command(z);
    const qball::State x = v.head<qball::kStates>();
    dv.head<qball::kStates>() = qball::nonlinear_rhs(p, x, u);
    dv.tail(nk) = k.A * v.tail(nk) + k.B * (s.measurement * v.head<kAxisStates>());
  };
  Vector z(size, 0.0);
  for (int i = 0; i < qball::kStates; ++i) z[i] = x_hover(i);
  z[0] = s.initial_X_m;
  using Stepper = odeint::runge_kutta_dopri5<Vector>;
  auto stepper = odeint::make_dense_output(kTolerance.absolute, kTolerance.relative, Stepper());
  const double dt = 1e-3;
  const auto steps = static_cast<long>(std::ceil(s.duration_s / dt - 1e-9));
  MetricsTracker tracker(s.initial_X_m);
  HybridResult result;
  bool ok = true;
  stepper.initialize(z, 0.0, dt / 4);
  for (long i = 0; ok && i <= steps; ++i) {
    const double t = i * dt;
    if (i > 0) {  // the dense output has nothing to interpolate before its first step
      while (stepper.current_time() < t) stepper.do_step(rhs);
      stepper.calc_state(t, z);
    }
    const double u = command(z);
    ok = tracker.add(t, z[0], z[2]);
    tracker.add_command(u);
    if (s.record) result.trajectory.push_back({t, z[0], z[2], u});
  }
  result.metrics = tracker.finish(steps * dt);
  return result;
}

}  // namespace sdtk
