// Hybrid simulation of the nonlinear QBall-X4 X loop (lab/axis_hybrid.h).
#include <catch2/catch.hpp>

#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/compare.h"
#include "sdtk/discretize/compare_stages.h"
#include "sdtk/discretize/hybrid.h"
#include "sdtk/lab/axis_hybrid.h"
#include "sdtk/lab/qball_designs.h"

namespace {

using namespace sdtk;
using sdtk::lab::qball_lqr_design;
using sdtk::lab::QballAxisSetup;
using sdtk::lab::simulate_qball_axis;
using sdtk::lab::simulate_qball_axis_continuous;

QballAxisSetup lqr_setup() {
  QballAxisSetup s;
  s.duration_s = 8.0;
  return s;
}

}  // namespace

TEST_CASE("fast sampling of the LQR reproduces the continuous nonlinear loop", "[axis_hybrid]") {
  const CompareDesign d = qball_lqr_design({});
  const HybridMetrics continuous = simulate_qball_axis_continuous(d.controller, lqr_setup()).metrics;
  const HybridMetrics sampled =
      simulate_qball_axis(discretize_controller(d.controller, 1e-3, C2dMethod::kZoh), lqr_setup()).metrics;
  REQUIRE(continuous.settling_time_s.has_value());
  REQUIRE(sampled.settling_time_s.has_value());
  // At 1 kHz the hold delays the loop by ~Ts/2 = 0.5 ms: settling within 1 %, peak command
  // (the first sample, K x0 = 0.5) within 1 %, overshoot within 0.2 percentage points.
  CHECK(*sampled.settling_time_s == Approx(*continuous.settling_time_s).epsilon(0.01));
  CHECK(sampled.peak_u == Approx(continuous.peak_u).epsilon(0.01));
  CHECK(sampled.overshoot_percent == Approx(continuous.overshoot_percent).margin(0.2));
  CHECK_FALSE(continuous.diverged);
  CHECK(continuous.peak_u == Approx(0.5).epsilon(1e-6));  // u(0) = -K x0, K(0) = 1.000 (reference)
  CHECK_FALSE(sampled.diverged);
}

TEST_CASE("the inter-sample error grows with the sample period", "[axis_hybrid]") {
  const CompareDesign d = qball_lqr_design({});
  double previous = 0.0;
  for (double Ts : {1e-3, 3e-3, 8e-3}) {  // all below the zoh Ts_max of 9.4 ms
    const double e = simulate_qball_axis(discretize_controller(d.controller, Ts, C2dMethod::kZoh), lqr_setup())
                         .metrics.intersample_error_m;
    INFO("Ts = " << Ts << " s: inter-sample error " << e << " m");
    CHECK(e > previous);
    previous = e;
  }
  CHECK(previous > 1e-6);  // at 125 Hz the chord misses the motion by more than 1 um
}

TEST_CASE("disturbed runs are reproducible by seed and differ between seeds", "[axis_hybrid]") {
  const CompareDesign d = qball_lqr_design({});
  QballAxisSetup s = lqr_setup();
  s.disturbances = true;
  const StateSpace k = discretize_controller(d.controller, 0.005, C2dMethod::kZoh);
  const auto a = simulate_qball_axis(k, s).metrics;
  const auto b = simulate_qball_axis(k, s).metrics;
  s.seed = 2;
  const auto c = simulate_qball_axis(k, s).metrics;
  CHECK(a.peak_u == b.peak_u);
  CHECK(a.overshoot_percent == b.overshoot_percent);
  CHECK(a.peak_u != c.peak_u);
  s.disturbances = false;
  CHECK(simulate_qball_axis(k, s).metrics.peak_u != a.peak_u);
}

TEST_CASE("an unstable sampled loop is reported as diverged", "[axis_hybrid]") {
  const CompareDesign d = qball_lqr_design({});
  const HybridMetrics m =
      simulate_qball_axis(discretize_controller(d.controller, 0.2, C2dMethod::kZoh), lqr_setup()).metrics;
  CHECK(m.diverged);
  CHECK_FALSE(m.settling_time_s.has_value());
}

TEST_CASE("hybrid simulation rejects mismatched controllers", "[axis_hybrid]") {
  const CompareDesign d = qball_lqr_design({});
  CHECK_THROWS_AS(simulate_qball_axis(d.controller, lqr_setup()), InputError);  // continuous
  QballAxisSetup s = lqr_setup();
  s.measurement = Eigen::MatrixXd::Identity(3, 5);
  CHECK_THROWS_AS(simulate_qball_axis(discretize_controller(d.controller, 0.01, C2dMethod::kZoh), s), InputError);
  s = lqr_setup();
  s.disturbances = true;
  CHECK_THROWS_AS(simulate_qball_axis_continuous(d.controller, s), InputError);
}

