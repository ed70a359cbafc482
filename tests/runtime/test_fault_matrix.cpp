// The fault matrix of issue 10: real-time flights of `sdtk run demo` (10 s, the waypoint square,
// each waypoint held 2 s) with one fault at t = 3 s. For each: the flight ends as it should
// (duration; the inner node killed: the plant's watchdog), the vehicle stays in its envelope
// (tilt below 0.5 rad), the waypoints reached 2 s or more after the fault are within a stated
// bound, and every node step is in its log. Tagged [faults]: ctest label `faults`, RUN_SERIAL.
// Bounds are physical (the fault-free flight ends each 2 s hold 5-7 cm from its waypoint, the
// set-point ramp takes 1 s of it), not timing: on a machine shared with builds the IMU samples
// themselves come late now and then, which the nodes handle as any other late sample.
#include <catch2/catch.hpp>

#include <csignal>
#include <thread>

#include "node_fixture.h"
#include "sdtk/runtime/csv_log.h"

using namespace sdtk;
using namespace sdtk::runtime;
using namespace std::chrono_literals;

namespace {

constexpr double kFaultAt = 3.0;
constexpr double kTiltLimit = 0.5;    // rad: well inside the 90-degree envelope, about 1.4 x the set-point limit
constexpr double kAfterBound = 0.12;  // m: waypoints 2 s or more after the fault

struct Flight {
  int rc = -1;
  nlohmann::json j;
  std::string errors;
};

Flight fly(test::NodeFixture& f, const std::string& structure, std::vector<std::string> faults) {
  std::vector<std::string> cmd{SDTK_CLI,      "run",
                               "demo",        "--structure",
                               structure,     "--duration",
                               "10",          "--json",
                               "--out",       f.path("out"),
                               "--domain",    std::to_string(150 + getpid() % 50),
                               "--partition", "sdtk-faults-" + std::to_string(getpid())};
  cmd.insert(cmd.end(), faults.begin(), faults.end());
  runtime::ChildProcess p(cmd, f.path("demo.json"), f.path("demo.err"),
                          {"CYCLONEDDS_URI=" + test::loopback_cyclone_config()});
  Flight r;
  r.rc = p.wait(180s);
  r.errors = runtime::read_text_file(f.path("demo.err"));
  const std::string text = runtime::read_text_file(f.path("demo.json"));
  if (!text.empty()) r.j = nlohmann::json::parse(text);
  return r;
}

// Envelope, errors after the fault, logs complete; `fault_end` in plant time.
void check_flight(const Flight& r, double fault_end, const std::vector<std::string>& expected_statuses,
                  double bound = kAfterBound, double tilt_bound = kTiltLimit) {
  INFO(r.errors);
  REQUIRE(r.rc == 0);
  const auto& j = r.j;
  CHECK(j["plant"]["stop_reason"] == "duration");
  CHECK(j["plant"]["max_tilt_rad"].get<double>() < tilt_bound);
  REQUIRE(j["waypoints"].size() == 5);
  for (const auto& w : j["waypoints"]) {
    INFO("waypoint at " << w["t_s"] << " s: " << w["error_m"] << " m; degraded " << j["degraded_s"].dump());
    if (w["t_s"].get<double>() >= fault_end + 2.0 - 1e-6) CHECK(w["error_m"].get<double>() < bound);
  }
  for (const auto& s : expected_statuses) {
    INFO("status " << s << " expected in the plant log; degraded " << j["degraded_s"].dump());
    CHECK(j["degraded_s"].contains(s));
  }
  // Per node (cascade: attitude, position) or the one controller (single).
  std::vector<std::pair<std::string, nlohmann::json>> nodes;
  if (j["controller"].contains("steps")) nodes.emplace_back("controller", j["controller"]);
  else
    for (const auto& [node, summary] : j["controller"].items())
      if (summary.is_object() && summary.contains("steps")) nodes.emplace_back(node, summary);
  CHECK(!nodes.empty());
  for (const auto& [node, summary] : nodes) {
    INFO("node " << node);
    const auto& logs = j["logs"][node];
    const CsvTable log = read_csv_table(logs.is_array() ? logs.back().get<std::string>() : logs.get<std::string>());
    CHECK(log.rows.size() == summary["steps"].get<std::size_t>());
  }
}

// Plant time of the first timed step of the node's last incarnation (a restarted node's return:
// its process start and discovery take 0.1-0.3 s after the restart, more on a loaded machine; its
// steps before its first sample have no plant time, NaN).
double returned_at(const Flight& r, const std::string& node) {
  const CsvTable log = read_csv_table(r.j["logs"][node].back().get<std::string>());
  for (const auto& row : log.rows)
    if (std::isfinite(row[0])) return row[0];
  FAIL("no timed step in the log of " << node);
  return NAN;
}

// The largest horizontal distance (m) the vehicle moved from where it was at plant time `from_s`
// until `to_s`.
double drift_m(const Flight& r, double from_s, double to_s) {
  const CsvTable log = read_csv_table(r.j["logs"]["plant"].get<std::string>());
  const int t = log.column("t"), X = log.column("X"), Y = log.column("Y");
  double X0 = NAN, Y0 = NAN, worst = 0;
  for (const auto& row : log.rows) {
    if (row[t] < from_s || row[t] > to_s) continue;
    if (std::isnan(X0)) X0 = row[X], Y0 = row[Y];
    worst = std::max(worst, std::hypot(row[X] - X0, row[Y] - Y0));
  }
  return worst;
}

}  // namespace

