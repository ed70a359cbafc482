// Injection without DDS Security (issue 11): a second controller, or a second plant, on the
// same domain and partition. Before the pinned peers, the rival controller's safe output
// (0.3 PWM on every channel) flipped the vehicle within 0.2 s and the rival plant's state
// (X = Y = 3 m) was taken as fresh data and flipped it within 0.6 s. Now both nodes take their
// input from one DDS writer, ignore and count a rival while it is alive, and take a new one only
// after the current one has been silent (a restart). The flight is judged by the plant's
// trajectory against the in-process hybrid simulation of the genuine controller.
#include <catch2/catch.hpp>
#include <csignal>
#include <cstdlib>
#include <functional>
#include <thread>

#include "node_fixture.h"
#include "trajectory.h"
#include "sdtk/model/io.h"
#include "sdtk/lab/demo.h"
#include "sdtk/runtime/nodes.h"

using namespace sdtk;
using namespace sdtk::runtime;
using namespace std::chrono_literals;

namespace {

constexpr double kTs = 0.005;
const std::string kRate = "200";
// How far (m) the real-time flight may stray from the hybrid simulation of the genuine loop
// (stalls of a loaded machine delay commands); an obeyed rival moves the vehicle by metres.
constexpr double kFlightTolerance = 0.03;
// The set-point moves to the waypoint over this long (s): a step at once asks for the largest
// tilt just when a loaded machine's stall hurts most (a genuine flight flipped so at t = 0.96 s).
constexpr double kRampS = 1.0;

std::vector<std::string> controller_args(const std::string& controller, const std::string& waypoint,
                                         const std::string& log) {
  return {"--controller",    controller,
          "--rate",          kRate,
          "--priority",      "0",
          "--cpu",           "-2",
          "--waypoints",     waypoint,
          "--waypoint-hold", "100",
          "--waypoint-ramp", fmt::format("{}", kRampS),
          "--log",           log,
          "--json"};
}

// The genuine controller's flight: hover, then a ramp to `waypoint`, compared with the hybrid
// simulation up to plant time until_s.
double worst_deviation(const std::string& controller, const std::string& waypoint, const CsvTable& plant,
                       double until_s) {
  return test::worst_deviation(
      controller, waypoint_schedule(qball::Parameters{}, lab::parse_waypoints(waypoint), 100, kRampS), plant, until_s);
}

// A node's JSON summary without its distributions, for the message of a failed check.
std::string counters(const std::string& path) {
  try {
    auto j = nlohmann::json::parse(read_text_file(path));
    for (const char* k : {"age_ns", "compute_ns", "wake_error_ns", "arrival_wait_ns", "realtime"}) j.erase(k);
    return j.dump();
  } catch (const std::exception&) {
    return "(no summary)";
  }
}

// The demo's LQR controller at the test rate, saved as controller.yaml in the fixture's folder.
std::string saved_demo_controller(const test::NodeFixture& f) {
  const std::string path = f.path("controller.yaml");
  save_controller(path, lab::demo_controller(qball::Parameters{}, lab::DemoDesign::kLqr, kTs));
  return path;
}

// The genuine controller (LQR, to X = 0.1 m; log c.csv) and plant (5 s; plant.csv), and from
// 1.5 s a rival plant 3 m away (rival.csv) publishing fresh measurements at the same rate for
// 2 s; `meanwhile(plant)` runs while the rival flies. The controller is stopped after the plant.
struct RivalPlantFlight {
  int controller_rc, plant_rc, rival_rc;
};
RivalPlantFlight fly_beside_rival_plant(const test::NodeFixture& f,
                                        const std::function<void(runtime::ChildProcess&)>& meanwhile) {
  const std::string controller = saved_demo_controller(f);
  auto ctrl =
      f.start("controller", f.node_command("controller", controller_args(controller, "0.1,0", f.path("c.csv"))));
  auto plant = f.start(
      "plant", f.node_command("plant", {"--rate", kRate, "--duration", "5", "--log", f.path("plant.csv"), "--json"}));
  std::this_thread::sleep_for(1500ms);
  auto rival = f.start("rival", f.node_command("plant", {"--rate", kRate, "--duration", "2", "--initial", "3,3,0",
                                                         "--log", f.path("rival.csv"), "--json"}));
  meanwhile(*plant);
  RivalPlantFlight out{};
  out.rival_rc = rival->wait(60s);
  out.plant_rc = plant->wait(60s);
  ctrl->signal(SIGINT);
  out.controller_rc = ctrl->wait(30s);
  return out;
}

// The controller log's rows computed on a measurement (the others log NaN), each required to be
// the genuine plant's, near the origin (the rival's are at 3 m); returns how many there are.
long fresh_rows_near_origin(const std::string& log_path) {
  const CsvTable c = read_csv_table(log_path);
  const int cx = c.column("X");
  long fresh = 0;
  for (const auto& r : c.rows) {
    if (std::isnan(r[cx])) continue;
    ++fresh;
    REQUIRE(std::abs(r[cx]) < 0.5);
  }
  return fresh;
}

}  // namespace

