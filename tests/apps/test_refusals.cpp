// The command line never ignores what it is told (issue 13 item 3), the rows the part tests
// (tests/<part>/test_cli_inputs.cpp) did not have: an option that does not apply or is out of
// range is a usage error (exit 1) naming it, before any file is read, any DDS entity exists
// or anything is written. Every row also gets --out (or -o) with a fresh path that must not exist
// afterwards.
#include <catch2/catch.hpp>

#include "cli_support.h"

using sdtk::test::check_refusals;

namespace {

const sdtk::test::Scratch& scratch() {
  static const sdtk::test::Scratch s("sdtk_apps_refusals_");
  return s;
}

const char* kProblem = "A: [[0, 1], [0, 0]]\nB: [[0], [1]]\nQ: [[1, 0], [0, 1]]\nR: [[1]]\n";

}  // namespace

TEST_CASE("A model file beside the file that replaces the built-in default is refused by every command") {
  const auto model = scratch().file("m.yaml", "parameters:\n  Kf: 100\n");
  const auto plant = scratch().file("p.yaml", "A: [[0, 1], [0, 0]]\nB: [[0], [1]]\nC: [[1, 0]]\n");
  const auto problem = scratch().file("problem.yaml", kProblem);
  const auto gplant =
      scratch().file("g.yaml", "A: [[-1]]\nB1: [[1]]\nB2: [[1]]\nC1: [[1]]\nC2: [[1]]\nD12: [[1]]\nD21: [[1]]\n");
  const std::string m = " --model " + model;
  // c2d, lqr, dlqr, lqrd, h2, lqe and h2norm are rows of the part tests; these are the others.
  check_refusals(scratch(),
                 {
                     {"dare --model with --problem", "dare --problem " + problem + m, 1, {"--model", "--problem"}},
                     {"dlqe --model with --plant", "dlqe --Ts 0.01 --plant " + plant + m, 1, {"--model", "--plant"}},
                     {"kalmd --model with --plant", "kalmd --Ts 0.01 --plant " + plant + m, 1, {"--model", "--plant"}},
                     {"hinfnorm --model with --plant", "hinfnorm --plant " + gplant + m, 1, {"--model", "--plant"}},
                     {"compare --model with --plant",
                      "compare --no-simulation --rates 500 --plant " + plant + m,
                      1,
                      {"--model", "--plant", "linear plant"}},
                 });
}

TEST_CASE("compare refuses what its simulation or the QBall-X4 task would not use") {
  const auto plant = scratch().file("cp.yaml", "A: [[0, 1], [0, 0]]\nB: [[0], [1]]\n");
  check_refusals(scratch(),
                 {
                     {"--duration with --no-simulation",
                      "compare --rates 500 --no-simulation --duration 3",
                      1,
                      {"--duration", "--no-simulation"}},
                     {"--seed with --no-simulation",
                      "compare --rates 500 --no-simulation --seed 3",
                      1,
                      {"--seed", "--no-simulation"}},
                     {"--max-tilt with --plant",
                      "compare --rates 500 --duration 1 --plant " + plant + " --max-tilt 0.3",
                      1,
                      {"--max-tilt", "--plant"}},
                     {"--max-saturated-fraction with --plant",
                      "compare --rates 500 --duration 1 --plant " + plant + " --max-saturated-fraction 0.2",
                      1,
                      {"--max-saturated-fraction", "--plant"}},
                     {"--max-tilt with --no-simulation",
                      "compare --rates 500 --no-simulation --max-tilt 0.3",
                      1,
                      {"--max-tilt", "--no-simulation"}},
                     {"--max-saturated-fraction with --no-simulation",
                      "compare --rates 500 --no-simulation --max-saturated-fraction 0.2",
                      1,
                      {"--max-saturated-fraction", "--no-simulation"}},
                     {"--accept-unidentifiable without --model",
                      "compare --rates 500 --no-simulation --accept-unidentifiable",
                      1,
                      {"--accept-unidentifiable", "--model"}},
                     {"--max-tilt nan", "compare --rates 500 --max-tilt nan", 1, {"--max-tilt", "not finite"}},
                     {"--max-tilt above 1.5 rad", "compare --rates 500 --max-tilt 2", 1, {"--max-tilt"}},
                     {"--max-saturated-fraction nan",
                      "compare --rates 500 --max-saturated-fraction nan",
                      1,
                      {"--max-saturated-fraction"}},
                 },
                 "--out");
}