TEST_CASE("the waypoint task feeds the X set-points of the runtime's schedule to the loop", "[axis_hybrid]") {
  const CompareDesign d = qball_lqr_design({});
  QballAxisSetup s;
  s.task = WaypointTask{};
  s.record = true;
  const HybridResult r = simulate_qball_axis(discretize_controller(d.controller, 0.002, C2dMethod::kZoh), s);
  const auto schedule = waypoint_schedule(s.parameters, s.task->xy, s.task->hold_s, s.task->ramp_s);
  REQUIRE_FALSE(r.trajectory.empty());
  CHECK(r.trajectory.front().X_m == 0.0);  // from hover at the origin
  CHECK(r.metrics.simulated_s == Approx(25.0));
  for (const auto& p : r.trajectory) {
    // The set-point the loop saw is the schedule's at the period start (held over the period).
    const double t_k = std::floor(p.t_s / 0.002 + 1e-9) * 0.002;
    const Setpoint* at = setpoint_at(schedule, std::min(t_k, p.t_s));
    REQUIRE(at != nullptr);
    if (std::abs(p.t_s - t_k) > 1e-9) CHECK(p.X_ref_m == Approx(at->setpoint(0)).margin(1e-12));
  }
  REQUIRE(r.metrics.saturated_s.has_value());
  REQUIRE(r.metrics.max_tilt_rad.has_value());
  CHECK(*r.metrics.saturated_s >= 0.0);
  CHECK(*r.metrics.max_tilt_rad > 0.0);
  if (!r.metrics.diverged) {
    // At the end of each hold the vehicle is at its waypoint (2 cm).
    for (std::size_t i = 0; i < s.task->xy.size(); ++i) {
      const double end = (i + 1) * s.task->hold_s - 1e-6;
      const auto last = std::find_if(r.trajectory.rbegin(), r.trajectory.rend(),
                                     [&](const TrajectoryPoint& p) { return p.t_s <= end; });
      INFO("waypoint " << i << " at t = " << last->t_s);
      CHECK(last->X_m == Approx(s.task->xy[i].first).margin(0.02));
    }
  }
}

TEST_CASE("saturated time counts the periods a motor is at its limit", "[axis_hybrid]") {
  const CompareDesign d = qball_lqr_design({});
  QballAxisSetup s = lqr_setup();
  const StateSpace k = discretize_controller(d.controller, 0.002, C2dMethod::kZoh);
  const HybridMetrics tight = simulate_qball_axis(k, s).metrics;
  s.parameters.motor_pwm_min = -10.0;  // far beyond anything the LQR asks for from 0.5 m
  s.parameters.motor_pwm_max = 10.0;
  const HybridMetrics wide = simulate_qball_axis(k, s).metrics;
  CHECK(*wide.saturated_s == 0.0);
  CHECK(*tight.saturated_s > 0.0);  // the first command, 0.5 PWM, is 17 x the hover command
  CHECK(*tight.saturated_s <= tight.simulated_s);
  CHECK(std::fmod(*tight.saturated_s / 0.002 + 1e-9, 1.0) < 1e-6);  // whole periods
}

TEST_CASE("the QBall-X4 designs give compare the runs of the nonlinear axis", "[axis_hybrid]") {
  const CompareDesign d = qball_lqr_design({});
  REQUIRE(d.vehicle);
  CompareOptions o;
  o.rates_hz = {500.0};
  o.lab_rate_hz = 500.0;
  o.simulation_s = 2.0;
  o.task.xy = {{0.3, 0.0}};  // one waypoint, 5 s: the task's path through the vehicle
  const Comparison c = compare({d}, o);
  CHECK(c.summaries[0].simulated_plant == SimulatedPlant::kVehicle);
  CHECK(c.summaries[0].vehicle == "nonlinear QBall-X4");
  QballAxisSetup s;
  s.duration_s = o.simulation_s;
  for (const auto& r : c.results) {
    INFO(to_string(r.method));
    const RateResult& x = r.rates[0];
    REQUIRE(x.simulation);
    REQUIRE(x.simulation_task);
    QballAxisSetup task = s;
    task.task = o.task;
    if (r.method == CompareMethod::kContinuous) {
      CHECK(x.simulation->peak_u == simulate_qball_axis_continuous(d.controller, s).metrics.peak_u);
      CHECK(x.simulation_task->max_tilt_rad == simulate_qball_axis_continuous(d.controller, task).metrics.max_tilt_rad);
      CHECK_FALSE(x.simulation_disturbed);
      continue;
    }
    const StateSpace k = compare_stages::discrete_controller(d, r.method, 0.002, std::nullopt);
    const HybridMetrics clean = simulate_qball_axis(k, s).metrics;
    CHECK(x.simulation->peak_u == clean.peak_u);
    CHECK(x.simulation->intersample_error_m == clean.intersample_error_m);
    QballAxisSetup disturbed = s;
    disturbed.disturbances = true;
    REQUIRE(x.simulation_disturbed);
    CHECK(x.simulation_disturbed->peak_u == simulate_qball_axis(k, disturbed).metrics.peak_u);
    const HybridMetrics flown = simulate_qball_axis(k, task).metrics;
    CHECK(x.simulation_task->max_tilt_rad == flown.max_tilt_rad);
    CHECK(x.simulation_task->saturated_s == flown.saturated_s);
    CHECK(x.response_task.size() > 0);  // recorded at the lab rate
  }
}

