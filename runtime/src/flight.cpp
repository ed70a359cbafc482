#include "sdtk/runtime/flight.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include "sdtk/model/error.h"

namespace sdtk::runtime {
namespace {

namespace fs = std::filesystem;

// Refuses keys outside `known` and keys given twice (yaml-cpp keeps both silently).
void check_keys(const YAML::Node& node, const std::set<std::string>& known, const std::string& file,
                const std::string& section) {
  if (!node.IsMap()) throw InputError(fmt::format("{}: {} must be a map of keys", file, section));
  std::set<std::string> seen;
  for (const auto& kv : node) {
    const auto key = kv.first.as<std::string>();
    const int line = kv.first.Mark().line + 1;
    if (!known.count(key)) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw InputError(fmt::format("{}: line {}: unknown key '{}' in {} (known: {})", file, line, key, section, list));
    }
    if (!seen.insert(key).second)
      throw InputError(fmt::format("{}: line {}: key '{}' given twice in {}", file, line, key, section));
  }
}

double positive(const YAML::Node& node, const std::string& key, const std::string& file, double fallback) {
  if (!node[key]) return fallback;
  const double v = scalar_from_yaml(node, key, file);
  if (!(v > 0))
    throw InputError(fmt::format("{}: line {}: {} = {} must be positive", file, node[key].Mark().line + 1, key, v));
  return v;
}

CompensationSpec load_compensation(const YAML::Node& node, const std::string& file, const std::string& which,
                                   double rate_hz) {
  check_keys(node, {"A", "B", "C", "L"}, file, "compensation." + which);
  CompensationSpec c;
  c.model.A = matrix_from_yaml(node, "A", file);
  c.model.B = matrix_from_yaml(node, "B", file);
  c.model.C = matrix_from_yaml(node, "C", file);
  c.model.D = Eigen::MatrixXd::Zero(c.model.C.rows(), c.model.B.cols());
  c.model.Ts = 1.0 / rate_hz;
  c.L = optional_matrix_from_yaml(node, "L", file).value_or(Eigen::MatrixXd());
  c.model.validate(fmt::format("{}: compensation.{}", file, which));
  return c;
}

void load_fallback(const YAML::Node& node, const std::string& file, FallbackSettings& f) {
  check_keys(
      node,
      {"hold_s", "level_s", "descent_rate_m_s", "max_age_s", "watchdog_s", "leveller_s", "brake_gain_1_s", "rejoin_s"},
      file, "fallback");
  f.hold_s = positive(node, "hold_s", file, f.hold_s);
  f.level_s = positive(node, "level_s", file, f.level_s);
  f.max_age_s = positive(node, "max_age_s", file, f.max_age_s);
  f.watchdog_s = positive(node, "watchdog_s", file, f.watchdog_s);
  f.leveller_s = positive(node, "leveller_s", file, f.leveller_s);
  f.rejoin_s = positive(node, "rejoin_s", file, f.rejoin_s);
  if (node["descent_rate_m_s"]) f.descent_rate_m_s = scalar_from_yaml(node, "descent_rate_m_s", file);
  if (node["brake_gain_1_s"]) f.brake_gain_1_s = scalar_from_yaml(node, "brake_gain_1_s", file);
}

void emit_compensation(YAML::Emitter& out, const char* key, const CompensationSpec& c) {
  out << YAML::Key << key << YAML::Value << YAML::BeginMap;
  for (const auto& [k, m] : {std::pair{"A", &c.model.A}, std::pair{"B", &c.model.B}, std::pair{"C", &c.model.C}}) {
    out << YAML::Key << k << YAML::Value;
    emit_matrix(out, *m);
  }
  if (c.L.size() > 0) {
    out << YAML::Key << "L" << YAML::Value;
    emit_matrix(out, c.L);
  }
  out << YAML::EndMap;
}

}  // namespace

StateSpace FlightFile::attitude_controller() const {
  return block_diagonal({loops[0].controller, loops[1].controller, loops[2].controller});
}

StateSpace FlightFile::position_controller() const {
  return block_diagonal({loops[3].controller, loops[4].controller, loops[5].controller});
}

void FlightFile::validate(const std::string& what) const {
  if (!(inner_rate_hz > 0) || !(outer_rate_hz > 0) || !std::isfinite(inner_rate_hz) || outer_rate_hz > inner_rate_hz)
    throw InputError(
        fmt::format("{}: rates {} Hz (inner) and {} Hz (outer) must be positive, the outer at most the inner", what,
                    inner_rate_hz, outer_rate_hz));
  const double ratio = inner_rate_hz / outer_rate_hz;
  if (std::abs(ratio - std::round(ratio)) > 1e-9)
    throw InputError(fmt::format("{}: the inner rate {} Hz must be a whole multiple of the outer rate {} Hz", what,
                                 inner_rate_hz, outer_rate_hz));
  for (std::size_t i = 0; i < loops.size(); ++i) {
    const StateSpace& k = loops[i].controller;
    const std::string name = fmt::format("{}: loops.{} ({})", what, kFlightLoops[i], loop_files[i]);
    k.validate(name);
    const double rate = i < 3 ? inner_rate_hz : outer_rate_hz;
    if (!k.is_discrete() || std::abs(k.Ts * rate - 1.0) > 1e-9)
      throw InputError(fmt::format("{}: Ts = {} s, the {} node runs at {} Hz (Ts = {} s); discretize it for that rate",
                                   name, k.Ts, i < 3 ? "attitude" : "position", rate, 1.0 / rate));
    if (k.inputs() != kFlightLoopInputs[i] || k.outputs() != 1)
      throw InputError(fmt::format("{}: reads {} and writes {} signals; the loop reads {} and writes 1", name,
                                   k.inputs(), k.outputs(), kFlightLoopInputs[i]));
  }
  if (!(tilt_limit_rad > 0) || !(tilt_limit_rad < M_PI / 2))
    throw InputError(fmt::format("{}: limits.tilt_rad = {} must be in (0, pi/2)", what, tilt_limit_rad));
  try {
    fallback.validate();
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", what, e.what()));
  }
  const auto check_model = [&](const std::optional<CompensationSpec>& c, int inputs, int outputs, const char* which) {
    if (c && (c->model.inputs() != inputs || c->model.outputs() != outputs))
      throw InputError(fmt::format("{}: compensation.{} has {} inputs and {} outputs, the node {} and {}", what, which,
                                   c->model.inputs(), c->model.outputs(), inputs, outputs));
  };
  check_model(attitude_compensation, 3, 8, "attitude");
  check_model(position_compensation, 3, 3, "position");
}

