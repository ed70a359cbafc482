// sdtk run controller | plant | demo: the Cyclone DDS runtime (runtime/nodes.h, lab/demo.h).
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
#include <set>
#include <sstream>
#include <thread>
#include <unistd.h>

#include "cli_checks.h"
#include "command_registry.h"
#include "plot_commands.h"
#include "sdtk/discretize/c2d.h"
#include "sdtk/lab/cascade.h"
#include "sdtk/lab/demo.h"
#include "sdtk/lab/demo_flight.h"
#include "sdtk/model/io.h"
#include "sdtk/runtime/cascade.h"
#include "sdtk/runtime/csv_log.h"
#include "sdtk/runtime/flight_figures.h"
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
  std::string secure;         ///< DDS Security directory (sdtk security init)
  double peer_timeout_s = 0;  ///< 0: the configuration's (default 0.5 s)
  std::string role;           ///< the node's identity in the security directory: its command name
  std::string out_dir;        ///< --out: pictures of the flight from --log
};

// --out DIR of a node: the folder is made before the flight, so that a flight is never flown
// into a folder that cannot be made; it needs the log the pictures are drawn from.
std::unique_ptr<OutputFolder> node_out_folder(const DdsArgs& a) {
  if (a.out_dir.empty()) return nullptr;
  if (a.log.empty()) throw CLI::ValidationError("--out", "needs --log FILE (the pictures are drawn from the log)");
  return std::make_unique<OutputFolder>(a.out_dir, "");
}

// After the flight: the pictures of this node's log (the plant's with its summary) into the
// folder; returns the `figures` JSON (null without --out).
nlohmann::json node_figures(const DdsArgs& a, OutputFolder* folder, const nlohmann::json& plant_summary,
                            FlightPictureOptions o = {}) {
  if (!folder) return nullptr;
  FlightLogs logs = read_flight_logs({a.log});
  logs.plant_summary = plant_summary;
  o.parameters = model_or_default(a.model);
  o.title = fmt::format("sdtk run {} (log {})", a.role, a.log);
  nlohmann::json f = write_flight_figures(logs, o, folder->path());
  folder->keep();
  return f;
}

// The waypoints of --waypoints for the pictures (without them: the square over the flight).
void picture_waypoints(FlightPictureOptions& o, const std::string& waypoints, double hold_s, double ramp_s) {
  if (waypoints.empty()) return;
  o.waypoints = lab::parse_waypoints(waypoints);
  o.hold_s = hold_s;
  o.ramp_s = ramp_s;
}

// A node's report after the flight: with --json one object, its summary with `file_key` (the
// file it flew) and the figures; else print_summary(s, file) and the figures' list.
template <class Summary, class Print>
void report_node(const DdsArgs& a, const Summary& s, const char* file_key, const std::string& file,
                 const nlohmann::json& figures, Print print_summary) {
  if (a.json) {
    auto j = s.to_json();
    j[file_key] = file;
    if (!figures.is_null()) j["figures"] = figures;
    print_json(j);
  } else {
    print_summary(s, file);
    if (!figures.is_null()) print_flight_figures(figures);
  }
}

void add_dds_options(CLI::App* sub, DdsArgs& a, bool controller) {
  a.role = sub->get_name();
  sub->add_option(
      "--secure", a.secure,
      fmt::format("DDS Security directory made by 'sdtk security init'; this node uses its '{}' identity", a.role));
  sub->add_option("--peer-timeout", a.peer_timeout_s,
                  "take a new measurement source / command writer only after the current one has been silent this "
                  "long, s (default 0.5)")
      ->check(positive_number());
  // Checked here: a negative id would silently mean the configuration's domain.
  sub->add_option("--domain", a.domain, "DDS domain id (default 0, or the --dds-config value)")
      ->check(CLI::Range(0, kMaxDomainId));
  sub->add_option("--partition", a.partition, "DDS partition (default sdtk)");
  sub->add_option("--dds-config", a.config,
                  "runtime YAML: domain, partition, reliability, history_depth, "
                  "max_blocking_s, cyclonedds (XML)");
  sub->add_option("--priority", a.priority,
                  fmt::format("SCHED_FIFO priority, 0 = none (default {})", controller ? 80 : 0))
      ->check(CLI::Range(0, 99));
  sub->add_option("--cpu", a.cpu,
                  fmt::format("pin to this CPU; -1 = the last one, -2 = none (default {})", controller ? -1 : -2))
      ->check(CLI::Range(-2, 4095));
  sub->add_flag("--no-mlock", a.no_mlock, "do not lock memory");
  sub->add_option("--wait", a.wait_s, "seconds to wait for the other node (lockstep: for each message)")
      ->capture_default_str()
      ->check(positive_number());
  sub->add_option("--log", a.log, "CSV log of every step (time, sequence, y, u, status, latencies)");
  sub->add_option("--out", a.out_dir,
                  "with --log: pictures of the flight from the log into this folder (as plot-flight)");
  sub->add_flag("--json", a.json, "print one JSON object (the summary)");
  sub->add_option("--model", a.model, "QBall-X4 parameter YAML (default Table 3.1)");
}

NodeConfig node_config(const DdsArgs& a) {
  NodeConfig c = a.config.empty() ? NodeConfig{} : load_node_config(a.config);
  if (a.domain >= 0) c.domain = a.domain;
  if (!a.partition.empty()) c.qos.partition = a.partition;
  if (a.peer_timeout_s > 0) c.peer_timeout_s = a.peer_timeout_s;
  if (!a.secure.empty()) c.security = {a.secure, ""};
  c.cyclone_config = secure_cyclone_config(c.cyclone_config, c.security, a.role, c.domain);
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
    double x = 0;
    std::size_t used = 0;
    try {
      x = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    // NaN and Inf are refused here (they reached the nodes: run plant --initial nan,0,0), and
    // an empty item too (parse_window read element 0 of the empty vector of "1::0.5").
    if (item.empty() || used != item.size() || !std::isfinite(x))
      throw InputError(fmt::format("{}: '{}' is not a finite number", option, item));
    v.push_back(x);
  }
  if (v.empty()) throw InputError(fmt::format("{}: '{}' has no numbers", option, text));
  return Eigen::Map<Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

// "FROM:FOR" or "FROM:FOR:DELAY" (s) of the fault options.
std::vector<double> parse_window(const std::string& text, std::size_t fields, const char* option) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ':')) v.push_back(parse_vector(item, option)(0));
  if (v.size() != fields)
    throw InputError(fmt::format("{}: '{}' needs {} numbers separated by ':'", option, text, fields));
  return v;
}