TEST_CASE("faults: cascade, motion capture late by 10, 20, 50 and 100 ms", "[faults]") {
  test::NodeFixture f(1);
  for (const auto& [delay, length] :
       {std::pair{0.01, 0.5}, std::pair{0.02, 1.0}, std::pair{0.05, 1.0}, std::pair{0.1, 2.0}}) {
    INFO("delay " << delay << " s for " << length << " s");
    const Flight r = fly(f, "cascade", {"--delay", fmt::format("{}:{}:{}", kFaultAt, length, delay)});
    check_flight(r, kFaultAt + length, {"compensated"});
  }
}

TEST_CASE("faults: cascade, motion-capture outages of 0.2, 1 and 3 s", "[faults]") {
  test::NodeFixture f(2);
  for (const double length : {0.2, 1.0, 3.0}) {
    INFO("outage " << length << " s");
    const Flight r = fly(f, "cascade", {"--outage", fmt::format("{}:{}", kFaultAt, length)});
    std::vector<std::string> expected{"hold-setpoint"};
    if (length >= 1.0) expected.push_back("level");
    if (length >= 3.0) expected.push_back("descend");
    // After 3 s blind (0.9 s of it descending) the climb back and the dead-reckoning error take longer.
    check_flight(r, kFaultAt + length, expected, length >= 3.0 ? 0.2 : kAfterBound);
  }
}

TEST_CASE("faults: cascade, 5 and 20 percent of the motion-capture samples dropped", "[faults]") {
  test::NodeFixture f(3);
  for (const double p : {0.05, 0.2}) {
    INFO("drop probability " << p);
    check_flight(fly(f, "cascade", {"--drop-probability", fmt::format("{}", p)}), 0.0, {"hold-setpoint"});
  }
}

TEST_CASE("faults: cascade, NaN and Inf bursts in the motion capture", "[faults]") {
  test::NodeFixture f(4);
  // Motion-capture sequence numbers at 100 Hz: 300 is t = 3 s.
  const Flight r = fly(f, "cascade", {"--nan-at", "300,301,302,303,304", "--inf-at", "400,401,402"});
  check_flight(r, 4.1, {"hold-setpoint"});
  CHECK(r.j["controller"]["position"]["rejected_nonfinite"] == 8);
}

TEST_CASE("faults: cascade, the position node killed for 1 s and restarted, stalled for 0.2 s", "[faults]") {
  test::NodeFixture f(5);
  // Without the position node the attitude node brakes the velocity it dead-reckons on board (the
  // vehicle was moving at 0.8 m/s): it stops 0.48 m on (levelled without braking, it coasted
  // 1.05 m to the restart); 2 s after the restart it is back within 0.2 m.
  const Flight killed = fly(f, "cascade", {"--kill-outer-at", fmt::format("{}:1", kFaultAt)});
  check_flight(killed, returned_at(killed, "position"), {"no-setpoint"}, 0.2);
  CHECK(drift_m(killed, kFaultAt, returned_at(killed, "position")) < 0.7);
  CHECK(killed.j["logs"]["position"].size() == 2);
  const Flight stalled = fly(f, "cascade", {"--stall-outer-at", fmt::format("{}:0.2", kFaultAt)});
  check_flight(stalled, kFaultAt + 0.2, {});
}