FlightFile load_flight(const std::string& path) {
  const YAML::Node root = load_yaml_file(path);
  check_keys(root, {"inner_rate_hz", "outer_rate_hz", "loops", "compensation", "limits", "fallback"}, path,
             "the flight file");
  FlightFile f;
  f.inner_rate_hz = positive(root, "inner_rate_hz", path, f.inner_rate_hz);
  f.outer_rate_hz = positive(root, "outer_rate_hz", path, f.outer_rate_hz);
  if (!root["loops"]) throw InputError(fmt::format("{}: missing key 'loops' (the six controller files)", path));
  const YAML::Node loops = root["loops"];
  check_keys(loops, {kFlightLoops.begin(), kFlightLoops.end()}, path, "loops");
  const fs::path dir = fs::path(path).parent_path();
  for (std::size_t i = 0; i < kFlightLoops.size(); ++i) {
    if (!loops[kFlightLoops[i]]) throw InputError(fmt::format("{}: loops: missing key '{}'", path, kFlightLoops[i]));
    // text_from_yaml: a list or map here is InputError naming the key, not yaml-cpp's bad conversion.
    f.loop_files[i] = text_from_yaml(loops, kFlightLoops[i], path);
    const fs::path file = fs::path(f.loop_files[i]).is_absolute() ? fs::path(f.loop_files[i]) : dir / f.loop_files[i];
    f.loops[i] = load_controller(file.string());
  }
  if (const YAML::Node c = root["compensation"]) {
    check_keys(c, {"attitude", "position"}, path, "compensation");
    if (c["attitude"]) f.attitude_compensation = load_compensation(c["attitude"], path, "attitude", f.inner_rate_hz);
    if (c["position"]) f.position_compensation = load_compensation(c["position"], path, "position", f.outer_rate_hz);
  }
  if (const YAML::Node l = root["limits"]) {
    check_keys(l, {"tilt_rad"}, path, "limits");
    f.tilt_limit_rad = positive(l, "tilt_rad", path, f.tilt_limit_rad);
  }
  if (root["fallback"]) load_fallback(root["fallback"], path, f.fallback);
  f.validate(path);
  return f;
}

void save_flight(const std::string& path, const FlightFile& f) {
  f.validate(path);
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap;
  out << YAML::Key << "inner_rate_hz" << YAML::Value << f.inner_rate_hz;
  out << YAML::Key << "outer_rate_hz" << YAML::Value << f.outer_rate_hz;
  out << YAML::Key << "loops" << YAML::Value << YAML::BeginMap;
  for (std::size_t i = 0; i < kFlightLoops.size(); ++i)
    out << YAML::Key << kFlightLoops[i] << YAML::Value << f.loop_files[i];
  out << YAML::EndMap;
  if (f.attitude_compensation || f.position_compensation) {
    out << YAML::Key << "compensation" << YAML::Value << YAML::BeginMap;
    if (f.attitude_compensation) emit_compensation(out, "attitude", *f.attitude_compensation);
    if (f.position_compensation) emit_compensation(out, "position", *f.position_compensation);
    out << YAML::EndMap;
  }
  out << YAML::Key << "limits" << YAML::Value << YAML::BeginMap << YAML::Key << "tilt_rad" << YAML::Value
      << f.tilt_limit_rad << YAML::EndMap;
  const FallbackSettings& b = f.fallback;
  out << YAML::Key << "fallback" << YAML::Value << YAML::BeginMap;
  for (const auto& [k, v] : {std::pair{"hold_s", b.hold_s}, std::pair{"level_s", b.level_s},
                             std::pair{"descent_rate_m_s", b.descent_rate_m_s}, std::pair{"max_age_s", b.max_age_s},
                             std::pair{"watchdog_s", b.watchdog_s}, std::pair{"leveller_s", b.leveller_s},
                             std::pair{"brake_gain_1_s", b.brake_gain_1_s}, std::pair{"rejoin_s", b.rejoin_s}})
    out << YAML::Key << k << YAML::Value << v;
  out << YAML::EndMap << YAML::EndMap;
  const fs::path dir = fs::path(path).parent_path();
  for (std::size_t i = 0; i < kFlightLoops.size(); ++i) {
    const fs::path file = fs::path(f.loop_files[i]).is_absolute() ? fs::path(f.loop_files[i]) : dir / f.loop_files[i];
    save_controller(file.string(), f.loops[i]);
  }
  std::ofstream o(path);
  if (!o) throw InputError(fmt::format("{}: cannot write file", path));
  o << out.c_str() << "\n";
  if (!o) throw InputError(fmt::format("{}: write failed", path));
}

}  // namespace sdtk::runtime