std::vector<long> parse_sequence_list(const std::string& text, const char* option) {
  std::vector<long> out;
  if (text.empty()) return out;
  for (double d : parse_vector(text, option)) {
    // std::lround of a value past long's range is unspecified: sequence numbers are counts.
    if (d < 0 || d > 1e15 || d != std::floor(d))
      throw InputError(fmt::format("{}: {} is not a sequence number (a whole number from 0)", option, d));
    out.push_back(std::lround(d));
  }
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
             fmt::format("{} fresh, {} held, {} safe", s.fresh, s.held, s.safe), to_string(s.stop_reason));
  fmt::print(
      "  rejected measurements: {} non-finite, {} stale, {} wrong size, {} from another plant; {} recoveries, "
      "{} plant restarts taken\n",
      s.rejected_nonfinite, s.rejected_stale, s.rejected_dimension, s.rejected_foreign, s.recoveries, s.peer_switches);
  fmt::print("  overruns {} (at most {} in a row), missed periods {}, log rows dropped {}\n", s.overruns,
             s.max_consecutive_overruns, s.missed_periods, s.log_dropped);
  fmt::print("  scheduling: {}, memory {}, cpu {}\n",
             s.realtime.fifo ? fmt::format("SCHED_FIFO {}", s.realtime.priority) : "default",
             s.realtime.memory_locked ? "locked" : "not locked",
             s.realtime.cpu >= 0 ? std::to_string(s.realtime.cpu) : "any");
  fmt::print("  controller update : {}\n", format_percentiles(s.compute_ns));
  fmt::print("  wake-up error     : {}\n", format_percentiles(s.wake_error_ns));
  fmt::print("  measurement age   : {}\n", format_percentiles(s.age_ns));
  if (s.wake == ControllerWake::kPhaseLock)
    fmt::print("  wait for arrival  : {}\n", format_percentiles(s.arrival_wait_ns));
}