TEST_CASE("injection: a rival controller is ignored while the pinned one is alive and a restarted one is accepted") {
  test::NodeFixture f(7);
  const std::string controller = saved_demo_controller(f);
  auto first =
      f.start("controller1", f.node_command("controller", controller_args(controller, "0.1,0", f.path("c1.csv"))));
  auto plant = f.start(
      "plant", f.node_command("plant", {"--rate", kRate, "--duration", "60", "--log", f.path("plant.csv"), "--json"}));
  std::this_thread::sleep_for(1500ms);
  // The injection of the issue: every measurement stale, no hold, 0.3 PWM on every channel.
  auto rival =
      f.start("rival", f.node_command("controller", {"--controller", controller, "--rate", kRate, "--priority", "0",
                                                     "--cpu", "-2", "--safe-output", "0.3,0.3,0.3,0.3", "--max-age",
                                                     "1e-9", "--hold-periods", "0", "--duration", "2", "--json"}));
  const int rival_rc = rival->wait(60s);
  // A real restart: the pinned controller dies, a new one (flying to X = 0.3 m) takes over
  // once the old one has been silent for the peer timeout (0.5 s).
  first->signal(SIGKILL);
  first->wait(10s);
  std::this_thread::sleep_for(700ms);
  auto second =
      f.start("controller2", f.node_command("controller", controller_args(controller, "0.3,0", f.path("c2.csv"))));
  std::this_thread::sleep_for(4500ms);
  plant->signal(SIGINT);
  const int plant_rc = plant->wait(30s);
  second->signal(SIGINT);
  const int second_rc = second->wait(30s);
  INFO(f.errors("plant") << f.errors("rival") << f.errors("controller2"));
  REQUIRE(plant_rc == 0);
  REQUIRE(rival_rc == 0);
  REQUIRE(second_rc == 0);
  const auto ps = f.summary("plant"), rs = f.summary("rival");
  // The rival really commanded: one safe output per period, for its 2 s.
  CHECK(rs["safe"].get<long>() > 300);
  // Every one of them reached the plant and was refused (a few may be replaced in the reader's
  // one-sample history before they are taken).
  CHECK(ps["rejected_foreign"].get<long>() > 250);
  CHECK(ps["peer_switches"] == 1);
  // Up to the kill the flight is the genuine controller's alone: within 3 cm of the hybrid
  // simulation (measured 0.07 mm, and 1.3 cm once when the loaded machine stalled the genuine
  // controller during its move); the rival's commands flip the vehicle within 0.2 s.
  const CsvTable c1 = read_csv_table(f.path("c1.csv"));
  const CsvTable log = read_csv_table(f.path("plant.csv"));
  const double killed_at = c1.rows.back()[c1.column("t")];
  // The rival exited before the kill, so its 2 s lie inside the compared flight.
  CHECK(killed_at > 2.0);
  CHECK(worst_deviation(controller, "0.1,0", log, killed_at - 0.05) < kFlightTolerance);
  // The restarted controller's commands are obeyed: the vehicle goes to its set-point.
  const double x_end = log.rows.back()[log.column("X")];
  CHECK(x_end > 0.2);
  CHECK(x_end < 0.4);
}

TEST_CASE("injection: a rival plant is ignored by the controller while the pinned plant is alive") {
  test::NodeFixture f(7);
  // The injection of the issue: a second plant, 3 m away, publishing fresh measurements at the
  // same rate. (With a one-sample reader history its sample, arriving just after each genuine
  // one, displaced it under load; the genuine plant looked silent and the rival was taken.)
  const auto [ctrl_rc, plant_rc, rival_rc] = fly_beside_rival_plant(f, [](runtime::ChildProcess&) {});
  INFO(f.errors("plant") << f.errors("rival") << f.errors("controller"));
  INFO("controller counters: " << counters(f.path("controller.json")));
  REQUIRE(plant_rc == 0);
  REQUIRE(ctrl_rc == 0);
  // The rival flies its own simulation, open loop, on commands meant for the genuine vehicle: it
  // may leave its envelope before its 2 s are up (seen at 0.74 s). Each of its log rows is a
  // measurement it published.
  CHECK((rival_rc == 0 || f.errors("rival").find("left its flight envelope") != std::string::npos));
  const auto rival_samples = static_cast<long>(read_csv_table(f.path("rival.csv")).rows.size());
  CHECK(rival_samples > 100);
  const auto cs = f.summary("controller");
  // All of them reached the controller and were refused (but a few that the next one replaced in
  // the reader's one-sample history before they were taken; measured: all 401).
  CHECK(cs["rejected_foreign"].get<long>() > 0.8 * static_cast<double>(rival_samples));
  CHECK(cs["peer_switches"] == 0);
  // Not a single step was computed from the rival's state.
  fresh_rows_near_origin(f.path("c.csv"));
  const CsvTable log = read_csv_table(f.path("plant.csv"));
  CHECK(worst_deviation(f.path("controller.yaml"), "0.1,0", log, 5.0) < kFlightTolerance);
}

