#pragma once
// The QBall-X4 model file (examples/qball_x4.yaml, written by `sdtk identify --out`): the
// parameters of [Thesis, Table 3.1] as a file sets them, where each value came from, and what
// identify fitted. Read and written through the generic YAML readers of io.h, which know no
// vehicle; this header is the one place that knows this file's keys.
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sdtk/model/qball_x4.h"

namespace sdtk {

/// What `sdtk identify` recorded about one fitted parameter (the model file's `identified`
/// map): the value, its unit, whether it is identifiable and from which logs.
struct IdentifiedParameter {
  std::string name;  ///< "delta" or "Kf"
  double value = 0;
  double std = 0;
  std::string unit;  ///< "rad/s"; Kf: "<output unit> per <command unit>"
  bool identifiable = true;
  std::string reason;  ///< why not identifiable (empty when it is)
  std::string logs;    ///< the logs it was fitted to
};

/// A QBall-X4 model as read from a file (or [Thesis, Table 3.1]), with where each value came from.
struct QballModel {
  std::string file;  ///< empty: [Thesis, Table 3.1]
  qball::Parameters parameters;
  /// Per parameter (Kf, Ky, delta, m, l, Ixx, Iyy, Izz, g, motor_pwm_min, motor_pwm_max):
  /// "file" or "Table 3.1 default" (the motor range: "assumption: ..." when not in the file).
  std::map<std::string, std::string> source;
  std::map<std::string, std::string> provenance;  ///< the file's free-text provenance
  std::vector<IdentifiedParameter> identified;
};

/// The [Thesis, Table 3.1] model with every source "Table 3.1 default".
QballModel default_qball_model();

/// QBall-X4 model file (examples/qball_x4.yaml): a `parameters` map with any of Kf, Ky,
/// delta, m, l, Ixx, Iyy, Izz, g (absent ones keep [Thesis, Table 3.1] values); optional
/// `actuator_limits` {motor_pwm_min, motor_pwm_max} (each motor's absolute PWM range, the
/// same for the four motors), `provenance` (text) and `identified` (what identify fitted:
/// per parameter value, std, unit, identifiable, reason, logs). Unknown keys are errors, and
/// so is an identified Kf whose unit is not the model's "N per PWM unit" (a flight log's
/// specific force per command unit is not the rotor thrust gain).
QballModel load_qball_model(const std::string& path);
/// load_qball_model(path).parameters; when `from_file` is given it receives the names of the
/// values the file set (parameters and motor range).
qball::Parameters load_qball_parameters(const std::string& path, std::vector<std::string>* from_file = nullptr);
/// Writes a model file that load_qball_parameters reads; `provenance` goes under its key,
/// `identified` under `identified`; the motor range only when set in `p`.
void save_qball_parameters(const std::string& path, const qball::Parameters& p,
                           const std::map<std::string, std::string>& provenance = {},
                           const std::vector<IdentifiedParameter>& identified = {});
/// The unit of Kf in the model: N per PWM unit per rotor.
inline constexpr const char* kKfUnit = "N per PWM unit";
/// The `model` object of the JSON outputs: file (null for [Thesis, Table 3.1]), parameters, source,
/// the motor range and the identified entries.
nlohmann::json to_json(const QballModel& m);

}  // namespace sdtk
