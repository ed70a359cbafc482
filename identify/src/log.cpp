#include "sdtk/identify/log.h"

#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <fstream>
#include <set>
#include <sstream>

#include "sdtk/model/csv.h"
#include "sdtk/model/error.h"
#include "sdtk/model/io.h"

namespace sdtk::identify {
namespace {

bool is_column_number(const std::string& s) {
  return !s.empty() && s.find_first_not_of("0123456789") == std::string::npos;
}

struct Column {
  std::string label;  ///< as given by the user
  int index;          ///< 0-based
};

Column resolve(const std::string& what, const std::string& column, const std::vector<std::string>& header,
               std::size_t fields, const std::string& path) {
  if (is_column_number(column)) {
    // from_chars, not std::stoi: a number past int's range is out of range here too, not an
    // escaping std::out_of_range (seen while writing fuzz/fuzz_log_spec.cpp).
    std::size_t n = 0;
    const auto [end, ec] = std::from_chars(column.data(), column.data() + column.size(), n);
    if (ec != std::errc() || n < 1 || n > fields)
      throw InputError(fmt::format("{}:1: {} column number {} is out of range (the file has {} columns)", path, what,
                                   column, fields));
    return {column, static_cast<int>(n - 1)};
  }
  if (header.empty())
    throw InputError(
        fmt::format("{}:1: {} column '{}' named, but the file has no header row (use a column "
                    "number)",
                    path, what, column));
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == column) return {column, static_cast<int>(i)};
  std::string names;
  for (const auto& h : header) names += (names.empty() ? "" : ", ") + h;
  throw InputError(fmt::format("{}:1: no {} column '{}' (the header has: {})", path, what, column, names));
}

}  // namespace

const char* to_string(LogKind kind) { return enum_name(kLogKindNames, kind); }

LogKind log_kind_from_string(const std::string& s, const std::string& context) {
  return parse_enum(kLogKindNames, s, context + ": kind");
}

void MotorLog::validate(int min_samples) const {
  if (size() < min_samples)
    throw InputError(fmt::format("{}: {} samples in the fitted window, at least {} needed", name, size(), min_samples));
  if (spec.has_input() && u.size() != t.size())
    throw InputError(fmt::format("{}: {} commands for {} time stamps", name, u.size(), t.size()));
  if (y.size() != t.size())
    throw InputError(fmt::format("{}: {} outputs for {} time stamps", name, y.size(), t.size()));
  for (Eigen::Index k = 0; k < size(); ++k) {
    if (!std::isfinite(t[k]) || !std::isfinite(y[k]) || (spec.has_input() && !std::isfinite(u[k])))
      throw InputError(fmt::format("{}: sample {} is not finite", name, k + 1));
    if (k > 0 && !(t[k] > t[k - 1]))
      throw InputError(
          fmt::format("{}: sample {}: time {} s does not increase (previous {} s)", name, k + 1, t[k], t[k - 1]));
  }
  if (spec.has_input() && u.maxCoeff() == u.minCoeff())
    throw InputError(
        fmt::format("{}: the command is constant ({}) over the fitted window: it cannot "
                    "excite the motor",
                    name, u[0]));
}

