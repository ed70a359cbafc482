// Both nodes as processes over Cyclone DDS (loopback): lockstep equality with the in-process
// hybrid simulation, real time, and the fault handling. No latency is asserted here.
#include <catch2/catch.hpp>
#include <csignal>
#include <thread>

#include "node_fixture.h"
#include "sdtk/model/io.h"
#include "sdtk/lab/demo.h"
#include "sdtk/runtime/nodes.h"

using namespace sdtk;
using namespace sdtk::runtime;
using namespace std::chrono_literals;

namespace {

constexpr double kTs = 0.005;  // 200 Hz keeps the tests short on a shared machine
const std::string kRate = "200";

std::string write_demo_controller(const test::NodeFixture& f, lab::DemoDesign design = lab::DemoDesign::kH2) {
  const std::string path = f.path("controller.yaml");
  save_controller(path, lab::demo_controller(qball::Parameters{}, design, kTs));
  return path;
}

// Real-time controller options for tests: no SCHED_FIFO or pinning (other suites share the CPUs).
std::vector<std::string> realtime_controller_args(const std::string& controller, const std::string& log,
                                                  const std::string& duration) {
  return {"--controller", controller, "--rate", kRate, "--duration",  duration, "--log",           log,  "--json",
          "--priority",   "0",        "--cpu",  "-2",  "--waypoints", "0.1,0",  "--waypoint-hold", "100"};
}

std::vector<int> statuses(const CsvTable& log) {
  std::vector<int> s;
  const int c = log.column("status");
  for (const auto& r : log.rows) s.push_back(static_cast<int>(r[c]));
  return s;
}

// Every executed step is logged once, in order.
void check_every_step_logged(const CsvTable& log, const nlohmann::json& summary) {
  REQUIRE(log.rows.size() == summary["steps"].get<std::size_t>());
  const int c = log.column("step");
  for (std::size_t i = 1; i < log.rows.size(); ++i) REQUIRE(log.rows[i][c] > log.rows[i - 1][c]);
  CHECK(summary["log_dropped"] == 0);
}

}  // namespace

TEST_CASE("lockstep: the DDS closed loop equals the in-process hybrid simulation and reaches the waypoints") {
  test::NodeFixture f(1);
  // The LQR: with the motor limits the H2 design flips the vehicle on the square (compare).
  const std::string controller = write_demo_controller(f, lab::DemoDesign::kLqr);
  const double hold = 6.0;
  const std::string duration = fmt::format("{}", hold * 5);
  auto ctrl =
      f.start("controller",
              f.node_command("controller", {"--controller", controller, "--rate", kRate, "--lockstep", "--waypoints",
                                            "square", "--waypoint-hold", fmt::format("{}", hold), "--waypoint-ramp",
                                            "2", "--log", f.path("controller.csv"), "--json"}));
  auto plant = f.start("plant", f.node_command("plant", {"--rate", kRate, "--duration", duration, "--lockstep", "--log",
                                                         f.path("plant.csv"), "--json"}));
  REQUIRE(plant->wait(120s) == 0);
  REQUIRE(ctrl->wait(30s) == 0);
  INFO(f.errors("controller") << f.errors("plant"));
  const auto cs = f.summary("controller");
  CHECK(cs["stop_reason"] == "plant finished");
  CHECK(cs["held"] == 0);

  const qball::Parameters p;
  ControllerStep step(load_controller(controller).controller, qball::hover(p).second,
                      waypoint_schedule(p, waypoint_square(), hold, 2.0));
  const int samples = static_cast<int>(std::lround(hold * 5 / kTs));
  const auto hybrid = simulate_hybrid(p, step, qball::hover(p).first, samples);
  const CsvTable log = read_csv_table(f.path("controller.csv"));
  REQUIRE(log.rows.size() == hybrid.size());
  const int y0 = log.column("X"), u0 = log.column("u_theta"), t = log.column("t");
  double worst = 0;
  for (std::size_t k = 0; k < hybrid.size(); ++k) {
    REQUIRE(log.rows[k][t] == Approx(hybrid[k].t_s).margin(1e-12));
    for (int i = 0; i < qball::kStates; ++i) worst = std::max(worst, std::abs(log.rows[k][y0 + i] - hybrid[k].y(i)));
    for (int i = 0; i < qball::kInputs; ++i) worst = std::max(worst, std::abs(log.rows[k][u0 + i] - hybrid[k].u(i)));
  }
  CHECK(worst <= 1e-9);
  const auto wps = waypoint_square();
  for (std::size_t i = 0; i < wps.size(); ++i) {
    const auto& row = log.rows[static_cast<std::size_t>(std::lround((i + 1) * hold / kTs))];
    CHECK(std::hypot(row[y0] - wps[i].first, row[y0 + 5] - wps[i].second) < 0.05);
  }
}