TEST_CASE(
    "injection: the cascade's nodes ignore a rival plant's IMU and motion capture while the pinned plant is alive") {
  test::NodeFixture f(8);
  // The demo's flight file, composed and flown briefly in lockstep to write it.
  const std::string flight = f.path("flight.yaml");
  setenv("CYCLONEDDS_URI", test::loopback_cyclone_config().c_str(), 1);
  const auto composed =
      test::run_cli(fmt::format("run demo --lockstep --duration 0.5 --domain {} --partition {}-compose "
                                "--save-flight {}",
                                f.domain(), f.partition(), flight));
  unsetenv("CYCLONEDDS_URI");
  REQUIRE(composed.exit_code == 0);
  auto attitude = f.start("attitude", f.node_command("attitude", {"--flight", flight, "--priority", "0", "--cpu", "-2",
                                                                  "--json", "--log", f.path("attitude.csv")}));
  auto position =
      f.start("position", f.node_command("position", {"--flight", flight, "--waypoints", "0.1,0", "--waypoint-hold",
                                                      "100", "--json", "--log", f.path("position.csv")}));
  auto plant = f.start("plant", f.node_command("plant", {"--structure", "cascade", "--duration", "5", "--log",
                                                         f.path("plant.csv"), "--json"}));
  std::this_thread::sleep_for(1500ms);
  // A second cascade plant 3 m away publishing IMU and motion-capture samples at the same rates.
  auto rival = f.start("rival", f.node_command("plant", {"--structure", "cascade", "--duration", "2", "--initial",
                                                         "3,3,0", "--log", f.path("rival.csv"), "--json"}));
  const int rival_rc = rival->wait(60s);
  const int plant_rc = plant->wait(60s);
  attitude->signal(SIGINT);
  position->signal(SIGINT);
  const int attitude_rc = attitude->wait(30s), position_rc = position->wait(30s);
  INFO(f.errors("plant") << f.errors("rival") << f.errors("attitude") << f.errors("position"));
  REQUIRE(plant_rc == 0);
  REQUIRE(attitude_rc == 0);
  REQUIRE(position_rc == 0);
  CHECK((rival_rc == 0 || f.errors("rival").find("left its flight envelope") != std::string::npos));
  const auto rs = f.summary("rival");
  const auto as = f.summary("attitude"), ps = f.summary("position");
  INFO("rival " << rs["imu_published"] << " IMU, " << rs["mocap_published"] << " motion-capture samples; attitude "
                << as["rejected_foreign"] << ", position " << ps["rejected_foreign"] << " rejected");
  CHECK(rs["imu_published"].get<long>() > 300);
  CHECK(as["rejected_foreign"].get<double>() > 0.8 * rs["imu_published"].get<double>());
  CHECK(ps["rejected_foreign"].get<double>() > 0.8 * rs["mocap_published"].get<double>());
  CHECK(as["peer_switches"] == 0);
  CHECK(ps["peer_switches"] == 0);
  // No step was computed from the rival's state: the position node's logged positions stay near
  // the origin (the rival's are at 3 m), and the genuine vehicle stays level.
  const CsvTable p = read_csv_table(f.path("position.csv"));
  const int px = p.column("X"), py = p.column("Y");
  for (const auto& r : p.rows)
    if (!std::isnan(r[px])) REQUIRE(std::hypot(r[px], r[py]) < 0.5);
  CHECK(f.summary("plant")["max_tilt_rad"].get<double>() < 0.1);
}

TEST_CASE("injection: a rival plant is ignored while the pinned plant pauses for less than the peer timeout") {
  // The arrival watchdog steps when no accepted measurement came within 1.5 periods; it once
  // took the newest sample unjudged, so whenever the genuine plant was late (a loaded machine, a
  // stall) the rival's state was used: a controller log row at the rival's X = 3.09 m with no
  // peer switch. Here the genuine plant is stopped for 0.3 s (under the 0.5 s peer timeout)
  // while the rival publishes every period: each watchdog step must hold or fall back.
  test::NodeFixture f(7);
  const auto flight = fly_beside_rival_plant(f, [](runtime::ChildProcess& plant) {
    std::this_thread::sleep_for(500ms);
    plant.signal(SIGSTOP);
    std::this_thread::sleep_for(300ms);
    plant.signal(SIGCONT);
  });
  const int plant_rc = flight.plant_rc, ctrl_rc = flight.controller_rc;
  INFO(f.errors("plant") << f.errors("rival") << f.errors("controller"));
  INFO("controller counters: " << counters(f.path("controller.json")));
  REQUIRE(plant_rc == 0);
  REQUIRE(ctrl_rc == 0);
  const auto cs = f.summary("controller");
  CHECK(cs["peer_switches"] == 0);
  // The pause was seen: steps without a fresh measurement (60 periods of 5 ms, held then safe).
  CHECK(cs["held"].get<long>() + cs["safe"].get<long>() > 40);
  CHECK(cs["rejected_foreign"].get<long>() > 100);
  CHECK(fresh_rows_near_origin(f.path("c.csv")) > 400);
  // And the genuine vehicle flew on level (the rival's state, taken, tilts it at once).
  CHECK(f.summary("plant")["max_tilt_rad"].get<double>() < 0.1);
}
