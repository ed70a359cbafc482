// The controller node's policy without DDS or processes (controller_policy.h): measurements
// with chosen ages, stamps, values and sources go in; the verdicts, statuses, commands and
// counters come out.
#include <catch2/catch.hpp>
#include <cmath>

#include "sdtk/model/error.h"
#include "sdtk/runtime/controller_policy.h"

using namespace sdtk;
using namespace sdtk::runtime;

namespace {

constexpr double kTs = 0.002;
constexpr std::int64_t kPeriodNs = 2'000'000;

// u = trim + [1 2] (y - r): a static gain, so each command shows the measurement it used.
StateSpace gain() {
  StateSpace k;
  k.A = Eigen::MatrixXd::Zero(0, 0);
  k.B = Eigen::MatrixXd::Zero(0, 2);
  k.C = Eigen::MatrixXd::Zero(1, 0);
  k.D = Eigen::MatrixXd(1, 2);
  k.D << 1.0, 2.0;
  k.Ts = kTs;
  return k;
}

struct Fixture {
  ControllerStep step{gain(), Eigen::VectorXd::Constant(1, 0.5)};
  ControllerNodeOptions options;
  Command cmd{};
  std::int64_t now = 1'000'000'000'000;  // CLOCK_REALTIME of the step, ns
  unsigned long long seq = 0;

  Fixture() {
    options.hold_periods = 3;
    options.safe_output = Eigen::VectorXd::Constant(1, -1.0);
    cmd.n_inputs = 1;
  }
  /// A measurement of (y0, y1) written `age_periods` ago, the next in sequence.
  Measurement sample(double y0, double y1, double age_periods = 0.0, unsigned long long source = 1) {
    Measurement m{};
    m.source = source;
    m.seq = ++seq;
    m.n_outputs = 2;
    m.y[0] = y0;
    m.y[1] = y1;
    m.sample_time_s = static_cast<double>(seq) * kTs;
    m.write_time_ns = now - static_cast<std::int64_t>(age_periods * kPeriodNs);
    return m;
  }
};

}  // namespace

TEST_CASE("controller policy: a fresh measurement drives the controller and is answered") {
  Fixture f;
  ControllerPolicy policy(f.step, f.options);
  const Measurement m = f.sample(0.1, 0.2, 0.3);
  const auto d = policy.step(&m, f.now, f.cmd);
  CHECK(d.verdict == MeasurementVerdict::kUsable);
  CHECK(d.fresh);
  CHECK(d.status == CommandStatus::kOk);
  CHECK(f.cmd.u[0] == Approx(0.5 + 0.1 + 2 * 0.2));
  CHECK(d.age_ns == Approx(0.3 * kPeriodNs));
  CHECK(f.cmd.measurement_seq == m.seq);
  CHECK(f.cmd.step == 0);
  CHECK(f.cmd.status == static_cast<unsigned>(CommandStatus::kOk));
  CHECK(policy.counters().steps == 1);
  CHECK(policy.counters().fresh == 1);
  CHECK(policy.sample_time_s() == m.sample_time_s);
}

TEST_CASE("controller policy: NaN Inf wrong sizes and lost samples never reach the controller") {
  Fixture f;
  f.options.hold_periods = 10;  // all of them within the hold
  ControllerPolicy policy(f.step, f.options);
  const Measurement good = f.sample(0.1, 0.2);
  policy.step(&good, f.now, f.cmd);
  const double last_u = f.cmd.u[0];

  Measurement nan = f.sample(std::nan(""), 0.2);
  CHECK(policy.step(&nan, f.now, f.cmd).verdict == MeasurementVerdict::kNonfinite);
  Measurement inf_time = f.sample(0.3, 0.2);
  inf_time.sample_time_s = INFINITY;
  CHECK(policy.step(&inf_time, f.now, f.cmd).verdict == MeasurementVerdict::kNonfinite);
  Measurement wide = f.sample(0.3, 0.2);
  wide.n_outputs = 3;
  CHECK(policy.step(&wide, f.now, f.cmd).verdict == MeasurementVerdict::kDimension);
  Measurement lost = f.sample(0.0, 0.0);
  lost.n_outputs = 0;
  const auto d = policy.step(&lost, f.now, f.cmd);
  CHECK(d.verdict == MeasurementVerdict::kLost);
  CHECK(f.cmd.measurement_seq == lost.seq);  // answered all the same (lockstep waits for it)
  CHECK_FALSE(d.fresh);
  CHECK(std::isnan(d.age_ns));
  CHECK(f.cmd.u[0] == last_u);  // held: none of them changed the command
  const auto& c = policy.counters();
  CHECK(c.rejected_nonfinite == 2);
  CHECK(c.rejected_dimension == 1);
  CHECK(c.fresh == 1);
  CHECK(c.steps == 5);
}

TEST_CASE("controller policy: stale means not newer than the last of its source or older than the limit") {
  Fixture f;
  ControllerPolicy policy(f.step, f.options);
  CHECK(policy.max_age_ns() == 3 * kPeriodNs);  // without a model: three periods
  const Measurement m = f.sample(0.1, 0.2);
  CHECK(policy.step(&m, f.now, f.cmd).verdict == MeasurementVerdict::kUsable);
  CHECK(policy.step(&m, f.now, f.cmd).verdict == MeasurementVerdict::kStale);  // the same again
  const Measurement old = f.sample(0.1, 0.2, 3.5);
  CHECK(policy.step(&old, f.now, f.cmd).verdict == MeasurementVerdict::kStale);  // too old
  Measurement restarted = f.sample(0.1, 0.2, 0.0, 2);
  restarted.seq = 1;  // a new source starts its count again
  CHECK(policy.step(&restarted, f.now, f.cmd).verdict == MeasurementVerdict::kUsable);
  CHECK(policy.counters().rejected_stale == 2);
  SECTION("lockstep: the age does not count") {
    f.options.lockstep = true;
    ControllerPolicy lockstep(f.step, f.options);
    const Measurement late = f.sample(0.1, 0.2, 50.0);
    CHECK(lockstep.step(&late, f.now, f.cmd).verdict == MeasurementVerdict::kUsable);
  }
}

