// Fits of the real logs in ../shared/data/real (see its README): a thrust stand pulse test
// with no command column, and a Crazyflie flight log with thrust command and specific force.
#include <catch2/catch.hpp>

#include "sdtk/identify/fit.h"
#include "sdtk/identify/log.h"
#include "support.h"

using namespace sdtk::identify;
using sdtk::test::shared_path;

namespace {

MotorLog thrust_stand(const std::string& command) {
  LogSpec spec;
  spec.kind = LogKind::kStep;
  spec.output_scale = -9.81;  // a scale in kg that thrust lifts: thrust = baseline - reading
  return read_log(shared_path("data/real/thrust_stand_step_" + command + ".csv"), spec);
}

MotorLog crazyflie_flight() {
  LogSpec spec;
  spec.kind = LogKind::kFlight;
  spec.time = "tick";
  spec.time_scale = 1e-3;
  spec.input = "controller.cmd_thrust";
  spec.output = "controller.accelz";
  spec.output_scale = 9.81;  // g to m/s^2
  spec.output_unit = "m/s^2";
  // ticks count from 3.289 s; airborne from 5.0 s to 41.5 s: past the take-off transient
  spec.from_s = 6.0;
  spec.to_s = 41.0;
  return read_log(shared_path("data/real/crazyflie_flight_thrust_accz.csv"), spec);
}

/// The quantity the identifiability criterion compares with FitOptions::max_relative_std.
double relative_std(const Estimate& e) { return std::max(e.std, e.std_colored) / std::abs(e.value); }

}  // namespace

TEST_CASE("thrust stand pulse tests converge from the default start") {
  const auto [command, on, off] = GENERATE(std::make_tuple("0500", 3.71, 5.18), std::make_tuple("1200", 3.12, 4.58),
                                           std::make_tuple("1500", 2.92, 4.38));
  CAPTURE(command);
  const MotorLog log = thrust_stand(command);
  const FitResult r = fit_motor({log});
  CHECK(r.summary.converged());
  CHECK(r.delta.identifiable);
  // identifiable with margin: measured 0.161 / 0.064 / 0.107 (0500 / 1200 / 1500) against 0.255
  CHECK(relative_std(r.delta) < 0.75 * FitOptions{}.max_relative_std);
  // the author of the data quotes a time constant of about 50 ms; two to three samples
  CHECK(1.0 / r.delta.value > 0.01);
  CHECK(1.0 / r.delta.value < 0.1);
  const auto& p = r.logs[0].parameters;
  REQUIRE(p.size() == 4);   // amplitude, offset, step up, step down
  CHECK(p[0].value > 0.5);  // N of thrust
  CHECK(p[2].value == Approx(on).margin(0.05));
  CHECK(p[3].value == Approx(off).margin(0.05));
  CHECK(r.fit_percent > 88.0);
}

TEST_CASE("the three thrust stand logs fitted together share one bandwidth") {
  const FitResult r = fit_motor({thrust_stand("0500"), thrust_stand("1200"), thrust_stand("1500")});
  CHECK(r.summary.converged());
  CHECK(r.parameters == 1 + 3 * 4);
  CHECK(r.delta.identifiable);
  CHECK(relative_std(r.delta) < 0.5 * FitOptions{}.max_relative_std);  // measured 0.096
  for (const auto& single : {"0500", "1200", "1500"}) {
    // each single-log estimate is compatible with the shared one
    const FitResult s = fit_motor({thrust_stand(single)});
    CHECK(std::abs(s.delta.value - r.delta.value) <
          3.0 * std::hypot(s.delta.ci95_high - s.delta.value, r.delta.ci95_high - r.delta.value));
  }
}

TEST_CASE("the flight log's bandwidth is flagged, not given a narrow interval") {
  const MotorLog log = crazyflie_flight();
  CHECK(log.size() > 15000);
  for (const Loss loss : {Loss::kSquared, Loss::kHuber}) {
    FitOptions options;
    options.loss = loss;
    const FitResult r = fit_motor({log}, options);
    CAPTURE(to_string(loss), r.delta.value, r.delta.std, r.delta.std_colored);
    CHECK(r.summary.converged());
    CHECK_FALSE(r.delta.identifiable);
    CHECK_FALSE(r.delta.reason.empty());
    // flagged with margin: measured 0.569 (squared) and 0.764 (Huber) against 0.255; with
    // blocks of 200 to 3200 samples in the colored correction instead of the rule's 1028 the
    // squared-loss value moves from 1.25 to 0.38, still above the threshold
    CHECK(relative_std(r.delta) > 2.0 * FitOptions{}.max_relative_std);
    // the gain is no better determined: 95 % interval [5.4e-5, 2.7e-4], relative 0.34
    CHECK_FALSE(r.Kf.identifiable);
    CHECK(relative_std(r.Kf) > 1.2 * FitOptions{}.max_relative_std);
    CHECK(r.delta.ci95_high - r.delta.ci95_low > r.delta.value);  // wider than the value itself
    // the residual is far from white (vibration, unmodelled dynamics): that is what widens it
    CHECK(r.logs[0].residuals.outside_band > 10);
    if (loss == Loss::kSquared) CHECK(r.delta.std_colored > 2.0 * r.delta.std);
  }
}
