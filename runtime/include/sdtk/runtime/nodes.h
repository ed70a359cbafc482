#pragma once
// The two processes of the runtime: the controller node (sdtk run controller) and the
// QBall-X4 plant node (sdtk run plant), joined by the Measurement and Command topics.
//
// Real time: the plant integrates the nonlinear model (qball::advance) against the wall clock,
// holding each command from its arrival until the next (commands are taken, and stamped, in
// Cyclone's receive thread), and publishes a measurement at every sample instant (absolute
// CLOCK_MONOTONIC deadlines). The controller computes each command as its measurement
// arrives (ControllerWake): by default in Cyclone's receive thread, with a watchdog on
// absolute CLOCK_MONOTONIC deadlines that holds the last command (then the safe output) when
// a measurement is missing; or on its own real-time thread with deadlines phase-locked to
// the arrivals (one more thread wake-up per step); or free-running on its clock, which adds
// an arbitrary phase, a delay anywhere in [0, Ts), between a sample and its command.
// Lockstep: the plant publishes sample k, waits for the command answering it and advances
// exactly one period; the controller answers each measurement as it arrives. Lockstep runs
// are deterministic and equal simulate_hybrid().
#include <Eigen/Dense>
#include <atomic>
#include <optional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sdtk/model/enum_names.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/runtime/controller_step.h"
#include "sdtk/runtime/dds.h"
#include "sdtk/runtime/flight.h"
#include "sdtk/runtime/realtime.h"
#include "sdtk/runtime/security.h"
#include "sdtk/runtime/stats.h"

