#include "sdtk/lab/axis_hybrid.h"

#include <boost/numeric/odeint.hpp>
#include <boost/numeric/odeint/external/eigen/eigen.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "sdtk/discretize/van_loan.h"
#include "sdtk/model/error.h"
#include "sdtk/model/simulate.h"

namespace sdtk::lab {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr int kAxisStates = 5;  // [X, X', theta, theta', v_theta] are the first five states
const qball::IntegrationTolerance kTolerance{1e-10, 1e-8};

void check(const StateSpace& k, const QballAxisSetup& s, const char* what) {
  k.validate(fmt::format("{}: controller", what));
  s.parameters.validate();
  if (s.measurement.cols() != kAxisStates)
    throw InputError(fmt::format("{}: the measurement matrix has {} columns, expected 5", what, s.measurement.cols()));
  if (k.inputs() != s.measurement.rows() || k.outputs() != 1)
    throw InputError(fmt::format("{}: the controller has {} inputs and {} outputs; expected {} and 1", what, k.inputs(),
                                 k.outputs(), s.measurement.rows()));
  if (s.task) {
    if (s.task->xy.empty()) throw InputError(fmt::format("{}: the waypoint task has no waypoint", what));
    return;
  }
  if (!(s.duration_s > 0.0) || !std::isfinite(s.duration_s) || !std::isfinite(s.initial_X_m) || s.initial_X_m == 0.0)
    throw InputError(fmt::format("{}: duration {} s must be positive and X(0) = {} m finite and non-zero", what,
                                 s.duration_s, s.initial_X_m));
}

// A part of the run with one target: the initial offset's 0, or one waypoint's X.
// What the X axis is asked to do: the set-points, the segments and the metrics' scale.
struct Reference {
  std::vector<Setpoint> schedule;  // empty: r = 0
  std::vector<MetricsSegment> segments;
  double scale = 1.0, X0 = 0.0, duration_s = 0.0;

  double X_at(double t) const {
    const Setpoint* r = setpoint_at(schedule, t);
    return r ? r->setpoint(0) : 0.0;
  }
  Eigen::Matrix<double, 5, 1> axis_at(double t) const {
    const Setpoint* r = setpoint_at(schedule, t);
    return r ? Eigen::Matrix<double, 5, 1>(r->setpoint.head<kAxisStates>()) : Eigen::Matrix<double, 5, 1>::Zero();
  }
};

Reference offset_reference(double X0, double duration_s) {
  return {{}, {{0.0, 0.0, -X0}}, std::abs(X0), X0, duration_s};
}

Reference reference_of(const QballAxisSetup& s) {
  if (!s.task) return offset_reference(s.initial_X_m, s.duration_s);
  const WaypointTask& task = *s.task;
  Reference r;
  r.schedule = waypoint_schedule(s.parameters, task.xy, task.hold_s, task.ramp_s);
  double from = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < task.xy.size(); ++i) {
    const double to = task.xy[i].first;
    r.segments.push_back({static_cast<double>(i) * task.hold_s, to, to - from});
    scale = std::max(scale, std::abs(to - from));
    from = to;
  }
  r.scale = scale > 0.0 ? scale : 1.0;  // a task without X motion: metrics in metres
  r.duration_s = task.duration_s();
  return r;
}

}  // namespace

HybridResult simulate_qball_axis(const StateSpace& k, const QballAxisSetup& s) {
  check(k, s, "simulate_qball_axis");
  if (!k.is_discrete()) throw InputError("simulate_qball_axis: the controller must be discrete (Ts > 0)");
  const double Ts = k.Ts;
  const Reference ref = reference_of(s);
  const auto periods = static_cast<long>(std::ceil(ref.duration_s / Ts - 1e-9));
  // Not structured bindings (here and below): lambdas capture them, which clang 14 (the
  // sanitizer and fuzz builds' compiler) does not allow.
  const auto trim = qball::hover(s.parameters);
  qball::State x = trim.first;
  qball::Input u = trim.second;
  x(0) = ref.X0;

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
  HybridMetricsTracker tracker(ref.segments, ref.scale);
  HybridResult result;
  std::vector<std::array<double, 3>> inside;  // (t, X, theta) at the steps of one period
  bool ok = tracker.add(0.0, x(0), ref.X_at(0.0), x(2));
  for (long period = 0; ok && period < periods; ++period) {
    const double t0 = period * Ts;
    const Eigen::Matrix<double, 5, 1> r = ref.axis_at(t0);
    y = s.measurement * (x.head<kAxisStates>() - r);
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
    bool clipped = false;
    qball::saturate(s.parameters, u, &clipped);  // what nonlinear_rhs applies over this period
    inside.clear();
    const double X_start = x(0);
    x = qball::advance(s.parameters, x, u, Ts, disturbance, kTolerance, [&](double t, const qball::State& xt) {
      inside.push_back({t, xt(0), xt(2)});
      if (s.record) result.trajectory.push_back({t0 + t, xt(0), xt(2), u(0), r(0)});
    });
    const double X_end = x(0);
    for (const auto& [t, X, theta] : inside) {
      ok = tracker.add(t0 + t, X, ref.X_at(t0 + t), theta) && ok;
      tracker.add_chord_error(std::abs(X - (X_start + (X_end - X_start) * t / Ts)));
    }
    ok = tracker.add(t0 + Ts, X_end, ref.X_at(t0 + Ts), x(2)) && ok;
    if (clipped) tracker.add_saturated(Ts);
  }
  result.metrics = tracker.finish(periods * Ts, true);
  return result;
}

