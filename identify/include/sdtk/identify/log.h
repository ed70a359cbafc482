#pragma once
// Motor logs for identification: CSV files (with a header row, or headerless with columns
// named by number) read into time, command and output arrays in the units of the fit.
//
// Three kinds of experiment:
//   kStand  command and thrust (a thrust stand with the command logged)
//   kStep   output only: the command stepped at unknown times by an unknown size
//   kFlight command and vertical specific force / acceleration (thrust over mass, plus an
//           offset for gravity and sensor bias)
// Stand and flight logs are the same to the fit (output = Kf * lag(command) + offset); the
// kind only names what the output and Kf mean.
#include <Eigen/Dense>
#include <optional>
#include <string>
#include <vector>

#include "sdtk/model/enum_names.h"

namespace sdtk::identify {

enum class LogKind { kStand, kStep, kFlight };
inline constexpr EnumNames<LogKind, 3> kLogKindNames{
    {{LogKind::kStand, "stand"}, {LogKind::kStep, "step"}, {LogKind::kFlight, "flight"}}};
/// "stand", "step", "flight".
const char* to_string(LogKind kind);
/// Inverse of to_string; throws InputError naming `context` for anything else.
LogKind log_kind_from_string(const std::string& s, const std::string& context);

/// How to read one log: which columns, their scale, the time window. A column is a header
/// name or a 1-based column number (the only way for a headerless file). A file has a
/// header when a cell of its first non-empty line is not a number.
struct LogSpec {
  LogKind kind = LogKind::kStand;
  std::string time = "1";    ///< time column
  std::string input;         ///< command column (empty for kStep)
  std::string output = "2";  ///< measured output column
  double time_scale = 1.0;   ///< column value * time_scale = s (0.001 for ms)
  double input_scale = 1.0;  ///< command used in the fit = input_scale * column + input_offset
  double input_offset = 0.0;
  double output_scale = 1.0;  ///< output = output_scale * column + output_offset
  double output_offset = 0.0;
  std::optional<double> from_s;  ///< keep samples with from_s <= t (s, after scaling)
  std::optional<double> to_s;    ///< ... and t <= to_s
  std::string input_unit = "command unit";
  std::string output_unit = "N";
  /// For kStep: the command change of the first step (command units), when it is known.
  /// Then the step size is Kf * step_command; otherwise it is a parameter of its own.
  std::optional<double> step_command;

  bool has_input() const { return kind != LogKind::kStep; }
};

/// One log in the units of the fit.
struct MotorLog {
  std::string name;  ///< the file (or a label), used in messages and reports
  LogSpec spec;
  Eigen::VectorXd t;   ///< s, strictly increasing
  Eigen::VectorXd u;   ///< command (empty for kStep)
  Eigen::VectorXd y;   ///< output
  int first_line = 0;  ///< file line of the first kept sample (for messages)
  int last_line = 0;

  Eigen::Index size() const { return t.size(); }
  /// Throws InputError (naming `name`) unless t is strictly increasing, every value is
  /// finite, u (if used) is not constant and there are at least `min_samples` samples.
  void validate(int min_samples = 10) const;
};

/// Reads a CSV log. Throws InputError naming the file, line and column for: a missing file,
/// an empty file, a missing or misnamed column (listing the header), a short row, a cell
/// that is not a number, NaN or Inf, time not increasing or a duplicate time stamp, a
/// constant command, fewer than 10 samples in the window.
MotorLog read_log(const std::string& path, const LogSpec& spec);

/// Reads the column mapping from a YAML file: keys kind, time, input, output, time_scale,
/// input_scale, input_offset, output_scale, output_offset, from, to, input_unit,
/// output_unit, step_command (all optional; unknown keys are errors), on top of `base`.
LogSpec load_log_spec(const std::string& path, LogSpec base = {});

/// Writes a log as CSV with the header "t,u,y" (or "t,y" without command) that read_log
/// reads with LogSpec{time = "t", input = "u", output = "y"}; 17 significant digits.
void write_log_csv(const std::string& path, const MotorLog& log);

}  // namespace sdtk::identify
