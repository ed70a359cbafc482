// sdtk run controller | plant | demo: the Cyclone DDS runtime (runtime/nodes.h, demo.h).
#include <fmt/format.h>
#include <signal.h>
#include <stdlib.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "command_registry.h"
#include "sdtk/model/io.h"
#include "sdtk/runtime/csv_log.h"
#include "sdtk/runtime/demo.h"
#include "sdtk/runtime/nodes.h"
#include "sdtk/runtime/process.h"

namespace sdtk::cli {
namespace {

using namespace sdtk::runtime;

std::atomic<bool> g_stop{false};

void request_stop(int) { g_stop.store(true); }

// SIGINT and SIGTERM end the loop at its next wake-up; the node then prints its summary.
void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = request_stop;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

// Options both nodes take.
struct DdsArgs {
  int domain = -1;
  std::string partition;
  std::string config;
  int priority = -1;
  int cpu = -3;
  bool no_mlock = false;
  double wait_s = 10;
  std::string log;
  bool json = false;
  std::string model;
};

void add_dds_options(CLI::App* sub, DdsArgs& a, bool controller) {
  sub->add_option("--domain", a.domain, "DDS domain id (default 0, or the --dds-config value)");
  sub->add_option("--partition", a.partition, "DDS partition (default sdtk)");
  sub->add_option("--dds-config", a.config, "runtime YAML: domain, partition, reliability, history_depth, "
                                            "max_blocking_s, cyclonedds (XML)")
      ->check(CLI::ExistingFile);
  sub->add_option("--priority", a.priority,
                  fmt::format("SCHED_FIFO priority, 0 = none (default {})", controller ? 80 : 0));
  sub->add_option("--cpu", a.cpu, fmt::format("pin to this CPU; -1 = the last one, -2 = none (default {})",
                                              controller ? -1 : -2));
  sub->add_flag("--no-mlock", a.no_mlock, "do not lock memory");
  sub->add_option("--wait", a.wait_s, "seconds to wait for the other node (lockstep: for each message)")
      ->capture_default_str();
  sub->add_option("--log", a.log, "CSV log of every step (time, sequence, y, u, status, latencies)");
  sub->add_flag("--json", a.json, "print one JSON object (the summary)");
  sub->add_option("--model", a.model, "QBall-X4 parameter YAML (default Table 3.1)")->check(CLI::ExistingFile);
}

NodeConfig node_config(const DdsArgs& a) {
  NodeConfig c = a.config.empty() ? NodeConfig{} : load_node_config(a.config);
  if (a.domain >= 0) c.domain = a.domain;
  if (!a.partition.empty()) c.qos.partition = a.partition;
  return c;
}

RealtimeOptions realtime_options(const DdsArgs& a, RealtimeOptions defaults) {
  if (a.priority >= 0) defaults.fifo_priority = a.priority;
  if (a.cpu != -3) defaults.cpu = a.cpu;
  if (a.no_mlock) defaults.lock_memory = false;
  return defaults;
}

Eigen::VectorXd parse_vector(const std::string& text, const char* option) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      std::size_t used = 0;
      v.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw InputError(fmt::format("{}: '{}' is not a number", option, item));
    }
  }
  return Eigen::Map<Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

// "FROM:FOR" or "FROM:FOR:DELAY" (s) of the fault options.
std::vector<double> parse_window(const std::string& text, std::size_t fields, const char* option) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ':')) v.push_back(parse_vector(item, option)(0));
  if (v.size() != fields) throw InputError(fmt::format("{}: '{}' needs {} numbers separated by ':'", option, text, fields));
  return v;
}

std::vector<long> parse_sequence_list(const std::string& text, const char* option) {
  std::vector<long> out;
  if (text.empty()) return out;
  for (double d : parse_vector(text, option)) out.push_back(std::lround(d));
  return out;
}