MotorLog read_log(const std::string& path, const LogSpec& spec) {
  CsvReader records(path);
  const long max_rows = input_limits().max_log_rows;

  std::vector<std::string_view> cells;
  std::vector<std::string> header;
  Column time_col{}, input_col{}, output_col{};
  bool columns_known = false;
  std::vector<double> t, u, y;
  int first_kept = 0, last_kept = 0;
  long rows = 0;
  int previous_line = 0;
  double previous_t = 0;
  const std::string input_name = spec.has_input() ? spec.input : "";
  if (spec.has_input() && spec.input.empty())
    throw InputError(fmt::format("{}: a {} log needs an input (command) column", path, to_string(spec.kind)));

  while (records.next(cells)) {
    const int line_no = records.line();
    if (!columns_known) {
      double x;
      bool all_numbers = true;
      for (auto c : cells) all_numbers = all_numbers && parse_csv_number(c, x);
      if (!all_numbers) {
        for (auto c : cells) header.emplace_back(c);
      }
      time_col = resolve("time", spec.time, header, cells.size(), path);
      if (spec.has_input()) input_col = resolve("input", input_name, header, cells.size(), path);
      output_col = resolve("output", spec.output, header, cells.size(), path);
      columns_known = true;
      if (!all_numbers) continue;
    }
    if (++rows > max_rows)
      throw InputError(
          fmt::format("{}:{}: more than {} data rows (limit SDTK_MAX_LOG_ROWS; at 500 Hz that is "
                      "{:.1f} h of log)",
                      path, line_no, max_rows, static_cast<double>(max_rows) / 500.0 / 3600.0));
    auto value = [&](const Column& c, const char* what) {
      if (static_cast<std::size_t>(c.index) >= cells.size())
        throw InputError(fmt::format("{}:{}:{}: missing cell: {} fields, the {} column '{}' is column {}", path,
                                     line_no, c.index + 1, cells.size(), what, c.label, c.index + 1));
      const std::string_view cell = cells[c.index];
      double x;
      if (!parse_csv_number(cell, x))
        throw InputError(fmt::format("{}:{}:{}: '{}' in the {} column '{}' is not a number", path, line_no, c.index + 1,
                                     cell, what, c.label));
      if (!std::isfinite(x))
        throw InputError(fmt::format("{}:{}:{}: '{}' in the {} column '{}' is not finite", path, line_no, c.index + 1,
                                     cell, what, c.label));
      return x;
    };
    const double tk = spec.time_scale * value(time_col, "time");
    const double yk = spec.output_scale * value(output_col, "output") + spec.output_offset;
    const double uk = spec.has_input() ? spec.input_scale * value(input_col, "input") + spec.input_offset : 0.0;
    if (previous_line > 0) {
      if (tk == previous_t)
        throw InputError(fmt::format("{}:{}:{}: duplicate time stamp {} s (the same as line {})", path, line_no,
                                     time_col.index + 1, tk, previous_line));
      if (tk < previous_t)
        throw InputError(
            fmt::format("{}:{}:{}: time {} s is before the previous stamp {} s (line {}): time "
                        "must increase",
                        path, line_no, time_col.index + 1, tk, previous_t, previous_line));
    }
    previous_t = tk;
    previous_line = line_no;
    if ((spec.from_s && tk < *spec.from_s) || (spec.to_s && tk > *spec.to_s)) continue;
    t.push_back(tk);
    y.push_back(yk);
    if (spec.has_input()) u.push_back(uk);
    if (first_kept == 0) first_kept = line_no;
    last_kept = line_no;
  }
  if (!columns_known) throw InputError(fmt::format("{}:1: the file is empty (no header, no samples)", path));
  if (t.empty())
    throw InputError(fmt::format("{}: no samples{}", path, (spec.from_s || spec.to_s) ? " in the time window" : ""));

  MotorLog log;
  log.name = path;
  log.spec = spec;
  log.t = Eigen::Map<Eigen::VectorXd>(t.data(), t.size());
  log.y = Eigen::Map<Eigen::VectorXd>(y.data(), y.size());
  if (spec.has_input()) log.u = Eigen::Map<Eigen::VectorXd>(u.data(), u.size());
  log.first_line = first_kept;
  log.last_line = last_kept;
  if (spec.has_input() && log.u.maxCoeff() == log.u.minCoeff())
    throw InputError(
        fmt::format("{}:{}-{}:{}: the input column '{}' is constant ({}) over the fitted window: "
                    "it cannot excite the motor",
                    path, log.first_line, log.last_line, input_col.index + 1, input_col.label, log.u[0]));
  log.validate();
  return log;
}

LogSpec load_log_spec(const std::string& path, LogSpec base) {
  const YAML::Node root = load_yaml_file(path);
  check_keys(root,
             {"kind", "time", "input", "output", "time_scale", "input_scale", "input_offset", "output_scale",
              "output_offset", "from", "to", "input_unit", "output_unit", "step_command"},
             path);
  auto text = [&](const char* key, std::string& field) {
    if (root[key]) field = text_from_yaml(root, key, path);
  };
  auto number = [&](const char* key, double& field) {
    if (root[key]) field = scalar_from_yaml(root, key, path);
  };
  if (root["kind"]) base.kind = log_kind_from_string(text_from_yaml(root, "kind", path), path + ": key 'kind'");
  text("time", base.time);
  text("input", base.input);
  text("output", base.output);
  text("input_unit", base.input_unit);
  text("output_unit", base.output_unit);
  number("time_scale", base.time_scale);
  number("input_scale", base.input_scale);
  number("input_offset", base.input_offset);
  number("output_scale", base.output_scale);
  number("output_offset", base.output_offset);
  if (root["from"]) base.from_s = scalar_from_yaml(root, "from", path);
  if (root["to"]) base.to_s = scalar_from_yaml(root, "to", path);
  if (root["step_command"]) base.step_command = scalar_from_yaml(root, "step_command", path);
  return base;
}

void write_log_csv(const std::string& path, const MotorLog& log) {
  const bool with_input = log.u.size() == log.t.size();
  require_finite(log.t, path + ": time");
  require_finite(log.y, path + ": output");
  if (with_input) require_finite(log.u, path + ": command");
  std::string text = with_input ? "t,u,y\n" : "t,y\n";
  for (Eigen::Index k = 0; k < log.size(); ++k) {
    if (with_input) fmt::format_to(std::back_inserter(text), "{:.17g},{:.17g},{:.17g}\n", log.t[k], log.u[k], log.y[k]);
    else fmt::format_to(std::back_inserter(text), "{:.17g},{:.17g}\n", log.t[k], log.y[k]);
  }
  write_output_file(path, text);
}

}  // namespace sdtk::identify