void run_controller_command(const ControllerArgs& a) {
  // Everything about the file is checked before any DDS entity exists.
  const ControllerFile file = load_controller(a.controller);
  lab::require_qball_controller(file.controller, a.controller);
  if (!(a.rate_hz > 0)) throw InputError(fmt::format("--rate {} Hz must be positive", a.rate_hz));
  if (std::abs(file.controller.Ts * a.rate_hz - 1.0) > 1e-9)
    throw InputError(fmt::format(
        "{}: Ts = {} s, but --rate {} Hz runs it every {} s; discretize the continuous "
        "design for this rate (sdtk c2d --controller CONTINUOUS.yaml --Ts {} --out FILE) "
        "or pass --rate {}",
        a.controller, file.controller.Ts, a.rate_hz, 1.0 / a.rate_hz, 1.0 / a.rate_hz, 1.0 / file.controller.Ts));
  const qball::Parameters p = model_or_default(a.dds.model);
  std::vector<Setpoint> schedule;
  if (!a.waypoints.empty())
    schedule = waypoint_schedule(p, lab::parse_waypoints(a.waypoints), a.waypoint_hold_s,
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
  // Without --safe-output the fallback is the controller on the sampled model's prediction.
  if (a.safe_output.empty()) o.compensation_model = c2d(qball::decoupled(p), 1.0 / a.rate_hz, C2dMethod::kZoh);
  o.actuator_model = p;
  o.max_consecutive_overruns = a.max_overruns;
  o.wait_s = a.dds.wait_s;
  o.realtime = realtime_options(a.dds, RealtimeOptions{});
  o.log_path = a.dds.log;

  const auto folder = node_out_folder(a.dds);
  install_stop_handlers();
  const ControllerSummary s = run_controller_node(step, o, g_stop);
  for (const auto& w : s.realtime.warnings) fmt::print(stderr, "sdtk: warning: {}\n", w);
  FlightPictureOptions pictures;
  picture_waypoints(pictures, a.waypoints, a.waypoint_hold_s, a.waypoint_ramp_s);
  report_node(a.dds, s, "controller", a.controller, node_figures(a.dds, folder.get(), nullptr, pictures),
              print_controller_summary);
  if (s.stop_reason == StopReason::kOverruns)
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
  std::string structure = "single";
  double outer_rate_hz = 100;
  double mocap_latency_s = 0;
  std::string imu_outage;
  double watchdog_s = 0;
  std::string flight;  ///< cascade: rates, watchdog and the vehicle's leveller from this flight file
};

void cascade_plant_options(const PlantArgs& a, PlantNodeOptions& o) {
  o.structure = parse_enum(kPlantStructureNames, a.structure, "--structure");
  o.outer_rate_hz = a.outer_rate_hz;
  o.mocap_latency_s = a.mocap_latency_s;
  o.watchdog_s = a.watchdog_s;
  // Before the flight file: an outage given without --flight was once dropped here.
  if (!a.imu_outage.empty()) {
    const auto w = parse_window(a.imu_outage, 2, "--imu-outage");
    o.imu_outage_from_s = w[0];
    o.imu_outage_for_s = w[1];
  }
  if (a.flight.empty()) return;
  o.leveller_flight = load_flight(a.flight);
  o.rate_hz = o.leveller_flight->inner_rate_hz;
  o.outer_rate_hz = o.leveller_flight->outer_rate_hz;
  o.watchdog_s = a.lockstep ? 0.0 : o.leveller_flight->fallback.watchdog_s;
}

void run_plant_command(const PlantArgs& a) {
  PlantNodeOptions o;
  o.rate_hz = a.rate_hz;
  cascade_plant_options(a, o);
  o.dds = node_config(a.dds);
  o.parameters = model_or_default(a.dds.model);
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

  const auto folder = node_out_folder(a.dds);
  install_stop_handlers();
  const PlantSummary s = run_plant_node(o, g_stop);
  const nlohmann::json figures = node_figures(a.dds, folder.get(), s.to_json());
  // The watchdog ends the flight with the summary printed and exit status 4.
  const auto watchdog = [&] {
    if (s.stop_reason == StopReason::kWatchdog)
      throw Error(
          fmt::format("plant: command watchdog: no command for {} s, the last one no longer applied; "
                      "flight stopped at t = {:.3f} s",
                      o.watchdog_s, s.watchdog_at_s));
  };
  if (a.dds.json) {
    auto j = s.to_json();
    if (!figures.is_null()) j["figures"] = figures;
    print_json(j);
    watchdog();
    return;
  }
  fmt::print("plant at {} Hz{}: {} samples, {} published, {} dropped, {} delayed, {} corrupted; stopped by {}\n",
             o.rate_hz, a.lockstep ? " (lockstep)" : "", s.samples, s.published, s.dropped, s.delayed, s.corrupted,
             to_string(s.stop_reason));
  fmt::print(
      "  commands received {}, samples answered {}, rejected from another writer {}, controller restarts "
      "taken {}\n",
      s.commands, s.answered, s.rejected_foreign, s.peer_switches);
  fmt::print("  final position X {:.4f} m, Y {:.4f} m, Z {:.4f} m\n", s.final_state(0), s.final_state(5),
             s.final_state(10));
  fmt::print("  sensor-to-command : {}\n", format_percentiles(s.latency_ns));
  fmt::print("  largest tilt {:.4f} rad\n", s.max_tilt_rad);
  if (o.leveller_flight)
    fmt::print("  vehicle's leveller: {} takeovers, {} samples\n", s.leveller_takeovers, s.leveller_steps);
  if (!figures.is_null()) print_flight_figures(figures);
  watchdog();
}

// ---------------------------------------------------------------- run attitude | position
struct CascadeArgs {
  DdsArgs dds;
  std::string flight;
  double duration_s = 0;
  bool lockstep = false;
  std::string waypoints;
  double waypoint_hold_s = 5;
  double waypoint_ramp_s = 2;
};

void print_cascade_summary(const CascadeNodeSummary& s, const std::string& flight) {
  fmt::print("{} node ({}) at {} Hz: {} steps ({} fresh, {} compensated, {} without a sample), stopped by {}\n", s.node,
             flight, s.rate_hz, s.steps, s.fresh, s.compensated, s.without_sample, to_string(s.stop_reason));
  fmt::print("  rejected samples: {} non-finite, {} stale, {} wrong size; backlog skipped {}; {} recoveries\n",
             s.rejected_nonfinite, s.rejected_stale, s.rejected_dimension, s.skipped_backlog, s.recoveries);
  std::string statuses;
  for (int i = 0; i < kCommandStatuses; ++i)
    if (s.status_steps[i] > 0)
      statuses += fmt::format(" {} {}", to_string(static_cast<CommandStatus>(i)), s.status_steps[i]);
  fmt::print("  steps by status:{}\n", statuses);
  fmt::print("  update            : {}\n", format_percentiles(s.compute_ns));
  fmt::print("  sample age        : {}\n", format_percentiles(s.age_ns));
}

void run_cascade_node_command(const CascadeArgs& a, bool attitude) {
  const FlightFile flight = load_flight(a.flight);
  const qball::Parameters p = model_or_default(a.dds.model);
  CascadeNodeOptions o;
  o.dds = node_config(a.dds);
  o.parameters = p;
  o.duration_s = a.duration_s;
  o.lockstep = a.lockstep;
  o.wait_s = a.dds.wait_s;
  o.realtime = realtime_options(a.dds, attitude ? RealtimeOptions{} : RealtimeOptions{70, -2, true});
  o.log_path = a.dds.log;
  if (!attitude) {
    o.schedule = a.waypoints.empty() ? position_schedule(p, {{0.0, 0.0}}, a.waypoint_hold_s, 0)
                                     : position_schedule(p, lab::parse_waypoints(a.waypoints), a.waypoint_hold_s,
                                                         std::min(a.waypoint_ramp_s, a.waypoint_hold_s / 2));
  }
  const auto folder = node_out_folder(a.dds);
  install_stop_handlers();
  const CascadeNodeSummary s = attitude ? run_attitude_node(flight, o, g_stop) : run_position_node(flight, o, g_stop);
  for (const auto& w : s.realtime.warnings) fmt::print(stderr, "sdtk: warning: {}\n", w);
  FlightPictureOptions pictures;
  pictures.tilt_limit_rad = flight.tilt_limit_rad;
  pictures.max_age_s = flight.fallback.max_age_s;
  if (!attitude) picture_waypoints(pictures, a.waypoints, a.waypoint_hold_s, a.waypoint_ramp_s);
  report_node(a.dds, s, "flight", a.flight, node_figures(a.dds, folder.get(), nullptr, pictures),
              print_cascade_summary);
}

// ---------------------------------------------------------------- run demo
struct DemoArgs {
  std::string structure = "cascade";
  std::string controller, flight, save_flight, save_controller;
  // With the motor limits of the model the single H2 design flips the vehicle on the square
  // (compare's simulation_task; the lockstep demo at 7.1 s), the LQR flies it: the default must fly.
  std::string design = "lqr";
  // LQR attitude loops: with the dynamic H2 ones the fault matrix's 20 % drops tilt the vehicle to
  // 0.78 rad (docs/runtime.md); --inner-design h2 stays available.
  std::string inner_design = "lqr";
  double rate_hz = 500;
  double outer_rate_hz = 100;
  double duration_s = WaypointTask{}.duration_s();
  bool lockstep = false;
  int domain = 0;
  std::string partition;
  std::string out_dir;
  bool json = false;
  std::string model;
  std::string secure;
  // faults (the motion-capture stream in cascade mode)
  double drop_probability = 0;
  double mocap_latency_s = 0;
  std::string outage, delay, nan_at, inf_at, imu_outage;
  std::string kill_outer, kill_inner, stall_outer, stall_inner;
};

// A node the demo may kill (SIGKILL) and restart, or stop (SIGSTOP) and continue, at plant times.
struct DemoNode {
  std::string name;
  std::vector<std::string> command;  // without --log
  std::string dir;
  std::unique_ptr<ChildProcess> process;
  int incarnation = 0;
  std::vector<double> kill, stall;  // {T, FOR} or empty
  int phase = 0;                    // 0 before T, 1 during FOR, 2 after
  std::vector<std::string> logs;

  std::string file(const std::string& ext) const {
    return (std::filesystem::path(dir) /
            (incarnation ? fmt::format("{}.{}.{}", name, incarnation, ext) : name + "." + ext))
        .string();
  }
  void start() {
    std::vector<std::string> cmd = command;
    cmd.insert(cmd.end(), {"--log", file("csv")});
    logs.push_back(file("csv"));
    process = std::make_unique<ChildProcess>(cmd, file("json"), file("err"));
  }
  // Applies the kill or stall schedule at plant time t.
  void at(double t) {
    const std::vector<double>& w = kill.empty() ? stall : kill;
    if (w.empty() || phase == 2) return;
    if (phase == 0 && t >= w[0]) {
      process->signal(kill.empty() ? SIGSTOP : SIGKILL);
      phase = 1;
    } else if (phase == 1 && t >= w[0] + w[1]) {
      if (kill.empty()) {
        process->signal(SIGCONT);
      } else {
        process->wait(std::chrono::seconds(2));
        ++incarnation;
        start();
      }
      phase = 2;
    }
  }
};

// The newest complete row of a CSV log being written (empty while there is none).
std::vector<double> last_row(const std::string& path) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) return {};
  const std::streamoff size = f.tellg();
  const std::streamoff from = std::max<std::streamoff>(0, size - 2048);
  std::string text(static_cast<std::size_t>(size - from), '\0');
  f.seekg(from);
  f.read(text.data(), static_cast<std::streamsize>(text.size()));
  const auto end = text.rfind('\n');
  if (end == std::string::npos || end == 0) return {};
  const auto begin = text.rfind('\n', end - 1);
  if (begin == std::string::npos) return {};
  std::vector<double> row;
  std::stringstream ss(text.substr(begin + 1, end - begin - 1));
  std::string item;
  while (std::getline(ss, item, ',')) row.push_back(std::strtod(item.c_str(), nullptr));
  return row;
}