TEST_CASE("lqr and dlqr check Bryson's limits as options") {
  check_refusals(scratch(),
                 {
                     {"lqr --x-max nan", "lqr --x-max nan,1,1,1,1 --u-max 1", 1, {"--x-max", "not finite"}},
                     {"lqr --x-max negative", "lqr --x-max -1,1,1,1,1 --u-max 1", 1, {"--x-max", "out of range"}},
                     {"lqr --u-max 0", "lqr --x-max 1,1,1,1,1 --u-max 0", 1, {"--u-max"}},
                     {"lqr --u-max inf", "lqr --x-max 1,1,1,1,1 --u-max inf", 1, {"--u-max"}},
                     {"lqr --x-max without --u-max", "lqr --x-max 1,1,1,1,1", 1, {"--x-max", "--u-max"}},
                     {"dlqr --u-max without --x-max", "dlqr --u-max 1", 1, {"--u-max", "--x-max"}},
                 },
                 "--out");
  // inf leaves a state unweighted, as documented.
  CHECK(sdtk::test::run_cli("lqr --x-max 0.5,inf,0.2,inf,inf --u-max 0.25 --json").exit_code == 0);
}

TEST_CASE("kalmd refuses a sample period out of range as every --Ts does") {
  check_refusals(scratch(), {
                                {"kalmd --Ts -1", "kalmd --Ts -1", 1, {"--Ts", "out of range"}},
                                {"kalmd --Ts 0", "kalmd --Ts 0", 1, {"--Ts"}},
                                {"kalmd --Ts nan", "kalmd --Ts nan", 1, {"--Ts", "not finite"}},
                            });
}

// A node that wrongly accepted one of these would fly: --duration and --wait keep it short.
TEST_CASE("run nodes refuse scheduling and DDS values out of range before any DDS entity exists") {
  const auto k = scratch().file("k.yaml", "Dk: [[1]]\nTs: 0.002\n");
  const std::string controller = "run controller --duration 0.2 --wait 0.1 --controller " + k;
  const std::string flight = " --flight " + scratch().path("never_read_flight.yaml");
  check_refusals(
      scratch(),
      {
          {"controller --priority 200", controller + " --priority 200", 1, {"--priority"}},
          {"controller --priority -1", controller + " --priority -1", 1, {"--priority"}},
          {"controller --cpu -7", controller + " --cpu -7", 1, {"--cpu"}},
          {"controller --domain -1 is not the configuration's domain", controller + " --domain -1", 1, {"--domain"}},
          {"controller --domain 233", controller + " --domain 233", 1, {"--domain"}},
          {"controller --max-overruns 0", controller + " --max-overruns 0", 1, {"--max-overruns"}},
          {"plant --priority 100", "run plant --duration 0.1 --wait 0.1 --priority 100", 1, {"--priority"}},
          {"attitude --duration nan", "run attitude --wait 0.1 --duration nan" + flight, 1, {"--duration"}},
          {"position --duration -1", "run position --wait 0.1 --duration -1" + flight, 1, {"--duration"}},
          {"position --waypoint-hold without --waypoints",
           "run position --wait 0.1 --duration 0.1 --waypoint-hold 3" + flight,
           1,
           {"--waypoint-hold", "--waypoints"}},
          {"position --waypoint-ramp without --waypoints",
           "run position --wait 0.1 --duration 0.1 --waypoint-ramp 1" + flight,
           1,
           {"--waypoint-ramp", "--waypoints"}},
          {"position --waypoint-hold 0",
           "run position --wait 0.1 --waypoints square --waypoint-hold 0" + flight,
           1,
           {"--waypoint-hold"}},
          {"demo --domain 300", "run demo --lockstep --duration 1 --domain 300", 1, {"--domain"}},
          {"demo --drop-probability nan",
           "run demo --lockstep --duration 1 --drop-probability nan",
           1,
           {"--drop-probability", "not finite"}},
          {"bench runtime --domain -3", "bench runtime --duration 0.1 --domain -3", 1, {"--domain"}},
          {"bench runtime --priority 120", "bench runtime --duration 0.1 --priority 120", 1, {"--priority"}},
          {"bench runtime --cpu -2", "bench runtime --duration 0.1 --cpu -2", 1, {"--cpu"}},
          {"bench runtime --placement", "bench runtime --duration 0.1 --placement apart", 1, {"--placement", "apart"}},
          {"bench runtime --cpu offline", "bench runtime --duration 0.1 --cpu 4000", 2, {"--cpu 4000", "online CPU"}},
      });
}