// ---------------------------------------------------------------- run controller
struct ControllerArgs {
  DdsArgs dds;
  std::string controller;
  double rate_hz = 500;
  double duration_s = 0;
  bool lockstep = false;
  std::string wake = "arrival";
  int receive_priority = 0;
  int hold_periods = 10;
  std::string safe_output;
  double max_age_s = 0;
  int max_overruns = 50;
  std::string waypoints;
  double waypoint_hold_s = WaypointTask{}.hold_s;  // the task compare simulates
  double waypoint_ramp_s = WaypointTask{}.ramp_s;
};

void print_controller_summary(const ControllerSummary& s, const std::string& file) {
  fmt::print("controller {} at {} Hz: {} steps ({}), stopped by {}\n", file, s.rate_hz, s.steps,
             fmt::format("{} fresh, {} held, {} safe", s.fresh, s.held, s.safe), s.stop_reason);
  fmt::print("  rejected measurements: {} non-finite, {} stale, {} wrong size; {} recoveries\n", s.rejected_nonfinite,
             s.rejected_stale, s.rejected_dimension, s.recoveries);
  fmt::print("  overruns {} (at most {} in a row), missed periods {}, log rows dropped {}\n", s.overruns,
             s.max_consecutive_overruns, s.missed_periods, s.log_dropped);
  fmt::print("  scheduling: {}, memory {}, cpu {}\n", s.realtime.fifo ? fmt::format("SCHED_FIFO {}", s.realtime.priority) : "default",
             s.realtime.memory_locked ? "locked" : "not locked", s.realtime.cpu >= 0 ? std::to_string(s.realtime.cpu) : "any");
  fmt::print("  controller update : {}\n", format_percentiles(s.compute_ns));
  fmt::print("  wake-up error     : {}\n", format_percentiles(s.wake_error_ns));
  fmt::print("  measurement age   : {}\n", format_percentiles(s.age_ns));
  if (s.wake == "phase-lock") fmt::print("  wait for arrival  : {}\n", format_percentiles(s.arrival_wait_ns));
}

void run_controller_command(const ControllerArgs& a) {
  // Everything about the file is checked before any DDS entity exists.
  const ControllerFile file = load_controller(a.controller);
  require_qball_controller(file.controller, a.controller);
  if (!(a.rate_hz > 0)) throw InputError(fmt::format("--rate {} Hz must be positive", a.rate_hz));
  if (std::abs(file.controller.Ts * a.rate_hz - 1.0) > 1e-9)
    throw InputError(fmt::format("{}: Ts = {} s, but --rate {} Hz runs it every {} s; discretize the continuous "
                                 "design for this rate (sdtk c2d --controller CONTINUOUS.yaml --Ts {} --out FILE) "
                                 "or pass --rate {}",
                                 a.controller, file.controller.Ts, a.rate_hz, 1.0 / a.rate_hz, 1.0 / a.rate_hz,
                                 1.0 / file.controller.Ts));
  const qball::Parameters p = model_or_default(a.dds.model);
  std::vector<Setpoint> schedule;
  if (!a.waypoints.empty()) schedule = waypoint_schedule(p, parse_waypoints(a.waypoints), a.waypoint_hold_s,
                                 std::min(a.waypoint_ramp_s, a.waypoint_hold_s / 2));
  else schedule = {{0.0, qball::hover(p).first}};
  ControllerStep step(file.controller, qball::hover(p).second, schedule);

  ControllerNodeOptions o;
  o.dds = node_config(a.dds);
  o.duration_s = a.duration_s;
  o.lockstep = a.lockstep;
  o.wake = parse_controller_wake(a.wake);
  o.receive_fifo_priority = a.receive_priority;
  o.max_age_s = a.max_age_s;
  o.hold_periods = a.hold_periods;
  if (!a.safe_output.empty()) o.safe_output = parse_vector(a.safe_output, "--safe-output");
  o.max_consecutive_overruns = a.max_overruns;
  o.wait_s = a.dds.wait_s;
  o.realtime = realtime_options(a.dds, RealtimeOptions{});
  o.log_path = a.dds.log;

  install_stop_handlers();
  const ControllerSummary s = run_controller_node(step, o, g_stop);
  for (const auto& w : s.realtime.warnings) fmt::print(stderr, "sdtk: warning: {}\n", w);
  if (a.dds.json) {
    auto j = s.to_json();
    j["controller"] = a.controller;
    print_json(j);
  } else {
    print_controller_summary(s, a.controller);
  }
  if (s.stop_reason == "overruns")
    throw Error(fmt::format("stopped: more than {} consecutive overruns at {} Hz (the step does not fit the period)",
                            a.max_overruns, s.rate_hz));
}