// The options of one structure only, refused with the other (and those that need real time).
void check_demo_options(const DemoArgs& a, const std::set<std::string>& given) {
  if (a.structure != "cascade" && a.structure != "single")
    throw CLI::ValidationError("--structure", "cascade or single");
  const bool cascade = a.structure == "cascade";
  const std::vector<std::string> cascade_only{"--flight",     "--save-flight",   "--inner-design",   "--outer-rate",
                                              "--imu-outage", "--kill-outer-at", "--stall-outer-at", "--mocap-latency"};
  const std::vector<std::string> single_only{"--controller", "--design", "--save-controller"};
  const std::vector<std::string> realtime_only{"--delay",         "--imu-outage",     "--kill-outer-at",
                                               "--kill-inner-at", "--stall-outer-at", "--stall-inner-at",
                                               "--mocap-latency"};
  for (const auto& o : cascade ? single_only : cascade_only)
    if (given.count(o)) throw CLI::ValidationError(o, fmt::format("does not apply to --structure {}", a.structure));
  if (a.lockstep)
    for (const auto& o : realtime_only)
      if (given.count(o)) throw CLI::ValidationError(o, "needs real time (not --lockstep)");
  if (!(a.rate_hz > 0) || !(a.duration_s > 0) || !(a.outer_rate_hz > 0))
    throw InputError("--rate, --outer-rate and --duration must be positive");
}

std::vector<std::string> demo_fault_args(const DemoArgs& a) {
  std::vector<std::string> f;
  if (a.drop_probability > 0) f.insert(f.end(), {"--drop-probability", fmt::format("{}", a.drop_probability)});
  for (const auto& [flag, v] :
       {std::pair{"--outage", &a.outage}, std::pair{"--delay", &a.delay}, std::pair{"--nan-at", &a.nan_at},
        std::pair{"--inf-at", &a.inf_at}, std::pair{"--imu-outage", &a.imu_outage}})
    if (!v->empty()) f.insert(f.end(), {flag, *v});
  if (a.mocap_latency_s > 0) f.insert(f.end(), {"--mocap-latency", fmt::format("{}", a.mocap_latency_s)});
  return f;
}

// The faults of the flight as given, for the figures' titles ("" without faults).
std::string demo_fault_text(const DemoArgs& a) {
  std::string text;
  for (const auto& f : demo_fault_args(a)) text += " " + f;
  for (const auto& [flag, v] :
       {std::pair{"--kill-outer-at", &a.kill_outer}, std::pair{"--kill-inner-at", &a.kill_inner},
        std::pair{"--stall-outer-at", &a.stall_outer}, std::pair{"--stall-inner-at", &a.stall_inner}})
    if (!v->empty()) text += fmt::format(" {} {}", flag, *v);
  return text;
}

// The demo's nodes: plant first, then the controller, or the attitude and position nodes.
std::vector<DemoNode> demo_nodes(const DemoArgs& a, const std::string& dir, const std::string& file,
                                 double watchdog_s) {
  const std::string exe = self_executable(), domain = std::to_string(a.domain), rate = fmt::format("{}", a.rate_hz);
  const double hold_s = a.duration_s / static_cast<double>(waypoint_square().size());
  std::vector<std::string> common{"--domain", domain, "--json"};
  if (!a.partition.empty()) common.insert(common.end(), {"--partition", a.partition});
  if (!a.model.empty()) common.insert(common.end(), {"--model", a.model});
  if (!a.secure.empty()) common.insert(common.end(), {"--secure", a.secure});
  if (a.lockstep) common.push_back("--lockstep");
  const bool cascade = a.structure == "cascade";
  std::vector<DemoNode> nodes(cascade ? 3 : 2);
  nodes[0].name = "plant";
  // The simulator stands for the vehicle's physics, which no other process delays: SCHED_FIFO 75
  // (between the position node's 70 and the attitude node's 80), its receive thread too. At the
  // default policy, with both CPUs busy, it was seen 0.17-0.42 s late (p99, max), which its
  // watchdog took for a silent attitude node.
  nodes[0].command = {exe, "run", "plant", "--duration", fmt::format("{}", a.duration_s), "--priority", "75"};
  const auto faults = demo_fault_args(a);
  nodes[0].command.insert(nodes[0].command.end(), faults.begin(), faults.end());
  const std::vector<std::string> waypoints{"--waypoints", "square", "--waypoint-hold", fmt::format("{}", hold_s)};
  if (cascade) {
    // The vehicle carries the flight: its rates, its watchdog and its own leveller.
    nodes[0].command.insert(nodes[0].command.end(), {"--structure", "cascade", "--flight", file});
    nodes[1].name = "attitude";
    nodes[1].command = {exe, "run", "attitude", "--flight", file};
    nodes[2].name = "position";
    nodes[2].command = {exe, "run", "position", "--flight", file};
    nodes[2].command.insert(nodes[2].command.end(), waypoints.begin(), waypoints.end());
  } else {
    nodes[0].command.insert(nodes[0].command.end(), {"--rate", rate});
    if (!a.lockstep) nodes[0].command.insert(nodes[0].command.end(), {"--watchdog", fmt::format("{}", watchdog_s)});
    nodes[1].name = "controller";
    nodes[1].command = {exe, "run", "controller", "--controller", file, "--rate", rate};
    nodes[1].command.insert(nodes[1].command.end(), waypoints.begin(), waypoints.end());
  }
  for (auto& n : nodes) {
    n.dir = dir;
    n.command.insert(n.command.end(), common.begin(), common.end());
  }
  const auto window = [](const std::string& text, const char* option) {
    return text.empty() ? std::vector<double>{} : parse_window(text, 2, option);
  };
  nodes[1].kill = window(a.kill_inner, "--kill-inner-at");
  nodes[1].stall = window(a.stall_inner, "--stall-inner-at");
  if (cascade) {
    nodes[2].kill = window(a.kill_outer, "--kill-outer-at");
    nodes[2].stall = window(a.stall_outer, "--stall-outer-at");
  }
  for (const auto& n : nodes)
    if (!n.kill.empty() && !n.stall.empty())
      throw CLI::ValidationError("--kill-*-at, --stall-*-at", "one of them per node");
  return nodes;
}