HybridResult simulate_qball_axis_continuous(const StateSpace& k, const QballAxisSetup& s) {
  namespace odeint = boost::numeric::odeint;
  check(k, s, "simulate_qball_axis_continuous");
  if (k.is_discrete()) throw InputError("simulate_qball_axis_continuous: the controller must be continuous (Ts = 0)");
  if (s.disturbances)
    throw InputError("simulate_qball_axis_continuous: disturbances are simulated only in the hybrid loop");
  const int nk = k.states();
  const qball::Parameters& p = s.parameters;
  const Reference ref = reference_of(s);
  const auto hover_point = qball::hover(p);
  const qball::State& x_hover = hover_point.first;
  const qball::Input& u_hover = hover_point.second;
  using Vector = std::vector<double>;
  const int size = qball::kStates + nk;
  const auto error = [&](const Vector& z, double t) -> VectorXd {
    const Eigen::Map<const VectorXd> v(z.data(), size);
    return s.measurement * (v.head<kAxisStates>() - ref.axis_at(t));
  };
  const auto command = [&](const Vector& z, double t) {
    const Eigen::Map<const VectorXd> v(z.data(), size);
    return (k.C * v.tail(nk) + k.D * error(z, t))(0);
  };
  const auto rhs = [&](const Vector& z, Vector& dz, double t) {
    const Eigen::Map<const VectorXd> v(z.data(), size);
    Eigen::Map<VectorXd> dv(dz.data(), size);
    qball::Input u = u_hover;
    u(0) = command(z, t);
    const qball::State x = v.head<qball::kStates>();
    dv.head<qball::kStates>() = qball::nonlinear_rhs(p, x, u);
    dv.tail(nk) = k.A * v.tail(nk) + k.B * error(z, t);
  };
  Vector z(size, 0.0);
  for (int i = 0; i < qball::kStates; ++i) z[i] = x_hover(i);
  z[0] = ref.X0;
  using Stepper = odeint::runge_kutta_dopri5<Vector>;
  auto stepper = odeint::make_dense_output(kTolerance.absolute, kTolerance.relative, Stepper());
  const double dt = 1e-3;
  const auto steps = static_cast<long>(std::ceil(ref.duration_s / dt - 1e-9));
  HybridMetricsTracker tracker(ref.segments, ref.scale);
  HybridResult result;
  bool ok = true;
  stepper.initialize(z, 0.0, dt / 4);
  for (long i = 0; ok && i <= steps; ++i) {
    const double t = i * dt;
    if (i > 0) {  // the dense output has nothing to interpolate before its first step
      while (stepper.current_time() < t) stepper.do_step(rhs);
      stepper.calc_state(t, z);
    }
    const double u = command(z, t);
    ok = tracker.add(t, z[0], ref.X_at(t), z[2]);
    tracker.add_command(u);
    qball::Input ua = u_hover;
    ua(0) = u;
    bool clipped = false;
    qball::saturate(p, ua, &clipped);
    if (clipped && i < steps) tracker.add_saturated(dt);
    if (s.record) result.trajectory.push_back({t, z[0], z[2], u, ref.X_at(t)});
  }
  result.metrics = tracker.finish(steps * dt, true);
  return result;
}

namespace {

QballAxisSetup axis_setup(const MatrixXd& measurement, const qball::Parameters& p, const VehicleRunRequest& q) {
  QballAxisSetup s;
  s.parameters = p;
  s.measurement = measurement;
  s.initial_X_m = q.design.x0(0);
  s.duration_s = q.options.simulation_s;
  s.computation_delay = q.options.computation_delay;
  s.seed = q.options.seed;
  s.record = q.record;
  return s;
}

VehicleRuns fly_axis(const MatrixXd& measurement, const qball::Parameters& p, const VehicleRunRequest& q) {
  QballAxisSetup s = axis_setup(measurement, p, q);
  QballAxisSetup task = s;
  task.task = q.options.task;
  VehicleRuns runs;
  if (!q.controller.is_discrete()) {
    runs.offset = simulate_qball_axis_continuous(q.controller, s);
    runs.task = simulate_qball_axis_continuous(q.controller, task);
    return runs;
  }
  runs.offset = simulate_qball_axis(q.controller, s);
  s.record = false;
  s.disturbances = true;
  runs.disturbed = simulate_qball_axis(q.controller, s).metrics;
  runs.task = simulate_qball_axis(q.controller, task);
  return runs;
}

}  // namespace

VehicleSimulation qball_axis_vehicle(const MatrixXd& measurement, const qball::Parameters& p) {
  VehicleSimulation v;
  v.name = "nonlinear QBall-X4";
  v.check = [cols = measurement.cols()](const CompareDesign& d) {
    if (d.plant.states() < kAxisStates || cols != kAxisStates)
      throw InputError(fmt::format("compare: design '{}' cannot drive the QBall-X4 simulation", d.name));
  };
  v.simulate = [measurement, p](const VehicleRunRequest& q) { return fly_axis(measurement, p, q); };
  v.command_limit = std::min(p.hover_command() - p.pwm_min(), p.pwm_max() - p.hover_command());
  return v;
}
}  // namespace sdtk::lab