namespace sdtk::runtime {

/// What both nodes need to meet on DDS.
struct NodeConfig {
  int domain = 0;
  QosSettings qos;
  std::string cyclone_config;  ///< Cyclone XML; empty: CYCLONEDDS_URI (or Cyclone's defaults)
  /// DDS Security: the CLI merges the identity's configuration into cyclone_config
  /// (secure_cyclone_config), so every participant made from it is secured.
  SecurityConfig security;
  /// A new measurement source (the plant's writer) or command writer is taken only after the
  /// current one has been silent this long (PeerPin), s.
  double peer_timeout_s = 0.5;
};

/// A runtime configuration file (YAML): keys domain, partition, reliability ("reliable" or
/// "best-effort"), history_depth, max_blocking_s, cyclonedds (a Cyclone XML string),
/// peer_timeout_s and security (a map: dir, relative to the file's folder, and optionally
/// identity, the folder in it; default the node's role).
/// Absent keys keep their defaults; an unknown key or a bad value throws InputError naming
/// the file and the key.
NodeConfig load_node_config(const std::string& path);

/// {"fifo", "priority", "cpu", "memory_locked", "warnings"} (the `realtime` key of the summaries).
nlohmann::json to_json(const RealtimeState& r);

/// Controller steps are logged with these columns (QBall-X4 names, qball_x4.h order).
std::vector<std::string> controller_log_header();
/// Plant samples are logged with these columns.
std::vector<std::string> plant_log_header();

/// How the real-time controller node is woken for a step (lockstep ignores it).
enum class ControllerWake {
  kArrival,    ///< in the DDS receive thread as the measurement arrives; a clock watchdog for missing ones
  kPhaseLock,  ///< on its thread, a fifth of a period before a measurement is due, then waiting for it
  kClock,      ///< on its thread, at free-running deadlines; takes whatever measurement is newest
};
inline constexpr EnumNames<ControllerWake, 3> kControllerWakeNames{{{ControllerWake::kArrival, "arrival"},
                                                                    {ControllerWake::kPhaseLock, "phase-lock"},
                                                                    {ControllerWake::kClock, "clock"}}};
/// "arrival", "phase-lock", "clock"; parse_controller_wake throws InputError (naming --wake)
/// listing them for other text.
std::string to_string(ControllerWake wake);
ControllerWake parse_controller_wake(const std::string& text);

/// Why a node's loop ended (the nodes' `stop_reason`).
enum class StopReason {
  kDuration,       ///< the duration ran out (the plant: its last sample)
  kSignal,         ///< SIGINT or SIGTERM (the stop flag)
  kPlantFinished,  ///< lockstep: the plant's last sample answered
  kOverruns,       ///< more consecutive overruns than allowed
  kWatchdog,       ///< plant: no command for watchdog_s
};
inline constexpr EnumNames<StopReason, 5> kStopReasonNames{{{StopReason::kDuration, "duration"},
                                                            {StopReason::kSignal, "signal"},
                                                            {StopReason::kPlantFinished, "plant finished"},
                                                            {StopReason::kOverruns, "overruns"},
                                                            {StopReason::kWatchdog, "watchdog"}}};
/// "duration", "signal", "plant finished", "overruns", "watchdog" (the JSON values).
inline const char* to_string(StopReason r) { return enum_name(kStopReasonNames, r); }

struct ControllerNodeOptions {
  NodeConfig dds;
  double duration_s = 0;  ///< stop after this long (0: at a signal, or lockstep: the plant's last sample)
  bool lockstep = false;
  ControllerWake wake = ControllerWake::kArrival;  ///< real time only
  /// wake = arrival: SCHED_FIFO priority of Cyclone's receive thread, which runs the step
  /// (0: Cyclone's default policy, the faster on an otherwise idle machine; see docs/runtime.md).
  int receive_fifo_priority = 0;
  /// A measurement older than this is stale (0: three periods without a compensation model,
  /// else FallbackSettings::max_age_s); younger late ones are compensated when there is a model.
  double max_age_s = 0;
  /// The plant the controller sees, discrete at its period, inputs the commands minus the trim,
  /// C = I (every state measured): late measurements are propagated through it by their age,
  /// and without measurements the controller runs on its prediction (kHold), after
  /// hold_periods still on its set-point schedule (kSafe) instead of a constant command.
  /// Empty: the last command held, then safe_output.
  std::optional<StateSpace> compensation_model;
  /// The QBall-X4 whose motors saturate (qball::saturate; 4 commands only): the prediction is
  /// driven by the commands the vehicle applies, not by those asked beyond its motor range.
  std::optional<qball::Parameters> actuator_model;
  int hold_periods = 10;              ///< periods the last command is held before the safe output
  Eigen::VectorXd safe_output;        ///< empty: the controller's trim (hover for the QBall-X4)
  int max_consecutive_overruns = 50;  ///< more stop the loop
  double wait_s = 10;                 ///< wait this long for the plant to match; lockstep: for each sample
  RealtimeOptions realtime;
  std::string log_path;  ///< CSV of every step (controller_log_header()); empty: none
};

struct ControllerSummary {
  long steps = 0;               ///< periods executed (each logged)
  long fresh = 0;               ///< steps computed from a fresh measurement
  long held = 0;                ///< steps that held the last command
  long safe = 0;                ///< steps that commanded the safe output
  long rejected_nonfinite = 0;  ///< measurements with NaN or Inf, rejected
  long rejected_stale = 0;      ///< measurements taken but too old or not newer than the last
  long compensated = 0;         ///< late measurements propagated by their age
  long skipped_backlog = 0;     ///< arrivals left for a newer one (a backlog after a stall)
  long rejected_dimension = 0;  ///< measurements with the wrong number of outputs
  long rejected_foreign = 0;    ///< measurements of another plant while the pinned one is alive (PeerPin)
  long peer_switches = 0;       ///< new plants taken after the pinned one was silent (restarts)
  long recoveries = 0;          ///< returns to fresh data after hold or safe
  long missed_periods = 0;      ///< deadlines skipped after overruns
  long overruns = 0;            ///< steps that ended after the next deadline (arrival: took over a period)
  long max_consecutive_overruns = 0;
  long log_dropped = 0;
  StopReason stop_reason = StopReason::kDuration;  ///< duration, signal, plant finished, overruns
  RealtimeState realtime;
  double rate_hz = 0;
  Distribution compute_ns;             ///< controller update alone
  Distribution wake_error_ns;          ///< wake-up minus deadline (real time; arrival: the watchdog's wake-ups)
  Distribution age_ns;                 ///< measurement age when used (write stamp to use)
  std::optional<ControllerWake> wake;  ///< none: lockstep (JSON "lockstep")
  /// Phase lock: time from the wake-up to the measurement's arrival, for the steps that waited.
  Distribution arrival_wait_ns;

