#pragma once
// Pictures of a flight from its step logs (`sdtk run demo --out DIR`, `sdtk plot-flight LOG...`):
// gnuplot PNGs, the CSV data behind each, and a short report.md.
//
//   flight_path.png      the XY path with the waypoints and a circle of each waypoint's error
//   flight_position.png  X, Y, Z and yaw against their set-points
//   flight_attitude.png  pitch and roll against their set-points and the tilt limit
//   flight_motors.png    the four motor PWM commands with the actuator limits
// Under the time traces: each node's measurement age and its status as coloured bands (fresh,
// held, compensated, the degradation stages, node down, the plant's watchdog failsafe), so a
// fault and the vehicle's answer are seen together.
//
// The logs are those of the nodes (plant_log_header(), controller_log_header(),
// attitude_log_header(), position_log_header()), recognized by their header; a restarted node's
// logs (plant.csv, attitude.1.csv, ...) are merged in time. Any subset is drawn: what a missing
// log would have given is said in FlightPictures::missing and in the report.
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "sdtk/model/enum_names.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/runtime/csv_log.h"

namespace sdtk::runtime {

enum class FlightLogKind { kPlant, kController, kAttitude, kPosition };
/// The nodes' names (sdtk run plant|controller|attitude|position).
inline constexpr EnumNames<FlightLogKind, 4> kFlightLogKindNames{{{FlightLogKind::kPlant, "plant"},
                                                                  {FlightLogKind::kController, "controller"},
                                                                  {FlightLogKind::kAttitude, "attitude"},
                                                                  {FlightLogKind::kPosition, "position"}}};
inline const char* to_string(FlightLogKind kind) { return enum_name(kFlightLogKindNames, kind); }

/// The kind of a log by its header; throws InputError naming `file` when it is no node's log.
FlightLogKind flight_log_kind(const CsvTable& table, const std::string& file);

/// One node's logs, merged, each row's time mapped to plant time (a step without a fresh
/// measurement is logged on the node's clock: it is placed by its step count after the last
/// fresh one).
struct NodeLog {
  FlightLogKind kind;
  std::vector<std::string> files;
  CsvTable table;           ///< rows of all files, ordered by t_s
  std::vector<double> t_s;  ///< plant time of each row
  double period_s = 0;      ///< the node's step period (median over its fresh rows)
};

struct FlightLogs {
  std::vector<NodeLog> nodes;  ///< at most one per kind, plant first when present
  /// The plant's summary (sdtk run plant --json) when known: its stop_reason and watchdog_at_s.
  nlohmann::json plant_summary;
  const NodeLog* find(FlightLogKind kind) const;
};

/// Reads the CSV logs (any order, each at most once) and, for paths ending in .json, the plant's
/// summary (an object with stop_reason and watchdog_at_s). Throws InputError naming the file
/// when one cannot be read, is no node's log, is given twice, or has no rows.
FlightLogs read_flight_logs(const std::vector<std::string>& paths);

struct FlightPictureOptions {
  std::vector<std::pair<double, double>> waypoints;  ///< (X, Y) m; empty: waypoint_square()
  double hold_s = 0;                                 ///< per waypoint; 0: the plant's flight time over the waypoints
  double ramp_s = 2.0;           ///< set-point ramp of the schedule (set-points without a position log)
  double tilt_limit_rad = 0.35;  ///< the attitude set-point limit (FlightFile::tilt_limit_rad)
  double max_age_s = 0.15;       ///< compensated up to this age (FallbackSettings::max_age_s)
  qball::Parameters parameters;  ///< pwm_min(), pwm_max()
  std::string title;             ///< first line of every figure's title
  /// Throws InputError naming the field unless hold_s >= 0, 0 <= ramp_s, tilt_limit_rad in
  /// (0, pi/2], max_age_s > 0, all finite, and every waypoint finite.
  void validate() const;
};

struct WaypointError {
  double X_m, Y_m;  ///< the waypoint
  double t_s;       ///< end of its hold (the last plant sample before it)
  double error_m;   ///< horizontal distance to it there
};

/// The horizontal error at the end of each waypoint's hold (from_s (i+1) hold_s), from the
/// plant's log (t, X, Y); waypoints whose hold the flight did not reach are left out.
std::vector<WaypointError> waypoint_errors(const CsvTable& plant, const std::vector<std::pair<double, double>>& xy,
                                           double hold_s);

/// The status of a node's output in the bands: the CommandStatus of its step (same order, kOk
/// drawn as "fresh"), then kDown (the node logged nothing for more than 5 of its periods: killed,
/// stopped) and kFailsafe (the plant's watchdog: no command since the band's start, the flight
/// stopped at its end).
enum class BandStatus {
  kFresh,
  kHold,
  kSafe,
  kCompensated,
  kHoldSetpoint,
  kLevel,
  kDescend,
  kNoSetpoint,
  kImuLost,
  kVehicleLevel,
  kDown,
  kFailsafe,
  kUnknown
};
/// The band's own names; its other values are CommandStatus's and carry its names.
inline constexpr EnumNames<BandStatus, 4> kBandOnlyStatusNames{{{BandStatus::kFresh, "fresh"},
                                                                {BandStatus::kDown, "down"},
                                                                {BandStatus::kFailsafe, "failsafe"},
                                                                {BandStatus::kUnknown, "unknown"}}};
/// "fresh", the CommandStatus names (kCommandStatusNames), "down", "failsafe", "unknown".
const char* to_string(BandStatus s);

/// A run of one status of one node: [from_s, to_s) plant time.
struct StatusRun {
  FlightLogKind node;
  double from_s, to_s;
  BandStatus status;
};

std::vector<StatusRun> status_runs(const FlightLogs& logs);

struct FlightPictures {
  std::vector<std::string> files;    ///< written, relative to the folder (PNG, CSV, report.md)
  std::vector<std::string> missing;  ///< what the logs did not allow to draw, and why
  std::vector<WaypointError> waypoints;
  double max_tilt_rad = 0;
};

/// Writes the figures, their data and report.md into `dir` (which must exist). Throws
/// InputError when a file cannot be written, Error when gnuplot fails.
FlightPictures write_flight_pictures(const FlightLogs& logs, const FlightPictureOptions& options,
                                     const std::string& dir);

}  // namespace sdtk::runtime