TEST_CASE("real time: the loop reaches the waypoints and follows the in-process hybrid simulation") {
  test::NodeFixture f(8);
  // LQR: well damped, so that the small real-time effects (a command applied one transport hop
  // after its sample, clock jitter) stay small; the H2 design's slow oscillation amplifies them.
  const std::string controller = write_demo_controller(f, lab::DemoDesign::kLqr);
  const double hold = 4.0, ramp = 1.0;
  const std::string waypoints = "0.3,0.3;0,0";
  auto ctrl = f.start(
      "controller",
      f.node_command("controller", {"--controller", controller, "--rate", kRate, "--duration", "8.5", "--waypoints",
                                    waypoints, "--waypoint-hold", fmt::format("{}", hold), "--waypoint-ramp",
                                    fmt::format("{}", ramp), "--priority", "0", "--cpu", "-2", "--json"}));
  auto plant = f.start("plant", f.node_command("plant", {"--rate", kRate, "--duration", fmt::format("{}", 2 * hold),
                                                         "--log", f.path("plant.csv"), "--json"}));
  REQUIRE(plant->wait(60s) == 0);
  REQUIRE(ctrl->wait(60s) == 0);
  INFO(f.errors("controller") << f.errors("plant"));
  const auto cs = f.summary("controller");
  CHECK(cs["wake"] == "arrival");

  const qball::Parameters p;
  ControllerStep step(load_controller(controller).controller, qball::hover(p).second,
                      waypoint_schedule(p, lab::parse_waypoints(waypoints), hold, ramp));
  const auto hybrid = simulate_hybrid(p, step, qball::hover(p).first, static_cast<int>(std::lround(2 * hold / kTs)));
  const CsvTable log = read_csv_table(f.path("plant.csv"));
  REQUIRE(log.rows.size() == hybrid.size());
  const int x = log.column("X"), y = log.column("Y");
  double worst = 0;
  for (std::size_t k = 0; k < hybrid.size(); ++k)
    worst = std::max({worst, std::abs(log.rows[k][x] - hybrid[k].y(0)), std::abs(log.rows[k][y] - hybrid[k].y(5))});
  // A lost or late measurement holds one command for a period; a few of them move the path by
  // well under a centimetre (measured here: 0.05 mm).
  CHECK(worst < 0.01);
  const auto wps = lab::parse_waypoints(waypoints);
  for (std::size_t i = 0; i < wps.size(); ++i) {
    const auto& row = log.rows[static_cast<std::size_t>(std::lround((i + 1) * hold / kTs))];
    CHECK(std::hypot(row[x] - wps[i].first, row[y] - wps[i].second) < 0.03);
  }
}

TEST_CASE("real time: each wake mode flies, logs every step and (but the free clock) answers within a period") {
  // "arrival" twice: the second with Cyclone's receive thread, which runs the step, at SCHED_FIFO
  // 50 (or, where that is not permitted, a warning and the default policy).
  const std::string variant =
      GENERATE(std::string("arrival"), std::string("arrival fifo"), std::string("phase-lock"), std::string("clock"));
  const std::string mode = variant.substr(0, variant.find(' '));
  test::NodeFixture f(9);
  const std::string controller = write_demo_controller(f, lab::DemoDesign::kLqr);
  std::vector<std::string> args = realtime_controller_args(controller, f.path("c.csv"), "2.5");
  args.insert(args.end(), {"--wake", mode});
  if (variant == "arrival fifo") args.insert(args.end(), {"--receive-priority", "50"});
  // A free clock answers a sample up to a period late, and with that delay the 200 Hz LQR loop
  // is unstable (seen here: the vehicle flips within a second of a 0.1 m step), which is why
  // it is not the default; it hovers at the set-point it starts on.
  if (mode == "clock") *std::find(args.begin(), args.end(), "0.1,0") = "0,0";
  auto ctrl = f.start("controller", f.node_command("controller", args));
  auto plant = f.start("plant", f.node_command("plant", {"--rate", kRate, "--duration", "2", "--json"}));
  const int plant_rc = plant->wait(60s), ctrl_rc = ctrl->wait(60s);
  INFO(variant << f.errors("controller") << f.errors("plant"));
  REQUIRE(plant_rc == 0);
  REQUIRE(ctrl_rc == 0);
  const auto cs = f.summary("controller"), ps = f.summary("plant");
  CHECK(cs["wake"] == mode);
  CHECK(cs["stop_reason"] == "duration");
  CHECK(cs["fresh"].get<long>() > 300);  // of the 401 samples
  check_every_step_logged(read_csv_table(f.path("c.csv")), cs);
  // Measurement written to command received: one transport hop each way and the update when the
  // step follows the arrival; a free clock adds its phase, up to a period, so no bound there.
  if (mode != "clock") CHECK(ps["latency_ns"]["p50_ns"].get<double>() < 0.5 * kTs * 1e9);
}