  /// Keys as the fields, distributions as stats.h to_json, realtime as
  /// {"fifo", "priority", "cpu", "memory_locked", "warnings"}.
  nlohmann::json to_json() const;
};

/// Runs the controller node until the duration, a stop request (`stop`, set by a signal
/// handler), the plant's last sample (lockstep) or too many consecutive overruns. Faults:
/// a missing, stale, non-finite or wrongly sized measurement never reaches the controller
/// state; the last command is held for hold_periods, then the safe output is commanded,
/// until fresh data returns. Throws InputError for bad options (safe output size), DdsError,
/// and Error when the plant does not appear within wait_s (lockstep: a sample is late).
ControllerSummary run_controller_node(ControllerStep& step, const ControllerNodeOptions& options,
                                      const std::atomic<bool>& stop);

/// Injected measurement faults of the plant node, for tests of the controller's handling.
struct PlantFaults {
  double drop_probability = 0;  ///< each measurement independently not published
  double outage_from_s = -1;    ///< no measurement published in [from, from + for) s
  double outage_for_s = 0;
  double delay_from_s = -1;  ///< measurements sampled in [from, from + for) s ...
  double delay_for_s = 0;
  double delay_s = 0;        ///< ... are published this much later (stamped at sampling)
  std::vector<long> nan_at;  ///< sequence numbers whose outputs are NaN
  std::vector<long> inf_at;  ///< sequence numbers whose outputs are +Inf
};

/// What the plant publishes: the full state for one controller (sdtk_measurement), or the
/// cascade's on-board measurements at the rate and motion-capture positions at outer_rate_hz.
enum class PlantStructure { kSingle, kCascade };
/// The names of `sdtk run plant --structure`.
inline constexpr EnumNames<PlantStructure, 2> kPlantStructureNames{
    {{PlantStructure::kSingle, "single"}, {PlantStructure::kCascade, "cascade"}}};

struct PlantNodeOptions {
  NodeConfig dds;
  PlantStructure structure = PlantStructure::kSingle;
  double outer_rate_hz = 100;     ///< cascade: motion-capture rate (rate_hz a whole multiple of it)
  double mocap_latency_s = 0;     ///< cascade: every motion-capture sample published this much later
  double imu_outage_from_s = -1;  ///< cascade: no on-board measurement in [from, from + for) s
  double imu_outage_for_s = 0;
  /// Real time: once commands have come, none for this long stops the flight (the vehicle's
  /// failsafe: the last command is not applied for ever); stop_reason "watchdog". 0: off.
  double watchdog_s = 0;
  /// Cascade, real time: the flight whose attitude loop is the vehicle's own leveller
  /// (plant_policy.h), from fallback.leveller_s of silence until a command returns; empty: none
  /// (the last command stays until the watchdog).
  std::optional<FlightFile> leveller_flight;
  qball::Parameters parameters;
  double rate_hz = 500;    ///< measurement rate; lockstep: 1 / the sample period
  double duration_s = 10;  ///< simulated time
  bool lockstep = false;
  double wait_s = 10;    ///< wait for the controller to match; lockstep: for each command
  double noise_std = 0;  ///< Gaussian measurement noise, each output's unit
  bool wind = false;     ///< the wind disturbance [Thesis, (5.80)] on X and Y
  unsigned seed = 1;     ///< noise, wind and drops
  qball::State initial = qball::hover(qball::Parameters{}).first;
  PlantFaults faults;  ///< cascade: on the motion-capture stream (nan_at, inf_at: its sequence numbers)
  RealtimeOptions realtime{0, -2, false};
  std::string log_path;  ///< CSV of every sample (plant_log_header()); empty: none
};

struct PlantSummary {
  long samples = 0;  ///< measurements sampled
  long published = 0;
  long dropped = 0;  ///< by drop_probability or the outage
  long delayed = 0;
  long corrupted = 0;         ///< NaN / Inf injected
  long commands = 0;          ///< commands received
  long answered = 0;          ///< samples answered by an "ok" command (latency measured)
  long rejected_foreign = 0;  ///< commands of another writer while the pinned one is alive (PeerPin)
  long peer_switches = 0;     ///< new command writers taken after the pinned one was silent
  StopReason stop_reason = StopReason::kDuration;  ///< duration, signal, watchdog
  double watchdog_at_s = -1;                       ///< plant time the watchdog stopped the flight (-1: it did not)
  double max_tilt_rad = 0;                         ///< largest |pitch| or |roll| over the flight
  long leveller_steps = 0;                      ///< samples the vehicle's own leveller commanded (status vehicle-level)
  long leveller_takeovers = 0;                  ///< times it took over from a silent attitude node
  long imu_published = 0, mocap_published = 0;  ///< cascade
  qball::State final_state;
  Distribution latency_ns;     ///< measurement written to its command received, plant clock
  Distribution wake_error_ns;  ///< real time: wake-up at each sample instant minus the instant

  nlohmann::json to_json() const;
};

/// Runs the plant node (see the file comment). Throws DdsError, and Error when the
/// controller does not appear within wait_s, (lockstep) a command does not come, or the
/// vehicle leaves its flight envelope (non-finite state, pitch or roll beyond 90 degrees).
PlantSummary run_plant_node(const PlantNodeOptions& options, const std::atomic<bool>& stop);

/// One sample of simulate_hybrid: plant sample time, measurement (the state) and command.
struct HybridSample {
  double t_s;
  qball::State y;
  qball::Input u;
};

/// The lockstep loop in one process, without DDS: y_k = x_k, u_k = step.update(t_k, y_k)
/// for k = 0 .. samples (samples + 1 entries), x_{k+1} = qball::advance(p, x_k, u_k, Ts).
/// The step must read 15 outputs and write 4 commands (InputError otherwise).
std::vector<HybridSample> simulate_hybrid(const qball::Parameters& p, ControllerStep& step, const qball::State& x0,
                                          int samples);

}  // namespace sdtk::runtime