TEST_CASE("the QBall-X4 vehicle refuses a design it cannot fly before compare runs", "[axis_hybrid]") {
  CompareDesign d = qball_lqr_design({});
  // The double integrator x'' = u: an LQR design of two states, too few for the QBall-X4 axis.
  const StateSpace small{(Eigen::MatrixXd(2, 2) << 0, 1, 0, 0).finished(), (Eigen::MatrixXd(2, 1) << 0, 1).finished(),
                         Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Zero(2, 1)};
  CompareDesign two_states = lqr_design(small);
  two_states.vehicle = d.vehicle;
  CompareOptions o;
  o.rates_hz = {500.0};
  o.lab_rate_hz = 500.0;
  CHECK_THROWS_WITH(compare({two_states}, o), Catch::Contains("cannot drive the QBall-X4 simulation"));
  d.vehicle = lab::qball_axis_vehicle(Eigen::MatrixXd::Identity(3, 3), {});
  CHECK_THROWS_WITH(compare({d}, o), Catch::Contains("cannot drive the QBall-X4 simulation"));
}

TEST_CASE("the QBall-X4 designs carry their parameters: the vehicle's and the draws' plants", "[axis_hybrid]") {
  qball::Parameters p;
  p.Kf *= 1.3;  // a model other than Table 3.1
  p.motor_pwm_max = 2.5 * p.hover_command();
  const CompareDesign d = qball_lqr_design(p);
  REQUIRE(d.vehicle);
  // The command limit is the smaller side of this model's motor range about hover.
  REQUIRE(d.vehicle->command_limit);
  CHECK(*d.vehicle->command_limit ==
        Approx(std::min(p.hover_command() - p.pwm_min(), p.pwm_max() - p.hover_command())));
  // Unit scales rebuild the nominal plant; scales multiply delta and Kf.
  CHECK(d.parameter_names == lab::qball_parameter_names());
  const GeneralizedPlant nominal = d.plant_of(Eigen::Vector2d(1.0, 1.0));
  CHECK(nominal.A == d.plant.A);
  CHECK(nominal.B2 == d.plant.B2);
  const qball::Parameters q = lab::scaled_parameters(p, Eigen::Vector2d(0.5, 2.0));
  CHECK(q.delta == 0.5 * p.delta);
  CHECK(q.Kf == 2.0 * p.Kf);
  CHECK(q.m == p.m);
  CHECK(d.plant_of(Eigen::Vector2d(0.5, 2.0)).A == lqr_plant(qball::x_position(q), 1.0).A);
  const qball::Parameters h = lab::scaled_parameters(p, Eigen::Vector2d(1.0, 0.1));  // hover above the motor range
  CHECK(h.Kf == Approx(0.1 * p.Kf));
  CHECK_THROWS_AS(lab::scaled_parameters(p, Eigen::Vector3d(1.0, 1.0, 1.0)), InputError);
  CHECK_THROWS_AS(lab::scaled_parameters(p, Eigen::Vector2d(0.0, 1.0)), InputError);
  qball::Parameters bad = p;
  bad.delta = -1.0;
  CHECK_THROWS_WITH(lab::scaled_parameters(bad, Eigen::Vector2d(1.0, 1.0)), Catch::Contains("nominal parameters"));
  // The vehicle flies this model: a run with the design's parameters equals a direct run.
  CompareOptions o;
  o.simulation_s = 2.0;
  const StateSpace k = compare_stages::static_gain(d.controller.D, 0.002);
  const VehicleRuns runs = d.vehicle->simulate({d, k, o, false});
  lab::QballAxisSetup s;
  s.parameters = p;
  s.duration_s = 2.0;
  CHECK(runs.offset.metrics.peak_u == lab::simulate_qball_axis(k, s).metrics.peak_u);
}
