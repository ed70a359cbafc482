#pragma once
// Reading and writing the project's YAML files (JSON is accepted wherever YAML is, since
// yaml-cpp parses it). Every reader validates what it reads and throws InputError with a
// message naming the file, the key and the line, or the dimension that is wrong.
//
// Matrices are row-major nested lists: A: [[0, 1], [0, 0]]. A scalar is accepted for a 1x1
// matrix and a flat list for a row vector.
#include <Eigen/Dense>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>
#include <yaml-cpp/yaml.h>

#include "sdtk/model/qball_x4.h"
#include "sdtk/model/state_space.h"

namespace sdtk {

/// Loads a YAML/JSON file; throws InputError naming the file on a missing file or a
/// syntax error (with its line and column).
YAML::Node load_yaml_file(const std::string& path);

/// The matrix under `key` of `node`; `file` only names the source in messages.
/// Throws InputError when the key is missing, a row has the wrong length, or an entry is
/// not a finite number.
Eigen::MatrixXd matrix_from_yaml(const YAML::Node& node, const std::string& key,
                                 const std::string& file);
/// Like matrix_from_yaml, but returns std::nullopt when the key is absent.
std::optional<Eigen::MatrixXd> optional_matrix_from_yaml(const YAML::Node& node,
                                                         const std::string& key,
                                                         const std::string& file);
/// A finite number under `key`; throws InputError naming file, key and line otherwise.
double scalar_from_yaml(const YAML::Node& node, const std::string& key, const std::string& file);

/// Emits a matrix as a row-major nested flow sequence.
void emit_matrix(YAML::Emitter& out, const Eigen::Ref<const Eigen::MatrixXd>& m);
/// Row-major nested lists, for --json output.
nlohmann::json matrix_to_json(const Eigen::Ref<const Eigen::MatrixXd>& m);
/// Eigenvalues as a list of [re, im] pairs.
nlohmann::json eigenvalues_to_json(const Eigen::Ref<const Eigen::VectorXcd>& eig);

/// What `sdtk identify` recorded about one fitted parameter (the model file's `identified`
/// map): the value, its unit, whether it is identifiable and from which logs.
struct IdentifiedParameter {
  std::string name;   ///< "delta" or "Kf"
  double value = 0;
  double std = 0;
  std::string unit;   ///< "rad/s"; Kf: "<output unit> per <command unit>"
  bool identifiable = true;
  std::string reason;  ///< why not identifiable (empty when it is)
  std::string logs;    ///< the logs it was fitted to
};

/// A QBall-X4 model as read from a file (or Table 3.1), with where each value came from.
struct QballModel {
  std::string file;                ///< empty: Table 3.1
  qball::Parameters parameters;
  /// Per parameter (Kf, Ky, delta, m, l, Ixx, Iyy, Izz, g, motor_pwm_min, motor_pwm_max):
  /// "file" or "Table 3.1 default" (the motor range: "assumption: ..." when not in the file).
  std::map<std::string, std::string> source;
  std::map<std::string, std::string> provenance;  ///< the file's free-text provenance
  std::vector<IdentifiedParameter> identified;
};

/// The Table 3.1 model with every source "Table 3.1 default".
QballModel default_qball_model();

/// QBall-X4 model file (examples/qball_x4.yaml): a `parameters` map with any of Kf, Ky,
/// delta, m, l, Ixx, Iyy, Izz, g (absent ones keep Table 3.1 values); optional
/// `actuator_limits` {motor_pwm_min, motor_pwm_max} (each motor's absolute PWM range, the
/// same for the four motors), `provenance` (text) and `identified` (what identify fitted:
/// per parameter value, std, unit, identifiable, reason, logs). Unknown keys are errors, and
/// so is an identified Kf whose unit is not the model's "N per PWM unit" (a flight log's
/// specific force per command unit is not the rotor thrust gain).
QballModel load_qball_model(const std::string& path);
/// load_qball_model(path).parameters.
qball::Parameters load_qball_parameters(const std::string& path);
/// Writes a model file that load_qball_parameters reads; `provenance` goes under its key,
/// `identified` under `identified`; the motor range only when set in `p`.
void save_qball_parameters(const std::string& path, const qball::Parameters& p,
                           const std::map<std::string, std::string>& provenance = {},
                           const std::vector<IdentifiedParameter>& identified = {});
/// The unit of Kf in the model: N per PWM unit per rotor.
inline constexpr const char* kKfUnit = "N per PWM unit";
/// The `model` object of the JSON outputs: file (null for Table 3.1), parameters, source,
/// the motor range and the identified entries.
nlohmann::json to_json(const QballModel& m);

/// Plant file: A, B required; C (default I), D (default 0), Ts (default 0, s).
StateSpace load_state_space(const std::string& path);
/// Generalized plant file: A, B1, B2, C1, C2 required; D11, D12, D21, D22 default to 0; Ts.
GeneralizedPlant load_generalized_plant(const std::string& path);
/// True when the file has the generalized-plant keys (B1, B2, ...) rather than B.
bool is_generalized_plant_file(const std::string& path);

/// Riccati problem: A, B, Q, R required; S (cross term, default 0) and E (default I).
/// Q and R must be symmetric (to 1e-12 relative).
struct RiccatiProblem {
  Eigen::MatrixXd A, B, Q, R, S, E;
};
RiccatiProblem load_riccati_problem(const std::string& path);

/// A controller file: xk' = Ak xk + Bk y, u = Ck xk + Dk y (Ts = 0: continuous, else
/// discrete with period Ts in s), with its provenance (design, method, plant, command...).
struct ControllerFile {
  StateSpace controller;
  std::map<std::string, std::string> provenance;
};
void save_controller(const std::string& path, const ControllerFile& c);
ControllerFile load_controller(const std::string& path);

}  // namespace sdtk