// ---------------------------------------------------------------- run plant
struct PlantArgs {
  DdsArgs dds;
  double rate_hz = 500;
  double duration_s = 10;
  bool lockstep = false;
  double noise = 0;
  bool wind = false;
  unsigned seed = 1;
  std::string initial;
  double drop_probability = 0;
  std::string outage, delay, nan_at, inf_at;
};

void run_plant_command(const PlantArgs& a) {
  PlantNodeOptions o;
  o.dds = node_config(a.dds);
  o.parameters = model_or_default(a.dds.model);
  o.rate_hz = a.rate_hz;
  o.duration_s = a.duration_s;
  o.lockstep = a.lockstep;
  o.wait_s = a.dds.wait_s;
  o.noise_std = a.noise;
  o.wind = a.wind;
  o.seed = a.seed;
  o.initial = qball::hover(o.parameters).first;
  if (!a.initial.empty()) {
    const Eigen::VectorXd xyz = parse_vector(a.initial, "--initial");
    if (xyz.size() != 3) throw InputError("--initial: give X,Y,Z in m");
    o.initial = qball::hover(o.parameters, xyz(0), xyz(1), xyz(2)).first;
  }
  o.faults.drop_probability = a.drop_probability;
  if (!a.outage.empty()) {
    const auto w = parse_window(a.outage, 2, "--outage");
    o.faults.outage_from_s = w[0];
    o.faults.outage_for_s = w[1];
  }
  if (!a.delay.empty()) {
    const auto w = parse_window(a.delay, 3, "--delay");
    o.faults.delay_from_s = w[0];
    o.faults.delay_for_s = w[1];
    o.faults.delay_s = w[2];
  }
  o.faults.nan_at = parse_sequence_list(a.nan_at, "--nan-at");
  o.faults.inf_at = parse_sequence_list(a.inf_at, "--inf-at");
  o.realtime = realtime_options(a.dds, RealtimeOptions{0, -2, false});
  o.log_path = a.dds.log;

  install_stop_handlers();
  const PlantSummary s = run_plant_node(o, g_stop);
  if (a.dds.json) {
    print_json(s.to_json());
    return;
  }
  fmt::print("plant at {} Hz{}: {} samples, {} published, {} dropped, {} delayed, {} corrupted; stopped by {}\n",
             a.rate_hz, a.lockstep ? " (lockstep)" : "", s.samples, s.published, s.dropped, s.delayed, s.corrupted,
             s.stop_reason);
  fmt::print("  commands received {}, samples answered {}\n", s.commands, s.answered);
  fmt::print("  final position X {:.4f} m, Y {:.4f} m, Z {:.4f} m\n", s.final_state(0), s.final_state(5), s.final_state(10));
  fmt::print("  sensor-to-command : {}\n", format_percentiles(s.latency_ns));
}

// ---------------------------------------------------------------- run demo
struct DemoArgs {
  std::string controller;
  // With the motor limits of the model the H2 design flips the vehicle on the square (compare's
  // simulation_task; the lockstep demo at 7.1 s), the LQR flies it: the default must fly.
  std::string design = "lqr";
  double rate_hz = 500;
  double duration_s = WaypointTask{}.duration_s();
  bool lockstep = false;
  int domain = 0;
  std::string out_dir;
  std::string save_controller;
  bool json = false;
  std::string model;
};