// The plant time now, for the kill and stall schedules. The log as read lags the flight (its
// writer and this loop are not real-time threads: on a loaded machine a kill asked at 3 s was taken
// at 3.36 s); a real-time plant's time runs with the monotonic clock, so from the earliest sight of
// the log on, the clock gives the time (never behind the log). Lockstep: the log's time.
class PlantClock {
 public:
  explicit PlantClock(bool lockstep) : lockstep_(lockstep) {}
  double now(double log_t_s) {
    if (lockstep_) return log_t_s;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
    origin_s_ = std::min(origin_s_, wall - log_t_s);
    return std::max(log_t_s, wall - origin_s_);
  }

 private:
  bool lockstep_;
  double origin_s_ = INFINITY;  // the wall time of plant time 0, as early as the log showed it
};

// Runs the flight; applies the kill and stall schedules by plant time and shows a live status
// line on a terminal. Returns the plant's exit code.
int fly(std::vector<DemoNode>& nodes, const DemoArgs& a, double hold_s) {
  for (std::size_t i = 1; i < nodes.size(); ++i) nodes[i].start();
  nodes[0].start();
  const bool live = isatty(STDERR_FILENO) != 0;
  const auto waypoints = waypoint_square();
  const auto budget =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<long>((a.duration_s * 3 + 30) * 1000));
  PlantClock clock(a.lockstep);
  while (nodes[0].process->running() && std::chrono::steady_clock::now() < budget) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    const std::vector<double> row = last_row(nodes[0].logs.back());
    if (row.size() < 2 + qball::kStates + qball::kInputs + 1) continue;
    const double t = clock.now(row[0]);
    for (std::size_t i = 1; i < nodes.size(); ++i) nodes[i].at(t);
    if (live) {
      const std::size_t w = std::min(waypoints.size() - 1, static_cast<std::size_t>(t / hold_s));
      const double error = std::hypot(row[2] - waypoints[w].first, row[2 + 5] - waypoints[w].second);
      const auto status = static_cast<CommandStatus>(static_cast<unsigned>(row[2 + qball::kStates + qball::kInputs]));
      fmt::print(stderr, "\r  t {:6.2f} s  waypoint {} ({:+.1f}, {:+.1f})  error {:.3f} m  {:<14}", t, w + 1,
                 waypoints[w].first, waypoints[w].second, error, to_string(status));
    }
  }
  if (live) fmt::print(stderr, "\n");
  return nodes[0].process->wait(std::chrono::seconds(5));
}

// Waypoint errors at the end of each hold and the time spent in each degraded status, from the plant log.
std::pair<nlohmann::json, nlohmann::json> flight_record(const std::string& plant_log, double hold_s, double Ts) {
  const CsvTable rows = read_csv_table(plant_log);
  const int cs = rows.column("status");
  nlohmann::json errors = nlohmann::json::array();
  for (const WaypointError& e : waypoint_errors(rows, waypoint_square(), hold_s))
    errors.push_back({{"waypoint", {e.X_m, e.Y_m}}, {"t_s", e.t_s}, {"error_m", e.error_m}});
  // From the first command computed on a measurement on: the start-up is not a degradation.
  std::array<long, kCommandStatuses> counts{};
  bool flying = false;
  for (const auto& r : rows.rows) {
    const auto st = static_cast<unsigned>(r[cs]);
    flying = flying || (st < counts.size() && computed_on_sample(static_cast<CommandStatus>(st)));
    if (flying && st < counts.size()) ++counts[st];
  }
  nlohmann::json degraded = nlohmann::json::object();
  for (int i = 1; i < kCommandStatuses; ++i)
    if (counts[i] > 0) degraded[to_string(static_cast<CommandStatus>(i))] = static_cast<double>(counts[i]) * Ts;
  return {errors, degraded};
}

void print_demo(const DemoArgs& a, const std::string& file, const nlohmann::json& j, double hold_s) {
  fmt::print("demo ({}): {} at {} Hz{}, {} s, waypoint square of section 5.6 (hold {:.2f} s each)\n", a.structure, file,
             a.rate_hz, a.lockstep ? " (lockstep)" : "", a.duration_s, hold_s);
  for (const auto& e : j["waypoints"])
    fmt::print("  waypoint ({:+.1f}, {:+.1f}) m at t = {:6.2f} s: error {:.4f} m\n", e["waypoint"][0].get<double>(),
               e["waypoint"][1].get<double>(), e["t_s"].get<double>(), e["error_m"].get<double>());
  const auto& pj = j["plant"];
  fmt::print("  plant stopped by {}, largest tilt {:.3f} rad\n", pj["stop_reason"].get<std::string>(),
             pj["max_tilt_rad"].get<double>());
  std::string degraded;
  for (const auto& [k, v] : j["degraded_s"].items()) degraded += fmt::format(" {} {:.3f} s", k, v.get<double>());
  fmt::print("  degraded:{}\n", degraded.empty() ? " none" : degraded);
  for (const auto& [name, c] : j["controller"].items()) {
    if (!c.is_object() || !c.contains("steps")) continue;
    fmt::print("  {}: {} steps, update {}\n", name, c["steps"].get<long>(),
               format_duration_ns(c["compute_ns"]["p50_ns"]));
  }
  fmt::print("  sensor-to-command : p50 {}  p99 {}\n", format_duration_ns(pj["latency_ns"]["p50_ns"]),
             format_duration_ns(pj["latency_ns"]["p99_ns"]));
  fmt::print("  logs in {}\n", j["out_dir"].get<std::string>());
}

// The flight or controller file of the demo (composed and saved unless given). Returns its path.
std::string demo_file(const DemoArgs& a, const qball::Parameters& p, const std::string& dir, double& watchdog_s) {
  namespace fs = std::filesystem;
  if (a.structure == "cascade") {
    if (!a.flight.empty()) {
      watchdog_s = load_flight(a.flight).fallback.watchdog_s;
      return a.flight;
    }
    const FlightFile f = lab::demo_flight(p, a.rate_hz, a.outer_rate_hz, a.inner_design);
    watchdog_s = f.fallback.watchdog_s;
    const std::string path = a.save_flight.empty() ? (fs::path(dir) / "flight.yaml").string() : a.save_flight;
    save_flight(path, f);
    return path;
  }
  watchdog_s = FallbackSettings{}.watchdog_s;
  if (!a.controller.empty()) {
    lab::require_qball_controller(load_controller(a.controller).controller, a.controller);
    return a.controller;
  }
  const ControllerFile f =
      lab::demo_controller(p, parse_enum(lab::kDemoDesignNames, a.design, "--design"), 1.0 / a.rate_hz);
  const std::string path = a.save_controller.empty() ? (fs::path(dir) / "controller.yaml").string() : a.save_controller;
  save_controller(path, f);
  return path;
}