TEST_CASE("run plant refuses real-time faults in lockstep and cascade options without the cascade") {
  const std::string plant = "run plant --duration 0.1 --wait 0.1";
  check_refusals(
      scratch(),
      {
          {"--watchdog with --lockstep", plant + " --lockstep --watchdog 1", 1, {"--watchdog", "--lockstep"}},
          {"--delay with --lockstep", plant + " --lockstep --delay 0:1:0.02", 1, {"--delay", "--lockstep"}},
          {"--mocap-latency with --lockstep",
           plant + " --structure cascade --lockstep --mocap-latency 0.02",
           1,
           {"--mocap-latency", "--lockstep"}},
          {"--imu-outage with --lockstep",
           plant + " --structure cascade --lockstep --imu-outage 0:1",
           1,
           {"--imu-outage", "--lockstep"}},
          {"--outer-rate with the single structure",
           plant + " --outer-rate 100",
           1,
           {"--outer-rate", "--structure cascade"}},
          {"--mocap-latency with the single structure", plant + " --mocap-latency 0", 1, {"--mocap-latency"}},
          {"--imu-outage with the single structure", plant + " --imu-outage 0:1", 1, {"--imu-outage"}},
          {"--watchdog nan", plant + " --watchdog nan", 1, {"--watchdog", "not finite"}},
          {"--mocap-latency nan",
           plant + " --structure cascade --mocap-latency nan",
           1,
           {"--mocap-latency", "not finite"}},
          {"--outer-rate 0", plant + " --structure cascade --outer-rate 0", 1, {"--outer-rate"}},
      });
}

// Each kind of file the commands read refuses an unknown and a duplicate key with file:line
// (exit 2); the part tests have the plant, problem, weights, noise, model and log-mapping files.
TEST_CASE("Every kind of input file names an unknown or duplicate key with file and line") {
  const auto gplant = scratch().file("gdup.yaml",
                                     "A: [[-1]]\nB1: [[1]]\nB2: [[1]]\nC1: [[1]]\nC2: [[1]]\nD12: [[1]]\n"
                                     "D21: [[1]]\nB1: [[2]]\n");
  const auto controller = scratch().file("kunk.yaml", "Dk: [[1]]\nts: 0\n");
  const auto controller_dup = scratch().file("kdup.yaml", "Dk: [[1]]\nTs: 0\nDk: [[2]]\n");
  const auto lyap = scratch().file("lunk.yaml", "A: [[-1]]\nQ: [[1]]\nR: [[1]]\n");
  const auto lyap_dup = scratch().file("ldup.yaml", "A: [[-1]]\nQ: [[1]]\nA: [[-2]]\n");
  const auto dds = scratch().file("dunk.yaml", "domain: 3\ndomian: 4\n");
  const auto dds_dup = scratch().file("ddup.yaml", "domain: 3\npartition: a\ndomain: 4\n");
  const auto flight = scratch().file("funk.yaml", "inner_rate_hz: 500\nspeed: 3\n");
  check_refusals(
      scratch(),
      {
          {"generalized plant duplicate",
           "h2 --plant " + gplant,
           2,
           {gplant + ":8: duplicate key 'B1' (first at line 2)"}},
          {"controller unknown",
           "c2d --Ts 0.01 --controller " + controller,
           2,
           {controller + ":2: unknown key 'ts'", "Ts"}},
          {"controller duplicate",
           "c2d --Ts 0.01 --controller " + controller_dup,
           2,
           {controller_dup + ":3: duplicate key 'Dk'"}},
          {"lyap problem unknown", "lyap --problem " + lyap, 2, {lyap + ":3: unknown key 'R'", "A, Q, B, E"}},
          {"lyap problem duplicate", "dlyap --problem " + lyap_dup, 2, {lyap_dup + ":3: duplicate key 'A'"}},
          {"runtime config unknown",
           "run plant --duration 0.1 --wait 0.1 --dds-config " + dds,
           2,
           {dds, "line 2", "unknown key 'domian'"}},
          {"runtime config duplicate",
           "run plant --duration 0.1 --wait 0.1 --dds-config " + dds_dup,
           2,
           {dds_dup + ":3: duplicate key 'domain'"}},
          {"flight file unknown",
           "run attitude --duration 0.1 --wait 0.1 --flight " + flight,
           2,
           {flight, "line 2", "unknown key 'speed'"}},
      });
}