void run_demo_command(const DemoArgs& a) {
  const qball::Parameters p = model_or_default(a.model);
  if (!(a.rate_hz > 0) || !(a.duration_s > 0)) throw InputError("--rate and --duration must be positive");
  namespace fs = std::filesystem;
  std::string dir = a.out_dir;
  if (dir.empty()) {
    std::string tmpl = (fs::temp_directory_path() / "sdtk-demo-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw Error("cannot create a temporary directory");
    dir = tmpl;
  } else {
    fs::create_directories(dir);
  }
  std::string controller_path = a.controller;
  if (controller_path.empty()) {
    if (a.design != "h2" && a.design != "lqr") throw InputError("--design must be h2 or lqr");
    const ControllerFile f = demo_controller(p, a.design == "h2" ? DemoDesign::kH2 : DemoDesign::kLqr, 1.0 / a.rate_hz);
    controller_path = a.save_controller.empty() ? (fs::path(dir) / "controller.yaml").string() : a.save_controller;
    save_controller(controller_path, f);
  } else {
    require_qball_controller(load_controller(controller_path).controller, controller_path);
  }
  const auto waypoints = waypoint_square();
  const double hold_s = a.duration_s / static_cast<double>(waypoints.size());
  const std::string exe = self_executable();
  const std::string ctrl_log = (fs::path(dir) / "controller.csv").string();
  const std::string plant_log = (fs::path(dir) / "plant.csv").string();
  const std::string ctrl_json = (fs::path(dir) / "controller.json").string();
  const std::string plant_json = (fs::path(dir) / "plant.json").string();
  const std::string domain = std::to_string(a.domain), rate = fmt::format("{}", a.rate_hz);
  std::vector<std::string> ctrl_cmd{exe, "run", "controller", "--controller", controller_path, "--rate", rate,
                                    "--waypoints", "square", "--waypoint-hold", fmt::format("{}", hold_s),
                                    "--domain", domain, "--log", ctrl_log, "--json"};
  std::vector<std::string> plant_cmd{exe, "run", "plant", "--rate", rate, "--duration", fmt::format("{}", a.duration_s),
                                     "--domain", domain, "--log", plant_log, "--json"};
  if (!a.model.empty()) {
    for (auto* c : {&ctrl_cmd, &plant_cmd}) c->insert(c->end(), {"--model", a.model});
  }
  if (a.lockstep) {
    ctrl_cmd.push_back("--lockstep");
    plant_cmd.push_back("--lockstep");
  }
  const std::string ctrl_err = (fs::path(dir) / "controller.err").string();
  const std::string plant_err = (fs::path(dir) / "plant.err").string();
  ChildProcess controller(ctrl_cmd, ctrl_json, ctrl_err);
  ChildProcess plant(plant_cmd, plant_json, plant_err);
  const auto budget = std::chrono::milliseconds(static_cast<long>((a.duration_s * 3 + 30) * 1000));
  const int plant_rc = plant.wait(budget);
  if (!a.lockstep) controller.signal(SIGINT);  // real time: the controller runs until told
  const int ctrl_rc = controller.wait(std::chrono::seconds(15));
  if (plant_rc != 0 || ctrl_rc != 0)
    throw Error(fmt::format("demo: plant exited with {}, controller with {}; see {} and {}:\n{}{}", plant_rc, ctrl_rc,
                            plant_err, ctrl_err, read_text_file(plant_err), read_text_file(ctrl_err)));
  const auto cj = nlohmann::json::parse(read_text_file(ctrl_json));
  const auto pj = nlohmann::json::parse(read_text_file(plant_json));

  // Tracking error per waypoint: the plant's position at the end of each hold.
  const CsvTable plant_rows = read_csv_table(plant_log);
  const int ct = plant_rows.column("t"), cx = plant_rows.column("X"), cy = plant_rows.column("Y");
  nlohmann::json errors = nlohmann::json::array();
  for (std::size_t i = 0; i < waypoints.size(); ++i) {
    const double end = static_cast<double>(i + 1) * hold_s;
    const std::vector<double>* last = nullptr;
    for (const auto& r : plant_rows.rows)
      if (r[ct] <= end + 1e-9) last = &r;
    if (!last) continue;
    const double ex = (*last)[cx] - waypoints[i].first, ey = (*last)[cy] - waypoints[i].second;
    errors.push_back({{"waypoint", {waypoints[i].first, waypoints[i].second}},
                      {"t_s", (*last)[ct]},
                      {"error_m", std::hypot(ex, ey)}});
  }
  if (a.json) {
    print_json({{"controller_file", controller_path}, {"rate_hz", a.rate_hz}, {"duration_s", a.duration_s},
                {"lockstep", a.lockstep}, {"waypoints", errors}, {"controller", cj}, {"plant", pj},
                {"logs", {{"controller", ctrl_log}, {"plant", plant_log}}}});
    return;
  }
  fmt::print("demo: {} at {} Hz{}, {} s, waypoint square of section 5.6 (hold {:.2f} s each)\n", controller_path,
             a.rate_hz, a.lockstep ? " (lockstep)" : "", a.duration_s, hold_s);
  for (const auto& e : errors)
    fmt::print("  waypoint ({:+.1f}, {:+.1f}) m at t = {:6.2f} s: error {:.4f} m\n", e["waypoint"][0].get<double>(),
               e["waypoint"][1].get<double>(), e["t_s"].get<double>(), e["error_m"].get<double>());
  fmt::print("  steps {} ({} fresh, {} held, {} safe), overruns {}, missed periods {}\n", cj["steps"].get<long>(),
             cj["fresh"].get<long>(), cj["held"].get<long>(), cj["safe"].get<long>(), cj["overruns"].get<long>(),
             cj["missed_periods"].get<long>());
  const auto line = [](const nlohmann::json& d) {
    return fmt::format("p50 {}  p90 {}  p99 {}  p99.9 {}  max {}", format_duration_ns(d["p50_ns"]),
                       format_duration_ns(d["p90_ns"]), format_duration_ns(d["p99_ns"]),
                       format_duration_ns(d["p99_9_ns"]), format_duration_ns(d["max_ns"]));
  };
  fmt::print("  sensor-to-command : {}\n", line(pj["latency_ns"]));
  fmt::print("  controller update : {}\n", line(cj["compute_ns"]));
  if (!a.lockstep) fmt::print("  wake-up error     : {}\n", line(cj["wake_error_ns"]));
  fmt::print("  logs: {}, {}\n", ctrl_log, plant_log);
}

void register_run(CLI::App& app) {
  auto* run = app.add_subcommand("run", "Run a controller against the QBall-X4 over Cyclone DDS");
  run->require_subcommand(1);

  auto ca = std::make_shared<ControllerArgs>();
  auto* c = run->add_subcommand("controller", "The controller node: a discrete controller file at the lab rate");
  c->add_option("--controller", ca->controller, "discrete controller file (Ak, Bk, Ck, Dk, Ts)")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--rate", ca->rate_hz, "loop rate, Hz (must be 1 / Ts of the file)")->capture_default_str();
  c->add_option("--duration", ca->duration_s, "stop after S seconds (0: at SIGINT/SIGTERM, lockstep: plant's end)");
  c->add_flag("--lockstep", ca->lockstep, "answer each measurement as it arrives (deterministic tests)");
  c->add_option("--wake", ca->wake,
                "real time: arrival (step in the DDS receive thread), phase-lock (own thread, locked to the "
                "arrivals) or clock (free-running)")
      ->check(CLI::IsMember({"arrival", "phase-lock", "clock"}))
      ->capture_default_str();
  c->add_option("--receive-priority", ca->receive_priority,
                "--wake arrival: SCHED_FIFO priority of Cyclone's receive thread, which runs the step (0: default policy)")
      ->check(CLI::Range(0, 99))
      ->capture_default_str();
  c->add_option("--hold-periods", ca->hold_periods, "periods to hold the last command without fresh data")
      ->capture_default_str();
  c->add_option("--safe-output", ca->safe_output, "commands after the hold, u_theta,u_phi,u_z,u_psi (default hover)");
  c->add_option("--max-age", ca->max_age_s, "older measurements are stale, s (default 3 periods)");
  c->add_option("--max-overruns", ca->max_overruns, "consecutive overruns that stop the loop")->capture_default_str();
  c->add_option("--waypoints", ca->waypoints, "set-points 'x,y;x,y;...' in m, or 'square' (section 5.6)");
  c->add_option("--waypoint-hold", ca->waypoint_hold_s, "seconds per waypoint")->capture_default_str();
  c->add_option("--waypoint-ramp", ca->waypoint_ramp_s,
                "seconds to move the set-point to the next waypoint (at most half the hold)")
      ->capture_default_str();
  add_dds_options(c, ca->dds, true);
  c->callback([ca] { run_controller_command(*ca); });

  auto pa = std::make_shared<PlantArgs>();
  auto* pl = run->add_subcommand("plant", "The QBall-X4 simulator node (nonlinear model, actuator dynamics)");
  pl->add_option("--rate", pa->rate_hz, "measurement rate, Hz")->capture_default_str();
  pl->add_option("--duration", pa->duration_s, "simulated seconds")->capture_default_str();
  pl->add_flag("--lockstep", pa->lockstep, "advance one sample per command");
  pl->add_option("--noise", pa->noise, "measurement noise standard deviation (each output's unit)");
  pl->add_flag("--wind", pa->wind, "wind disturbance (5.80) on X and Y");
  pl->add_option("--seed", pa->seed, "seed of noise, wind and drops")->capture_default_str();
  pl->add_option("--initial", pa->initial, "initial hover position X,Y,Z in m (default 0,0,0)");
  pl->add_option("--drop-probability", pa->drop_probability, "fault: drop each measurement with this probability");
  pl->add_option("--outage", pa->outage, "fault: publish nothing during FROM:FOR (s)");
  pl->add_option("--delay", pa->delay, "fault: measurements sampled in FROM:FOR (s) are published DELAY s late (FROM:FOR:DELAY)");
  pl->add_option("--nan-at", pa->nan_at, "fault: these sequence numbers (comma-separated) carry NaN");
  pl->add_option("--inf-at", pa->inf_at, "fault: these sequence numbers carry +Inf");
  add_dds_options(pl, pa->dds, false);
  pl->callback([pa] { run_plant_command(*pa); });

  auto da = std::make_shared<DemoArgs>();
  auto* d = run->add_subcommand("demo", "Both nodes as processes flying the waypoint square of section 5.6");
  d->add_option("--controller", da->controller, "a full QBall-X4 controller file (default: composed, see --design)")
      ->check(CLI::ExistingFile);
  d->add_option("--design", da->design, "h2 or lqr for X and Y (altitude and yaw: LQR)")->capture_default_str();
  d->add_option("--rate", da->rate_hz, "lab rate, Hz")->capture_default_str();
  d->add_option("--duration", da->duration_s, "flight time, s (each waypoint held a fifth of it)")->capture_default_str();
  d->add_flag("--lockstep", da->lockstep, "lockstep instead of real time");
  d->add_option("--domain", da->domain, "DDS domain id")->capture_default_str();
  d->add_option("--out-dir", da->out_dir, "directory of the logs and the controller file (default: a new temporary one)");
  d->add_option("--save-controller", da->save_controller, "write the composed controller file here");
  d->add_option("--model", da->model, "QBall-X4 parameter YAML (default Table 3.1)")->check(CLI::ExistingFile);
  d->add_flag("--json", da->json, "print one JSON object");
  d->callback([da] { run_demo_command(*da); });
}

SDTK_REGISTER_COMMANDS(register_run);

}  // namespace
}  // namespace sdtk::cli