// The pictures of the demo's flight (--out DIR) from all its logs, the plant's summary when it has one.
// Every node's logs (all incarnations) with the plant's summary.
FlightLogs demo_logs(const std::vector<DemoNode>& nodes, const std::string& plant_json) {
  std::vector<std::string> paths;
  for (const auto& n : nodes)
    for (const auto& log : n.logs)
      if (std::filesystem::is_regular_file(log) && std::filesystem::file_size(log) > 0) paths.push_back(log);
  FlightLogs logs = read_flight_logs(paths);
  if (!plant_json.empty()) logs.plant_summary = nlohmann::json::parse(plant_json);
  return logs;
}

nlohmann::json demo_figures(const DemoArgs& a, const std::vector<DemoNode>& nodes, const std::string& plant_json,
                            const std::string& dir, const std::string& file, double hold_s) {
  FlightLogs logs = demo_logs(nodes, plant_json);
  FlightPictureOptions o;
  o.hold_s = hold_s;
  o.parameters = model_or_default(a.model);
  if (a.structure == "cascade") {
    const FlightFile f = load_flight(file);
    o.tilt_limit_rad = f.tilt_limit_rad;
    o.max_age_s = f.fallback.max_age_s;
  }
  o.title = fmt::format("sdtk run demo --structure {}{}{}", a.structure, a.lockstep ? " --lockstep" : " (real time)",
                        demo_fault_text(a));
  return write_flight_figures(logs, o, dir);
}

void run_demo_command(const DemoArgs& args, const std::set<std::string>& given) {
  check_demo_options(args, given);
  DemoArgs a = args;
  if (!a.flight.empty()) {  // the flight file's rates are the flight's
    const FlightFile f = load_flight(a.flight);
    a.rate_hz = f.inner_rate_hz;
    a.outer_rate_hz = f.outer_rate_hz;
  }
  const qball::Parameters p = model_or_default(a.model);
  if (!a.secure.empty()) {  // before anything is written
    const bool cascade = a.structure == "cascade";
    for (const char* node : cascade ? std::vector<const char*>{"plant", "attitude", "position"}
                                    : std::vector<const char*>{"plant", "controller"})
      security_files(a.secure, node);
  }
  OutputFolder folder(a.out_dir, "sdtk-demo-");
  const std::string dir = folder.path();
  double watchdog_s = 0;
  const std::string file = demo_file(a, p, dir, watchdog_s);
  const double hold_s = a.duration_s / static_cast<double>(waypoint_square().size());
  std::vector<DemoNode> nodes = demo_nodes(a, dir, file, watchdog_s);
  const int plant_rc = fly(nodes, a, hold_s);
  folder.keep();  // the flight ran: its logs stay, also when a node failed
  if (!a.lockstep)
    for (std::size_t i = 1; i < nodes.size(); ++i) nodes[i].process->signal(SIGINT);  // real time: run until told
  std::vector<int> rcs{plant_rc};
  for (std::size_t i = 1; i < nodes.size(); ++i) rcs.push_back(nodes[i].process->wait(std::chrono::seconds(15)));
  const std::string plant_json = read_text_file(nodes[0].file("json"));
  const bool watchdog = plant_rc != 0 && plant_json.find("\"watchdog\"") != std::string::npos;
  bool failed = plant_rc != 0 && !watchdog;
  std::string errors;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    if (rcs[i] != 0)
      errors += fmt::format("{} exited with {} ({}):\n{}", nodes[i].name, rcs[i], nodes[i].file("err"),
                            read_text_file(nodes[i].file("err")));
    failed = failed || (i > 0 && rcs[i] != 0 && !watchdog);
  }
  if (failed) {
    // A flight that failed (the vehicle left its envelope) is the one to look at: its pictures
    // are drawn from what the logs hold, best effort, since the failure is what is reported.
    std::string pictures;
    if (!a.out_dir.empty()) try {
        demo_figures(a, nodes, plant_json, dir, file, hold_s);
        pictures = " (pictures: report.md)";
      } catch (const std::exception& e) {
        pictures = fmt::format(" (no pictures: {})", e.what());
      }
    throw Error(fmt::format("demo: a node failed; logs in {}{}\n{}", dir, pictures, errors));
  }

  nlohmann::json j{{"structure", a.structure},
                   {"rate_hz", a.rate_hz},
                   {"duration_s", a.duration_s},
                   {"lockstep", a.lockstep},
                   {"out_dir", dir}};
  j[a.structure == "cascade" ? "flight_file" : "controller_file"] = file;
  if (a.structure == "cascade") j["outer_rate_hz"] = a.outer_rate_hz;
  j["plant"] = nlohmann::json::parse(plant_json);
  nlohmann::json controllers, logs{{"plant", nodes[0].logs.back()}};
  for (std::size_t i = 1; i < nodes.size(); ++i) {
    const std::string text = read_text_file(nodes[i].file("json"));
    controllers[nodes[i].name] = text.empty() ? nlohmann::json() : nlohmann::json::parse(text);
    logs[nodes[i].name] = nodes[i].logs;
  }
  j["controller"] = a.structure == "cascade" ? controllers : controllers["controller"];
  j["logs"] = logs;
  std::tie(j["waypoints"], j["degraded_s"]) = flight_record(nodes[0].logs.back(), hold_s, 1.0 / a.rate_hz);
  if (!a.out_dir.empty()) j["figures"] = demo_figures(a, nodes, plant_json, dir, file, hold_s);
  if (a.json) print_json(j);
  else print_demo(a, file, j, hold_s);
  if (!a.json && j.contains("figures")) print_flight_figures(j["figures"]);
  if (watchdog)
    throw Error(
        fmt::format("demo: the plant's command watchdog stopped the flight at t = {:.3f} s ({} s without a "
                    "command); logs in {}",
                    j["plant"]["watchdog_at_s"].get<double>(), watchdog_s, dir));
}