TEST_CASE("faults: cascade, the attitude node killed: the plant's watchdog stops the flight", "[faults]") {
  test::NodeFixture f(6);
  const Flight r = fly(f, "cascade", {"--kill-inner-at", fmt::format("{}:1", kFaultAt)});
  INFO(r.errors);
  CHECK(r.rc == 4);
  CHECK(r.errors.find("watchdog") != std::string::npos);
  REQUIRE(r.j.is_object());
  CHECK(r.j["plant"]["stop_reason"] == "watchdog");
  const double at = r.j["plant"]["watchdog_at_s"].get<double>();
  CHECK(at > kFaultAt + 0.3 - 0.02);
  CHECK(at < kFaultAt + 0.3 + 0.1);  // the 0.3 s timeout, plus the demo's 5 ms polling and scheduling
  // From 20 ms of silence to the watchdog the vehicle's own leveller flies (before it, the last
  // command held for the 0.3 s tilted the vehicle to 0.82 rad).
  CHECK(r.j["plant"]["leveller_takeovers"].get<long>() >= 1);
  CHECK(r.j["degraded_s"].contains("vehicle-level"));
  CHECK(r.j["plant"]["max_tilt_rad"].get<double>() < kTiltLimit);
}

TEST_CASE("faults: cascade, the attitude node stalled for 0.2 s, and both CPUs loaded", "[faults]") {
  test::NodeFixture f(7);
  // While the attitude node is stopped the vehicle's own leveller flies from 20 ms of silence on
  // (holding the last motor command for the whole stall, as before, tilted it 0.44-0.84 rad);
  // the node's commands take over again when it resumes.
  const Flight stalled = fly(f, "cascade", {"--stall-inner-at", fmt::format("{}:0.2", kFaultAt)});
  check_flight(stalled, kFaultAt + 0.2, {"vehicle-level"});
  // On its return the node answered the newest sample, not the ~100 queued in the 0.2 s (about
  // 200 left in the reader measured; the backlog rule).
  CHECK(stalled.j["controller"]["attitude"]["skipped_backlog"].get<long>() >= 50);
  CHECK(stalled.j["plant"]["leveller_takeovers"].get<long>() >= 1);
  std::vector<std::unique_ptr<runtime::ChildProcess>> busy;
  for (int i = 0; i < 2; ++i)
    busy.push_back(
        std::make_unique<runtime::ChildProcess>(std::vector<std::string>{"sh", "-c", "while :; do :; done"}, ""));
  const Flight loaded = fly(f, "cascade", {});
  busy.clear();  // SIGKILL
  // With both CPUs busy the samples come late all flight (about 1 s of compensated steps) and a
  // waypoint was reached 0.135 m off in one of three session-4 runs: 0.2 m, as for the long faults.
  check_flight(loaded, 0.0, {}, 0.2);
}

// The single structure: one full-state controller (LQR for X and Y, Q = I5, R = 1) reading all
// 15 states from the plant's measurement stream at 500 Hz, its fallback the controller on the
// model's prediction (driven by the saturated commands). Its fault-free flight ends each 2 s hold
// 0.14-0.23 m from the waypoint (the full-state LQR is slower than the cascade's loops), so its
// bound after a fault is that plus a margin.
constexpr double kSingleAfterBound = 0.3;  // m

TEST_CASE("faults: single, measurements late by 10, 20, 50 and 100 ms", "[faults]") {
  test::NodeFixture f(11);
  for (const auto& [delay, length] :
       {std::pair{0.01, 0.5}, std::pair{0.02, 1.0}, std::pair{0.05, 1.0}, std::pair{0.1, 2.0}}) {
    INFO("delay " << delay << " s for " << length << " s");
    const Flight r = fly(f, "single", {"--delay", fmt::format("{}:{}:{}", kFaultAt, length, delay)});
    check_flight(r, kFaultAt + length, {"compensated"}, kSingleAfterBound);
  }
}

