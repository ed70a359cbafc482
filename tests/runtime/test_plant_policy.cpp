// The plant node's fault schedule and command intake without DDS or processes
// (plant_policy.h).
#include <catch2/catch.hpp>
#include <cmath>

#include "sdtk/runtime/plant_policy.h"

using namespace sdtk;
using namespace sdtk::runtime;

TEST_CASE("fault schedule: listed samples are corrupted and windows drop or delay by plant time") {
  PlantFaults f;
  f.nan_at = {3};
  f.inf_at = {5};
  f.outage_from_s = 1.0;
  f.outage_for_s = 0.5;
  f.delay_from_s = 2.0;
  f.delay_for_s = 1.0;
  f.delay_s = 0.04;
  FaultSchedule schedule(f, false, 0.0);
  std::mt19937_64 rng(1);
  CHECK(std::isnan(schedule.fate(3, 0.0, rng).corrupt_with));
  CHECK(schedule.fate(5, 0.0, rng).corrupt_with == INFINITY);
  CHECK_FALSE(schedule.fate(4, 0.0, rng).corrupted());
  CHECK(schedule.fate(4, 0.999, rng).dropped == false);
  CHECK(schedule.fate(4, 1.0, rng).dropped);  // the window is [from, from + for)
  CHECK_FALSE(schedule.fate(4, 1.5, rng).dropped);
  const SampleFate late = schedule.fate(4, 2.5, rng);
  CHECK(late.delayed);
  CHECK(late.delay_s == 0.04);
  CHECK_FALSE(schedule.fate(4, 3.0, rng).delayed);
  SECTION("the motion-capture latency adds to every sample, the window's delay to its own") {
    FaultSchedule cascade(f, false, 0.03);
    CHECK(cascade.fate(4, 0.0, rng).delay_s == Approx(0.03));
    CHECK_FALSE(cascade.fate(4, 0.0, rng).delayed);
    CHECK(cascade.fate(4, 2.5, rng).delay_s == Approx(0.07));
  }
  SECTION("lockstep: nothing is delayed, a drop is still a drop (sent empty by the node)") {
    FaultSchedule lockstep(f, true, 0.03);
    const SampleFate a = lockstep.fate(4, 2.5, rng), b = lockstep.fate(4, 1.2, rng);
    CHECK(a.delay_s == 0.0);
    CHECK_FALSE(a.delayed);
    CHECK(b.dropped);
  }
}

TEST_CASE("fault schedule: the drop probability holds over many samples and one seed repeats") {
  PlantFaults f;
  f.drop_probability = 0.2;
  FaultSchedule schedule(f, false, 0.0);
  std::mt19937_64 rng(42), again(42);
  const int n = 20000;
  int dropped = 0;
  std::vector<bool> first;
  for (int k = 0; k < n; ++k) {
    first.push_back(schedule.fate(k, 0.001 * k, rng).dropped);
    dropped += first.back();
  }
  // binomial: s.d. sqrt(n p (1 - p)) = 57; 5 s.d.
  CHECK(std::abs(dropped - 0.2 * n) < 5 * 57);
  FaultSchedule repeat(f, false, 0.0);
  for (int k = 0; k < 200; ++k) CHECK(repeat.fate(k, 0.001 * k, again).dropped == first[k]);
}

TEST_CASE("command intake: only well-formed finite commands apply and the watchdog starts with the first") {
  const qball::Input hover = qball::Input::Constant(0.05);
  CommandIntake intake(hover, 77, 0.3);
  CHECK(intake.status() == static_cast<unsigned>(CommandStatus::kSafe));
  CHECK_FALSE(intake.watchdog_expired(10'000'000'000));  // nothing received yet: never
  Command c{};
  c.n_inputs = qball::kInputs;
  for (int i = 0; i < qball::kInputs; ++i) c.u[i] = 0.06;
  c.measurement_source = 77;
  c.measurement_seq = 9;
  c.status = static_cast<unsigned>(CommandStatus::kOk);
  CHECK(intake.apply(c, 1'000'000'000, 1.5e6, 9));  // answers sample 9 of this plant
  CHECK(intake.input()(0) == 0.06);
  CHECK(intake.last_latency_ns() == 1.5e6);
  CHECK_FALSE(intake.apply(c, 1'000'000'000, std::nan(""), 10));  // applied, but answers another
  CHECK(intake.last_latency_ns() == 1.5e6);                       // NaN: keeps the last latency
  Command other = c;
  other.measurement_source = 78;
  CHECK_FALSE(intake.apply(other, 1'000'000'000, std::nan(""), 9));
  Command nan = c;
  nan.u[2] = std::nan("");
  CHECK_FALSE(intake.apply(nan, 1'100'000'000, std::nan(""), 9));
  CHECK(std::isfinite(intake.input()(2)));  // not applied
  Command short_cmd = c;
  short_cmd.n_inputs = 3;
  short_cmd.u[0] = 0.9;
  CHECK_FALSE(intake.apply(short_cmd, 1'200'000'000, std::nan(""), 9));
  CHECK(intake.input()(0) == 0.06);
  // the malformed ones still count as signs of life for the watchdog
  CHECK_FALSE(intake.watchdog_expired(1'200'000'000 + 300'000'000));
  CHECK(intake.watchdog_expired(1'200'000'000 + 300'000'001));
  CommandIntake off(hover, 77, 0.0);
  off.apply(c, 0, std::nan(""), 9);
  CHECK_FALSE(off.watchdog_expired(1'000'000'000'000));
}
