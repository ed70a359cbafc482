#include "sdtk/discretize/hybrid.h"

#include <boost/numeric/odeint.hpp>
#include <boost/numeric/odeint/external/eigen/eigen.hpp>
#include <fmt/format.h>

#include <cmath>
#include <array>
#include <limits>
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
struct Segment {
  double from_s, target, step;
};

// What the X axis is asked to do: the set-points, the segments and the metrics' scale.
struct Reference {
  std::vector<Setpoint> schedule;  // empty: r = 0
  std::vector<Segment> segments;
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

Reference reference_of(const HybridSetup& s) {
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

// Accumulates the metrics over the trajectory, point by point.
class MetricsTracker {
 public:
  explicit MetricsTracker(const Reference& r) : r_(r) {}
  // Returns false once the response has diverged.
  bool add(double t, double X, double theta) {
    if (!std::isfinite(X) || std::abs(X) > kDivergence * r_.scale || !(std::abs(theta) < kFlipped_rad)) {
      set_diverged(t);
      return false;
    }
    max_tilt_ = std::max(max_tilt_, std::abs(theta));
    if (std::abs(X - r_.X_at(t)) > kSettlingBand * r_.scale) last_outside_ = t;
    while (segment_ + 1 < r_.segments.size() && r_.segments[segment_ + 1].from_s <= t) ++segment_;
    const Segment& g = r_.segments[segment_];
    if (g.step != 0.0)
      m_.overshoot_percent =
          std::max(m_.overshoot_percent, (g.step > 0 ? X - g.target : g.target - X) / std::abs(g.step) * 100.0);
    return true;
  }
  void add_command(double u) { m_.peak_u = std::max(m_.peak_u, std::abs(u)); }
  void add_saturated(double dt) { saturated_ += dt; }
  void set_diverged(double t) {
    if (!m_.diverged) m_.diverged_at_s = t;
    m_.diverged = true;
  }
  void add_chord_error(double e) { m_.intersample_error_m = std::max(m_.intersample_error_m, e); }
  // `vehicle`: tilt and saturation exist (the QBall-X4), not for a linear plant.
  HybridMetrics finish(double end_t, bool vehicle) {
    if (!m_.diverged && last_outside_ < end_t) m_.settling_time_s = last_outside_;
    m_.simulated_s = m_.diverged ? *m_.diverged_at_s : end_t;
    if (vehicle) {
      m_.saturated_s = saturated_;
      m_.max_tilt_rad = max_tilt_;
    }
    return m_;
  }

 private:
  const Reference& r_;
  double last_outside_ = 0.0, max_tilt_ = 0.0, saturated_ = 0.0;
  std::size_t segment_ = 0;
  HybridMetrics m_;
};

}  // namespace

HybridResult simulate_hybrid(const StateSpace& k, const HybridSetup& s) {
  check(k, s, "simulate_hybrid");
  if (!k.is_discrete()) throw InputError("simulate_hybrid: the controller must be discrete (Ts > 0)");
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
  MetricsTracker tracker(ref);
  HybridResult result;
  std::vector<std::array<double, 3>> inside;  // (t, X, theta) at the steps of one period
  bool ok = tracker.add(0.0, x(0), x(2));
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
      ok = tracker.add(t0 + t, X, theta) && ok;
      tracker.add_chord_error(std::abs(X - (X_start + (X_end - X_start) * t / Ts)));
    }
    ok = tracker.add(t0 + Ts, X_end, x(2)) && ok;
    if (clipped) tracker.add_saturated(Ts);
  }
  result.metrics = tracker.finish(periods * Ts, true);
  return result;
}

HybridResult simulate_continuous(const StateSpace& k, const HybridSetup& s) {
  namespace odeint = boost::numeric::odeint;
  check(k, s, "simulate_continuous");
  if (k.is_discrete()) throw InputError("simulate_continuous: the controller must be continuous (Ts = 0)");
  if (s.disturbances) throw InputError("simulate_continuous: disturbances are simulated only in the hybrid loop");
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
  MetricsTracker tracker(ref);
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
    ok = tracker.add(t, z[0], z[2]);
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
  const Reference ref = offset_reference(s.x0(0), s.duration_s);
  MetricsTracker tracker(ref);
  HybridResult result;
  // Adds a point; false once the run has diverged (x_1 by the tracker, the whole state here).
  const auto add = [&](double t, const Eigen::Ref<const VectorXd>& x) {
    const bool ok = tracker.add(t, x(0), 0.0);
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
        ok = tracker.add(t0 + t, X, 0.0) && ok;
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