TEST_CASE("faults: single, measurement outages of 0.2, 1 and 3 s", "[faults]") {
  test::NodeFixture f(12);
  for (const double length : {0.2, 1.0, 3.0}) {
    INFO("outage " << length << " s");
    const Flight r = fly(f, "single", {"--outage", fmt::format("{}:{}", kFaultAt, length)});
    // 3 s on the prediction alone: the dead-reckoning error (0.3 m measured) is taken out after.
    check_flight(r, kFaultAt + length, {"hold", "safe"}, length >= 3.0 ? 0.4 : kSingleAfterBound);
  }
}

TEST_CASE("faults: single, 5 and 20 percent of the measurements dropped, NaN and Inf bursts", "[faults]") {
  test::NodeFixture f(13);
  for (const double p : {0.05, 0.2}) {
    INFO("drop probability " << p);
    check_flight(fly(f, "single", {"--drop-probability", fmt::format("{}", p)}), 0.0, {"hold"}, kSingleAfterBound);
  }
  // Sequence numbers at 500 Hz: 1500 is t = 3 s.
  const Flight r = fly(f, "single", {"--nan-at", "1500,1501,1502,1503,1504", "--inf-at", "2000,2001,2002"});
  check_flight(r, 4.1, {"hold"}, kSingleAfterBound);
  // Every bad sample the controller judges is refused (the flight checks above: finite commands,
  // the envelope); it takes the newest sample, so on a loaded machine some of a burst are passed
  // over for a newer one (4 of 8 judged in one run), but never a whole burst (10 and 6 ms long).
  CHECK(r.j["plant"]["corrupted"].get<int>() == 8);
  CHECK(r.j["controller"]["rejected_nonfinite"].get<int>() >= 2);
  CHECK(r.j["controller"]["rejected_nonfinite"].get<int>() <= 8);
}

TEST_CASE("faults: single, the controller killed: the plant's watchdog stops the flight", "[faults]") {
  test::NodeFixture f(14);
  const Flight r = fly(f, "single", {"--kill-inner-at", fmt::format("{}:1", kFaultAt)});
  INFO(r.errors);
  CHECK(r.rc == 4);
  REQUIRE(r.j.is_object());
  CHECK(r.j["plant"]["stop_reason"] == "watchdog");
  const double at = r.j["plant"]["watchdog_at_s"].get<double>();
  CHECK(at > kFaultAt + 0.3 - 0.02);
  CHECK(at < kFaultAt + 0.3 + 0.1);
  CHECK(r.j["plant"]["max_tilt_rad"].get<double>() < kTiltLimit);
}

TEST_CASE("faults: single, the controller stalled for 0.2 s, and both CPUs loaded", "[faults]") {
  test::NodeFixture f(15);
  const Flight stalled = fly(f, "single", {"--stall-inner-at", fmt::format("{}:0.2", kFaultAt)});
  check_flight(stalled, kFaultAt + 0.2, {}, kSingleAfterBound);
  CHECK(stalled.j["controller"]["skipped_backlog"].get<long>() >= 50);  // the newest answered (110 measured)
  std::vector<std::unique_ptr<runtime::ChildProcess>> busy;
  for (int i = 0; i < 2; ++i)
    busy.push_back(
        std::make_unique<runtime::ChildProcess>(std::vector<std::string>{"sh", "-c", "while :; do :; done"}, ""));
  const Flight loaded = fly(f, "single", {});
  busy.clear();  // SIGKILL
  check_flight(loaded, 0.0, {}, kSingleAfterBound);
}

TEST_CASE("faults: cascade, a constant motion-capture latency of 20 ms: every inner command timed", "[faults]") {
  test::NodeFixture f(16);
  // The lab's motion capture always arrives late: every set-point is compensated, and so every
  // inner command carries `compensated`; the plant still times each command that answered its
  // IMU sample (counting `ok` alone it timed none and the demo reported no degraded time).
  const Flight r = fly(f, "cascade", {"--mocap-latency", "0.02"});
  check_flight(r, 0.0, {"compensated"});
  const auto& plant = r.j["plant"];
  CHECK(plant["answered"].get<double>() > 0.9 * plant["commands"].get<double>());
  CHECK(plant["latency_ns"]["p50_ns"].get<double>() > 0);
  CHECK(plant["latency_ns"]["p50_ns"].get<double>() < 2e6);  // the IMU sample's answer, not the 20 ms
}