TEST_CASE("faults: the plant killed and restarted: hold, safe output, recovery, every step logged") {
  test::NodeFixture f(3);
  const std::string controller = write_demo_controller(f, lab::DemoDesign::kLqr);
  // The controller runs until told (duration 0), so a slow restart on a loaded machine cannot end it first.
  auto ctrl =
      f.start("controller", f.node_command("controller", realtime_controller_args(controller, f.path("c.csv"), "0")));
  {
    auto first = f.start("plant1", f.node_command("plant", {"--rate", kRate, "--duration", "30"}));
    std::this_thread::sleep_for(1500ms);
    first->signal(SIGKILL);
    CHECK(first->wait(10s) == 128 + SIGKILL);
  }
  std::this_thread::sleep_for(500ms);
  auto second = f.start("plant2", f.node_command("plant", {"--rate", kRate, "--duration", "1.5", "--json"}));
  REQUIRE(second->wait(60s) == 0);
  ctrl->signal(SIGINT);
  REQUIRE(ctrl->wait(60s) == 0);
  INFO(f.errors("controller"));
  const auto cs = f.summary("controller");
  CHECK(cs["stop_reason"] == "signal");
  const CsvTable log = read_csv_table(f.path("c.csv"));
  check_every_step_logged(log, cs);
  // After the kill: exactly --hold-periods (10) held steps, then the safe output, then fresh
  // data again from the restarted plant. (Single held steps from clock jitter may come earlier.)
  const auto s = statuses(log);
  const auto first_ok = std::find(s.begin(), s.end(), 0);
  REQUIRE(first_ok != s.end());
  const auto safe = std::find(first_ok, s.end(), 2);
  REQUIRE(safe != s.end());
  REQUIRE(std::distance(first_ok, safe) > 10);
  for (auto it = safe - 10; it != safe; ++it) CHECK(*it == 1);
  CHECK(*(safe - 11) == 0);
  CHECK(std::find(safe, s.end(), 0) != s.end());
  CHECK(cs["recoveries"].get<long>() >= 1);
  // The restarted plant (a new writer) was taken after the pinned one fell silent.
  CHECK(cs["peer_switches"] == 1);
  CHECK(cs["rejected_foreign"] == 0);
  // The safe steps are the controller on the model's prediction (level hover at the predicted
  // position), not a constant command: finite, and not all equal.
  const int uth = log.column("u_theta");
  const auto first_safe = static_cast<std::size_t>(std::distance(s.begin(), safe));
  bool varies = false;
  for (std::size_t k = first_safe; k < first_safe + 20 && k < log.rows.size() && s[k] == 2; ++k) {
    REQUIRE(std::isfinite(log.rows[k][uth]));
    varies = varies || log.rows[k][uth] != log.rows[first_safe][uth];
  }
  CHECK(varies);
}

TEST_CASE("faults: delayed measurements are compensated, dropped ones held, counted and recovered from") {
  test::NodeFixture f(4);
  const std::string controller = write_demo_controller(f, lab::DemoDesign::kLqr);
  auto ctrl =
      f.start("controller", f.node_command("controller", realtime_controller_args(controller, f.path("c.csv"), "3.5")));
  // 0.1 s late during [1, 1.5) s: within the compensation limit (0.15 s), propagated by their age; 30 % dropped.
  auto plant = f.start("plant", f.node_command("plant", {"--rate", kRate, "--duration", "3", "--json", "--delay",
                                                         "1:0.5:0.1", "--drop-probability", "0.3", "--seed", "5"}));
  REQUIRE(plant->wait(60s) == 0);
  REQUIRE(ctrl->wait(60s) == 0);
  INFO(f.errors("controller") << f.errors("plant"));
  const auto cs = f.summary("controller"), ps = f.summary("plant");
  CHECK(ps["delayed"].get<long>() > 50);  // 100 sampled in the window, less the dropped ones
  CHECK(ps["dropped"].get<long>() > 0);
  CHECK(cs["compensated"].get<long>() > 50);
  CHECK(cs["held"].get<long>() > 0);
  CHECK(cs["fresh"].get<long>() > 0);
  CHECK(cs["recoveries"].get<long>() >= 1);
  check_every_step_logged(read_csv_table(f.path("c.csv")), cs);
}