void register_run(CLI::App& app) {
  auto* run = app.add_subcommand("run", "Run a controller against the QBall-X4 over Cyclone DDS");
  run->require_subcommand(1);

  auto ca = std::make_shared<ControllerArgs>();
  auto* c = run->add_subcommand("controller", "The controller node: a discrete controller file at the lab rate");
  c->add_option("--controller", ca->controller, "discrete controller file (Ak, Bk, Ck, Dk, Ts)")->required();
  c->add_option("--rate", ca->rate_hz, "loop rate, Hz (must be 1 / Ts of the file)")
      ->capture_default_str()
      ->check(positive_number());
  c->add_option("--duration", ca->duration_s, "stop after S seconds (0: at SIGINT/SIGTERM, lockstep: plant's end)")
      ->capture_default_str()
      ->check(non_negative_number());
  c->add_flag("--lockstep", ca->lockstep, "answer each measurement as it arrives (deterministic tests)");
  c->add_option("--wake", ca->wake,
                "real time: arrival (step in the DDS receive thread), phase-lock (own thread, locked to the "
                "arrivals) or clock (free-running)")
      ->check(CLI::IsMember(enum_name_strings(kControllerWakeNames)))
      ->capture_default_str();
  c->add_option(
       "--receive-priority", ca->receive_priority,
       "--wake arrival: SCHED_FIFO priority of Cyclone's receive thread, which runs the step (0: default policy)")
      ->check(CLI::Range(0, 99))
      ->capture_default_str();
  c->add_option("--hold-periods", ca->hold_periods, "periods to hold the last command without fresh data")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000000));
  c->add_option(
      "--safe-output", ca->safe_output,
      "a constant command after the hold, u_theta,u_phi,u_z,u_psi (default: no constant command, the controller "
      "on the model's prediction with the set-point at the predicted position)");
  c->add_option("--max-age", ca->max_age_s,
                "late measurements are propagated by their age up to this, older ones are stale, s (default 0.15; "
                "with --safe-output 3 periods)")
      ->check(positive_number());
  c->add_option("--max-overruns", ca->max_overruns, "consecutive overruns that stop the loop")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  c->add_option("--waypoints", ca->waypoints, "set-points 'x,y;x,y;...' in m, or 'square' (section 5.6)");
  c->add_option("--waypoint-hold", ca->waypoint_hold_s, "seconds per waypoint")
      ->capture_default_str()
      ->check(positive_number());
  c->add_option("--waypoint-ramp", ca->waypoint_ramp_s,
                "seconds to move the set-point to the next waypoint (at most half the hold)")
      ->capture_default_str()
      ->check(non_negative_number());
  add_dds_options(c, ca->dds, true);
  auto c_rules = std::make_shared<OptionRules>(c);
  c_rules->excludes("--wake", "--lockstep", "lockstep answers each measurement as it arrives")
      .excludes("--max-age", "--lockstep", "lockstep waits for each measurement, which is never stale")
      .only_if(
          "--receive-priority", [ca] { return ca->wake == "arrival" && !ca->lockstep; },
          "it is the priority of the receive thread that runs the step with --wake arrival")
      .needs("--waypoint-hold", "--waypoints", "it is the time per waypoint")
      .needs("--waypoint-ramp", "--waypoints", "it is the move between waypoints");
  c->callback(checked(c_rules, [ca] { run_controller_command(*ca); }));

  auto pa = std::make_shared<PlantArgs>();
  auto* pl = run->add_subcommand("plant", "The QBall-X4 simulator node (nonlinear model, actuator dynamics)");
  pl->add_option("--rate", pa->rate_hz, "measurement rate, Hz")->capture_default_str()->check(positive_number());
  pl->add_option("--duration", pa->duration_s, "simulated seconds")->capture_default_str()->check(positive_number());
  pl->add_flag("--lockstep", pa->lockstep, "advance one sample per command");
  pl->add_option("--noise", pa->noise, "measurement noise standard deviation (each output's unit)")
      ->capture_default_str()
      ->check(non_negative_number());
  pl->add_flag("--wind", pa->wind, "wind disturbance (5.80) on X and Y");
  pl->add_option("--seed", pa->seed, "seed of noise, wind and drops")->capture_default_str();
  pl->add_option("--initial", pa->initial, "initial hover position X,Y,Z in m (default 0,0,0)");
  pl->add_option("--drop-probability", pa->drop_probability, "fault: drop each measurement with this probability")
      ->capture_default_str()
      ->check(number_between(0.0, 1.0));
  pl->add_option("--outage", pa->outage, "fault: publish nothing during FROM:FOR (s)");
  pl->add_option("--delay", pa->delay,
                 "fault: measurements sampled in FROM:FOR (s) are published DELAY s late (FROM:FOR:DELAY)");
  pl->add_option("--nan-at", pa->nan_at, "fault: these sequence numbers (comma-separated) carry NaN");
  pl->add_option("--inf-at", pa->inf_at, "fault: these sequence numbers carry +Inf");
  pl->add_option("--structure", pa->structure,
                 "single (the 15 states on one topic) or cascade (on-board measurements at the rate, motion-capture "
                 "positions at --outer-rate; the faults above act on the motion-capture stream)")
      ->check(CLI::IsMember(enum_name_strings(kPlantStructureNames)))
      ->capture_default_str();
  pl->add_option("--outer-rate", pa->outer_rate_hz, "cascade: motion-capture rate, Hz")
      ->capture_default_str()
      ->check(positive_number());
  pl->add_option("--mocap-latency", pa->mocap_latency_s, "cascade: every motion-capture sample this much later, s")
      ->capture_default_str()
      ->check(number_between(0.0, 1.0));
  pl->add_option("--imu-outage", pa->imu_outage, "cascade fault: no on-board measurements during FROM:FOR (s)");
  pl->add_option("--watchdog", pa->watchdog_s,
                 "real time: once commands came, none for S s stops the flight (stop_reason watchdog, exit 4); 0 = off")
      ->capture_default_str()
      ->check(number_between(0.0, 60.0));
  pl->add_option("--flight", pa->flight,
                 "cascade: the flight file; its rates, its fallback.watchdog_s and, from fallback.leveller_s without a "
                 "command, its attitude loop as the vehicle's own leveller (status vehicle-level)");
  add_dds_options(pl, pa->dds, false);
  auto pl_rules = std::make_shared<OptionRules>(pl);
  const auto cascade_plant = [pa] { return pa->structure == "cascade"; };
  pl_rules->only_if("--flight", cascade_plant, "it composes the cascade (--structure cascade)")
      .only_if("--outer-rate", cascade_plant, "it is the motion-capture rate of --structure cascade")
      .only_if("--mocap-latency", cascade_plant, "it delays the motion-capture stream of --structure cascade")
      .only_if("--imu-outage", cascade_plant, "it silences the on-board stream of --structure cascade")
      .excludes("--watchdog", "--lockstep", "lockstep waits for each command, it never times out")
      .excludes("--mocap-latency", "--lockstep", "lockstep publishes each sample when the last was answered")
      .excludes("--delay", "--lockstep", "lockstep publishes each sample when the last was answered")
      .excludes("--imu-outage", "--lockstep", "an outage is a span of real time, which lockstep does not keep")
      .excludes("--rate", "--flight", "the flight file's inner_rate_hz is the plant's rate")
      .excludes("--outer-rate", "--flight", "the flight file's outer_rate_hz is the motion-capture rate")
      .excludes("--watchdog", "--flight", "the flight file's fallback.watchdog_s is the watchdog");
  pl->callback(checked(pl_rules, [pa] { run_plant_command(*pa); }));

  for (const bool attitude : {true, false}) {
    auto na = std::make_shared<CascadeArgs>();
    auto* n = run->add_subcommand(
        attitude ? "attitude" : "position",
        attitude ? "The cascade's attitude node (on the vehicle): inner loops on the on-board measurements"
                 : "The cascade's position node (ground station): outer loops on motion capture");
    n->add_option("--flight", na->flight, "flight file (YAML: loops, rates, limits, fallback)")->required();
    n->add_option("--duration", na->duration_s, "stop after S seconds (0: at SIGINT/SIGTERM, lockstep: plant's end)")
        ->capture_default_str()
        ->check(non_negative_number());
    n->add_flag("--lockstep", na->lockstep, "answer each sample as it arrives (deterministic tests)");
    if (!attitude) {
      n->add_option("--waypoints", na->waypoints, "set-points 'x,y;x,y;...' in m, or 'square' (default: hover at 0,0)");
      n->add_option("--waypoint-hold", na->waypoint_hold_s, "seconds per waypoint")
          ->capture_default_str()
          ->check(positive_number());
      n->add_option("--waypoint-ramp", na->waypoint_ramp_s,
                    "seconds to move to the next waypoint (at most half the hold)")
          ->capture_default_str()
          ->check(non_negative_number());
    }
    add_dds_options(n, na->dds, attitude);
    auto n_rules = std::make_shared<OptionRules>(n);
    if (!attitude)
      n_rules->needs("--waypoint-hold", "--waypoints", "it is the time per waypoint")
          .needs("--waypoint-ramp", "--waypoints", "it is the move between waypoints");
    n->callback(checked(n_rules, [na, attitude] { run_cascade_node_command(*na, attitude); }));
  }

  auto da = std::make_shared<DemoArgs>();
  auto* d = run->add_subcommand("demo", "The nodes as processes flying the waypoint square of section 5.6");
  d->add_option("--structure", da->structure,
                "cascade (attitude + position nodes, Fig. 5.6) or single (one controller)")
      ->check(CLI::IsMember({"cascade", "single"}))
      ->capture_default_str();
  d->add_option("--flight", da->flight, "cascade: a flight file (default: composed by sdtk::lab)");
  d->add_option("--save-flight", da->save_flight, "cascade: write the composed flight file (and its loop files) here");
  d->add_option("--inner-design", da->inner_design, "cascade: h2 or lqr for pitch and roll")
      ->check(CLI::IsMember(enum_name_strings(lab::kInnerDesignNames)))
      ->capture_default_str();
  d->add_option("--outer-rate", da->outer_rate_hz, "cascade: motion-capture (outer loop) rate, Hz")
      ->capture_default_str()
      ->check(positive_number());
  d->add_option("--controller", da->controller,
                "single: a full QBall-X4 controller file (default: composed, see --design)");
  d->add_option("--design", da->design, "single: h2 or lqr for X and Y (altitude and yaw: LQR)")
      ->capture_default_str()
      ->check(CLI::IsMember(enum_name_strings(lab::kDemoDesignNames)));
  d->add_option("--save-controller", da->save_controller, "single: write the composed controller file here");
  d->add_option("--rate", da->rate_hz, "lab (inner loop) rate, Hz")->capture_default_str()->check(positive_number());
  d->add_option("--duration", da->duration_s, "flight time, s (each waypoint held a fifth of it)")
      ->capture_default_str()
      ->check(positive_number());
  d->add_flag("--lockstep", da->lockstep, "lockstep instead of real time");
  d->add_option("--domain", da->domain, "DDS domain id")->capture_default_str()->check(CLI::Range(0, kMaxDomainId));
  d->add_option("--partition", da->partition, "DDS partition (default sdtk)");
  auto* out = d->add_option("--out", da->out_dir,
                            "folder of the logs and the flight or controller file (default: a new temporary one)");
  deprecated_alias(d, "--out-dir", out, da->out_dir);
  d->add_option("--model", da->model, "QBall-X4 parameter YAML (default Table 3.1)");
  d->add_option("--secure", da->secure, "DDS Security directory (sdtk security init): each node uses its identity");
  d->add_flag("--json", da->json, "print one JSON object");
  d->add_option("--drop-probability", da->drop_probability,
                "fault: drop each (motion-capture) sample with this probability")
      ->capture_default_str()
      ->check(number_between(0.0, 1.0));
  d->add_option("--outage", da->outage, "fault: no (motion-capture) samples during FROM:FOR (s)");
  d->add_option("--delay", da->delay, "fault: (motion-capture) samples of FROM:FOR (s) DELAY s late (FROM:FOR:DELAY)");
  d->add_option("--nan-at", da->nan_at, "fault: these (motion-capture) sequence numbers carry NaN");
  d->add_option("--inf-at", da->inf_at, "fault: these (motion-capture) sequence numbers carry +Inf");
  d->add_option("--mocap-latency", da->mocap_latency_s, "cascade: motion-capture latency, s (default 0)")
      ->check(number_between(0.0, 1.0));
  d->add_option("--imu-outage", da->imu_outage, "cascade fault: no on-board measurements during FROM:FOR (s)");
  d->add_option("--kill-outer-at", da->kill_outer,
                "cascade fault: SIGKILL the position node at T, restart it after FOR (T:FOR, s)");
  d->add_option("--kill-inner-at", da->kill_inner,
                "fault: SIGKILL the attitude node (single: the controller) at T:FOR");
  d->add_option("--stall-outer-at", da->stall_outer,
                "cascade fault: SIGSTOP the position node at T, SIGCONT after FOR");
  d->add_option("--stall-inner-at", da->stall_inner,
                "fault: SIGSTOP the attitude node (single: the controller) at T:FOR");
  auto d_rules = std::make_shared<OptionRules>(d);
  d_rules->excludes("--design", "--controller", "the controller file replaces the composed design")
      .excludes("--save-controller", "--controller", "only a composed controller is saved")
      .excludes("--inner-design", "--flight", "the flight file replaces the composed design")
      .excludes("--save-flight", "--flight", "only a composed flight is saved")
      .excludes("--rate", "--flight", "the flight file's inner_rate_hz is the rate")
      .excludes("--outer-rate", "--flight", "the flight file's outer_rate_hz is the motion-capture rate");
  d->callback(checked(d_rules, [da, d] {
    std::set<std::string> given;
    for (const CLI::Option* o : d->get_options())
      if (o->count() > 0) given.insert(o->get_name());
    run_demo_command(*da, given);
  }));
}

SDTK_REGISTER_COMMANDS(register_run);

}  // namespace

}  // namespace sdtk::cli
