#pragma once
// Reading and writing the project's YAML files (JSON is accepted wherever YAML is, since
// yaml-cpp parses it). Every reader validates what it reads and throws InputError with a
// message naming the file, the key and the line, or the dimension that is wrong.
//
// Matrices are row-major nested lists: A: [[0, 1], [0, 0]]. A scalar is accepted for a 1x1
// matrix and a flat list for a row vector.
//
// Only the generic readers and writers are here (they know no vehicle and no design problem):
// the QBall-X4 model file is model/qball_model.h and the Riccati problem file
// synthesis/riccati_problem.h, both read through the helpers below.
#include <Eigen/Dense>
#include <cstdint>
#include <fstream>
#include <initializer_list>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <yaml-cpp/yaml.h>

#include "sdtk/model/state_space.h"

namespace sdtk {

/// What a reader accepts (README "Limits and input rules"). The defaults are safe for the
/// lab's models and logs and keep a hostile file from taking seconds or gigabytes; each is
/// raised (or lowered) through its environment variable, read at first use, or through
/// set_input_limits. A file over a limit is refused with InputError naming the limit.
struct InputLimits {
  std::uintmax_t max_file_bytes = 8u << 20;  ///< SDTK_MAX_FILE_BYTES: size of a YAML/JSON file
  long max_matrix_dim = 500;                 ///< SDTK_MAX_MATRIX_DIM: rows or columns of a matrix
  long max_yaml_nodes = 500000;              ///< SDTK_MAX_YAML_NODES: nodes after alias expansion
  long max_log_rows = 5000000;               ///< SDTK_MAX_LOG_ROWS: data rows of a CSV log
  long max_line_bytes = 1 << 20;             ///< SDTK_MAX_LINE_BYTES: one line of a CSV log

  /// Throws InputError unless every limit is positive.
  void validate() const;
};
/// The limits in effect: the defaults, with each SDTK_MAX_* variable of the environment
/// applied at the first call (InputError naming the variable when it is not a positive
/// integer).
const InputLimits& input_limits();
/// Replaces the limits in effect (library users, tests); validates them first.
void set_input_limits(const InputLimits& limits);

/// Opens a file for reading. Throws InputError naming the path when it does not exist, is a
/// directory or not a regular file, cannot be read (permission), or has more than
/// `max_bytes` bytes (0: no limit; the message names SDTK_MAX_FILE_BYTES).
std::ifstream open_input_file(const std::string& path, std::uintmax_t max_bytes = 0);
/// Writes `text` to `path` through a temporary file in the same folder renamed over it, so
/// that a failure leaves nothing at `path`. Throws InputError naming the path (missing
/// folder, a directory at the path, permission, disk full).
void write_output_file(const std::string& path, const std::string& text);
/// Every result goes through this before it is written or printed: throws NumericalError
/// naming `what` (the step that produced it) unless every entry of `m` is finite.
void require_finite(const Eigen::Ref<const Eigen::MatrixXd>& m, const std::string& what);
/// require_finite on A, B, C, D and Ts of a system (`what` names it; the matrix is appended).
void require_finite(const StateSpace& s, const std::string& what);

/// Loads a YAML/JSON file; throws InputError naming the file on a file problem (see
/// open_input_file, with the size limit), a syntax error (with its line and column), a
/// duplicate key in any map (both lines), a key that is not a scalar, or more nodes than
/// InputLimits::max_yaml_nodes once aliases are expanded.
YAML::Node load_yaml_file(const std::string& path);

/// Strict keys, the one check of every reader: throws InputError with file:line for the
/// first key of the map `node` that is not in `known`, listing the known keys. `section`
/// ("parameters") prefixes the key in the message.
void check_keys(const YAML::Node& node, std::initializer_list<const char*> known, const std::string& file,
                const std::string& section = "");
/// The scalar under `key` as text; InputError naming file, key and line when it is a list
/// or a map (never yaml-cpp's "bad conversion"), or missing.
std::string text_from_yaml(const YAML::Node& node, const std::string& key, const std::string& file);

/// The matrix under `key` of `node`; `file` only names the source in messages.
/// Throws InputError when the key is missing, a row has the wrong length, or an entry is
/// not a finite number.
Eigen::MatrixXd matrix_from_yaml(const YAML::Node& node, const std::string& key, const std::string& file);
/// Like matrix_from_yaml, but returns std::nullopt when the key is absent.
std::optional<Eigen::MatrixXd> optional_matrix_from_yaml(const YAML::Node& node, const std::string& key,
                                                         const std::string& file);
/// A finite number under `key`; throws InputError naming file, key and line otherwise.
double scalar_from_yaml(const YAML::Node& node, const std::string& key, const std::string& file);

/// Where a value is, as every reader's message names it: "file:line: key 'key'" with the line
/// of `node` ("file: key 'key'" when the node has no position). `key` may be a path
/// ("parameters.Kf").
std::string yaml_location(const std::string& file, const std::string& key, const YAML::Node& node);
/// The finite number of the scalar `value`; throws InputError prefixed by `context` (a
/// yaml_location) when it is a list or a map, not a number, or not finite.
double number_from_yaml(const YAML::Node& value, const std::string& context);
/// Throws InputError naming file and key, the shape found and the one expected (`why`: what
/// it must match, "rows of A") unless `m` is rows x cols.
void require_yaml_shape(const Eigen::MatrixXd& m, Eigen::Index rows, Eigen::Index cols, const std::string& file,
                        const std::string& key, const std::string& why);

/// Emits a matrix as a row-major nested flow sequence; every matrix written to a file goes
/// through here, so it throws NumericalError (require_finite) on a NaN or Inf entry.
void emit_matrix(YAML::Emitter& out, const Eigen::Ref<const Eigen::MatrixXd>& m);
/// Row-major nested lists, for --json output; NumericalError on a NaN or Inf entry.
nlohmann::json matrix_to_json(const Eigen::Ref<const Eigen::MatrixXd>& m);
/// Eigenvalues as a list of [re, im] pairs.
nlohmann::json eigenvalues_to_json(const Eigen::Ref<const Eigen::VectorXcd>& eig);

/// Plant file: A, B required; C (default I), D (default 0), Ts (default 0, s).
StateSpace load_state_space(const std::string& path);
/// Generalized plant file: A, B1, B2, C1, C2 required; D11, D12, D21, D22 default to 0; Ts.
GeneralizedPlant load_generalized_plant(const std::string& path);
/// True when the file has the generalized-plant keys (B1, B2, ...) rather than B.
bool is_generalized_plant_file(const std::string& path);

/// A controller file: xk' = Ak xk + Bk y, u = Ck xk + Dk y (Ts = 0: continuous, else
/// discrete with period Ts in s), with its provenance (design, method, plant, command...).
struct ControllerFile {
  StateSpace controller;
  std::map<std::string, std::string> provenance;
};
void save_controller(const std::string& path, const ControllerFile& c);
ControllerFile load_controller(const std::string& path);

}  // namespace sdtk