TEST_CASE("faults: NaN and Inf measurements are rejected and never reach the controller state") {
  test::NodeFixture f(5);
  const std::string controller = write_demo_controller(f);
  auto ctrl =
      f.start("controller", f.node_command("controller", {"--controller", controller, "--rate", kRate, "--lockstep",
                                                          "--waypoints", "0.2,0", "--log", f.path("c.csv"), "--json"}));
  auto plant = f.start("plant", f.node_command("plant", {"--rate", kRate, "--duration", "2", "--lockstep", "--json",
                                                         "--nan-at", "50,51", "--inf-at", "120"}));
  const int plant_rc = plant->wait(60s), ctrl_rc = ctrl->wait(30s);
  INFO(f.errors("controller") << f.errors("plant"));
  REQUIRE(plant_rc == 0);
  REQUIRE(ctrl_rc == 0);
  const auto cs = f.summary("controller");
  CHECK(cs["rejected_nonfinite"] == 3);
  CHECK(cs["held"] == 3);
  const CsvTable log = read_csv_table(f.path("c.csv"));
  const auto s = statuses(log);
  CHECK(s[50] == 1);
  CHECK(s[51] == 1);
  CHECK(s[120] == 1);
  CHECK(s[52] == 0);
  const int u0 = log.column("u_theta");
  for (const auto& r : log.rows)
    for (int i = 0; i < qball::kInputs; ++i) REQUIRE(std::isfinite(r[u0 + i]));
  // A held step repeats the previous command exactly.
  CHECK(log.rows[50][u0] == log.rows[49][u0]);
  CHECK(log.rows[51][u0] == log.rows[49][u0]);
}

TEST_CASE("bad controller files are refused before any DDS entity is created") {
  test::NodeFixture f(6);
  const StateSpace good = lab::demo_controller(qball::Parameters{}, lab::DemoDesign::kLqr, kTs).controller;
  StateSpace x_only = good;  // the X block alone: 5 measurements, 1 command
  x_only.D = good.D.topLeftCorner(1, 5);
  x_only.B.resize(0, 5);
  x_only.C.resize(1, 0);
  save_controller(f.path("x_only.yaml"), {x_only, {}});
  StateSpace continuous = good;
  continuous.Ts = 0;
  save_controller(f.path("continuous.yaml"), {continuous, {}});
  save_controller(f.path("good.yaml"), {good, {}});
  // An unusable Cyclone configuration: creating any DDS entity fails with a DDS error (exit 4),
  // so exit 2 with the file's message shows that the check came first.
  setenv("CYCLONEDDS_URI",
         "<CycloneDDS><Domain><General><Interfaces><NetworkInterface address=\"203.0.113.7\"/></Interfaces>"
         "</General></Domain></CycloneDDS>",
         1);
  const auto run = [&](const std::string& file, const std::string& extra = "--rate 200") {
    return test::run_cli("run controller --controller " + f.path(file) +
                             " --duration 1 --priority 0 "
                             "--cpu -2 --domain 3 " +
                             extra,
                         true);
  };
  const auto wrong = run("x_only.yaml");
  CHECK(wrong.exit_code == 2);
  CHECK_THAT(wrong.out, Catch::Contains("reads 5 measurements and writes 1 commands"));
  const auto cont = run("continuous.yaml");
  CHECK(cont.exit_code == 2);
  CHECK_THAT(cont.out, Catch::Contains("continuous") && Catch::Contains("sdtk c2d --controller"));
  const auto rate = run("good.yaml", "--rate 500");
  CHECK(rate.exit_code == 2);
  CHECK_THAT(rate.out, Catch::Contains("Ts = 0.005 s"));
  const auto dds = run("good.yaml");
  unsetenv("CYCLONEDDS_URI");
  CHECK(dds.exit_code == 4);
  CHECK_THAT(dds.out, Catch::Contains("dds_create"));
}

TEST_CASE("an unstable closed loop stops the plant with a clear message instead of hanging the integrator") {
  test::NodeFixture f(2);
  ControllerFile destabilizing = lab::demo_controller(qball::Parameters{}, lab::DemoDesign::kLqr, kTs);
  destabilizing.controller.D *= -1.0;  // positive feedback
  const std::string controller = f.path("positive_feedback.yaml");
  save_controller(controller, destabilizing);
  auto ctrl =
      f.start("controller",
              f.node_command("controller", {"--controller", controller, "--rate", kRate, "--lockstep", "--json"}));
  auto plant = f.start("plant", f.node_command("plant", {"--rate", kRate, "--duration", "30", "--lockstep", "--initial",
                                                         "0.1,0,0", "--json"}));
  const int rc = plant->wait(60s);
  INFO(f.errors("plant"));
  CHECK(rc != 0);
  CHECK_THAT(f.errors("plant"), Catch::Contains("left its flight envelope") && Catch::Contains("unstable"));
  ctrl->signal(SIGTERM);
  ctrl->wait(30s);
}