TEST_CASE("controller policy: hold for hold_periods then the safe output then recovery") {
  Fixture f;
  ControllerPolicy policy(f.step, f.options);
  // before any command: the safe output at once
  CHECK(policy.step(nullptr, f.now, f.cmd).status == CommandStatus::kSafe);
  CHECK(f.cmd.u[0] == -1.0);
  const Measurement m = f.sample(0.1, 0.2);
  policy.step(&m, f.now, f.cmd);
  CHECK(policy.counters().recoveries == 1);
  const double computed = f.cmd.u[0];
  for (int k = 0; k < f.options.hold_periods; ++k) {
    CHECK(policy.step(nullptr, f.now, f.cmd).status == CommandStatus::kHold);
    CHECK(f.cmd.u[0] == computed);
  }
  CHECK(policy.step(nullptr, f.now, f.cmd).status == CommandStatus::kSafe);
  CHECK(f.cmd.u[0] == -1.0);
  const Measurement back = f.sample(0.2, 0.2);
  CHECK(policy.step(&back, f.now, f.cmd).status == CommandStatus::kOk);
  const auto& c = policy.counters();
  CHECK(c.held == 3);
  CHECK(c.safe == 2);
  CHECK(c.recoveries == 2);
  CHECK(c.steps == 7);
  CHECK(f.cmd.step == 6);
}

TEST_CASE("controller policy: with a loop model late samples are compensated and the fallback predicts") {
  Fixture f;
  // x+ = x + [0.1; 0] u: the model's output moves with the command it was given
  StateSpace model;
  model.A = Eigen::MatrixXd::Identity(2, 2);
  model.B = Eigen::MatrixXd(2, 1);
  model.B << 0.1, 0.0;
  model.C = Eigen::MatrixXd::Identity(2, 2);
  model.D = Eigen::MatrixXd::Zero(2, 1);
  model.Ts = kTs;
  f.options.compensation_model = model;
  ControllerPolicy policy(f.step, f.options);
  CHECK(policy.max_age_ns() == static_cast<std::int64_t>(FallbackSettings{}.max_age_s * 1e9));
  for (int k = 0; k < 3; ++k) {
    const Measurement m = f.sample(0.1, 0.2);
    CHECK(policy.step(&m, f.now, f.cmd).status == CommandStatus::kOk);
  }
  // two periods without data, then the sample of two periods ago arrives
  for (int k = 0; k < 2; ++k) CHECK(policy.step(nullptr, f.now, f.cmd).status == CommandStatus::kHold);
  const Measurement late = f.sample(0.1, 0.2, 2.0);
  const auto d = policy.step(&late, f.now, f.cmd);
  CHECK(d.status == CommandStatus::kCompensated);
  CHECK(policy.counters().compensated == 1);
  CHECK(policy.sample_time_s() == Approx(late.sample_time_s + 2 * kTs));
  // the model carried y0 by 0.1 * (u - trim) per period over the two periods since the sample
  // (the held command: u - trim = 0.1 + 2 * 0.2)
  CHECK(policy.used()(0) == Approx(0.1 + 2 * 0.1 * (0.1 + 2 * 0.2)));
  for (int k = 0; k < f.options.hold_periods; ++k)
    CHECK(policy.step(nullptr, f.now, f.cmd).status == CommandStatus::kHold);
  // then the controller on the prediction, on its set-point schedule: a command
  // that is computed (not the constant safe output)
  CHECK(policy.step(nullptr, f.now, f.cmd).status == CommandStatus::kSafe);
  CHECK(f.cmd.u[0] != -1.0);
  CHECK(std::isfinite(f.cmd.u[0]));
}

TEST_CASE("controller policy: options that cannot work are refused with their name") {
  Fixture f;
  f.options.safe_output = Eigen::VectorXd::Constant(2, 0.0);
  CHECK_THROWS_AS(ControllerPolicy(f.step, f.options), InputError);
  f.options.safe_output = Eigen::VectorXd::Constant(1, NAN);
  CHECK_THROWS_WITH(ControllerPolicy(f.step, f.options), Catch::Contains("safe output"));
  f.options.safe_output = Eigen::VectorXd();
  f.options.hold_periods = -1;
  CHECK_THROWS_WITH(ControllerPolicy(f.step, f.options), Catch::Contains("hold periods"));
  f.options.hold_periods = 0;
  f.options.max_consecutive_overruns = 0;
  CHECK_THROWS_WITH(ControllerPolicy(f.step, f.options), Catch::Contains("overrun limit"));
  f.options.max_consecutive_overruns = 1;
  f.options.actuator_model = qball::Parameters{};  // the motors of the QBall-X4: 4 commands, not 1
  CHECK_THROWS_WITH(ControllerPolicy(f.step, f.options), Catch::Contains("actuator model"));
  f.options.actuator_model.reset();
  StateSpace wrong;
  wrong.A = Eigen::MatrixXd::Identity(3, 3);
  wrong.B = Eigen::MatrixXd::Zero(3, 1);
  wrong.C = Eigen::MatrixXd::Identity(3, 3);
  wrong.D = Eigen::MatrixXd::Zero(3, 1);
  wrong.Ts = kTs;
  f.options.compensation_model = wrong;
  CHECK_THROWS_WITH(ControllerPolicy(f.step, f.options), Catch::Contains("compensation model"));
}
