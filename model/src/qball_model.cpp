// The QBall-X4 model file (qball_model.h) through the generic YAML readers of io.h.
#include "sdtk/model/qball_model.h"

#include <algorithm>
#include <fmt/format.h>
#include <optional>
#include <yaml-cpp/yaml.h>

#include "sdtk/model/error.h"
#include "sdtk/model/io.h"

namespace sdtk {
namespace {

constexpr const char* kTableDefault = "Table 3.1 default";
constexpr const char* kLimitAssumption =
    "assumption (the thesis states no range): 0 to twice the hover command, thrust-to-weight 2";

std::string string_at(const YAML::Node& v, const std::string& context) {
  if (!v.IsScalar()) throw InputError(fmt::format("{}: expected a string", context));
  return v.Scalar();
}

bool bool_at(const YAML::Node& v, const std::string& context) {
  try {
    if (v.IsScalar()) return v.as<bool>();
  } catch (const YAML::Exception&) {
  }
  throw InputError(fmt::format("{}: expected true or false", context));
}

IdentifiedParameter identified_entry(const std::string& name, const YAML::Node& n, const std::string& path) {
  const std::string key = "identified." + name;
  if (!n.IsMap()) throw InputError(fmt::format("{}: expected a map", yaml_location(path, key, n)));
  IdentifiedParameter e;
  e.name = name;
  for (const auto& kv : n) {
    const auto k = kv.first.as<std::string>();
    const std::string ctx = yaml_location(path, key + "." + k, kv.second);
    if (k == "value") e.value = number_from_yaml(kv.second, ctx);
    else if (k == "std") e.std = kv.second.IsNull() ? 0.0 : number_from_yaml(kv.second, ctx);
    else if (k == "unit") e.unit = string_at(kv.second, ctx);
    else if (k == "identifiable") e.identifiable = bool_at(kv.second, ctx);
    else if (k == "reason") e.reason = string_at(kv.second, ctx);
    else if (k == "logs") e.logs = string_at(kv.second, ctx);
    else throw InputError(fmt::format("{}: unknown key (known: value, std, unit, identifiable, reason, logs)", ctx));
  }
  if (!n["value"] || !n["unit"] || !n["identifiable"])
    throw InputError(fmt::format("{}: needs value, unit and identifiable", yaml_location(path, key, n)));
  return e;
}

// Model files written before the `identified` map carry the fit only as provenance text,
// "fitted: <value> <unit> (std ...)" or "fitted: <value> rad/s, std ...", with "NOT
// IDENTIFIABLE: <reason>"; read them into the same record.
std::optional<IdentifiedParameter> legacy_identified(const std::string& name, const QballModel& m) {
  const auto it = m.provenance.find(name);
  if (it == m.provenance.end() || it->second.rfind("fitted: ", 0) != 0) return std::nullopt;
  const std::string& text = it->second;
  IdentifiedParameter e;
  e.name = name;
  e.value = name == "Kf" ? m.parameters.Kf : m.parameters.delta;
  const std::size_t unit_start = text.find(' ', 8) + 1;
  const std::size_t unit_end = name == "Kf" ? text.find(" (std", unit_start) : text.find(',', unit_start);
  e.unit = unit_start == 0 || unit_end == std::string::npos ? "" : text.substr(unit_start, unit_end - unit_start);
  const std::size_t flag = text.find("NOT IDENTIFIABLE");
  e.identifiable = flag == std::string::npos;
  if (!e.identifiable) e.reason = text.substr(std::min(text.size(), flag + 18));
  if (const auto logs = m.provenance.find("logs"); logs != m.provenance.end()) e.logs = logs->second;
  return e;
}

// Whether the model uses the identified value (identify keeps the base model's Kf when the
// fit is in other units, and records the fit only).
bool applied(const IdentifiedParameter& e, const qball::Parameters& p) {
  return e.value == (e.name == "Kf" ? p.Kf : p.delta);
}

void check_kf_unit(const IdentifiedParameter& e, const qball::Parameters& p, const std::string& where_text) {
  if (e.name != "Kf" || !applied(e, p) || e.unit == kKfUnit) return;
  throw InputError(fmt::format(
      "{}: Kf was identified{} in '{}', but the model's Kf is {} per rotor; a flight log's gain is specific force "
      "per command unit, not the rotor thrust gain. Identify Kf from a thrust-stand log in N against the PWM "
      "command (sdtk identify --output-unit N --input-unit 'PWM unit'), or remove Kf from 'parameters' and "
      "'identified' to keep Table 3.1's",
      where_text, e.logs.empty() ? "" : " from " + e.logs, e.unit, kKfUnit));
}

}  // namespace

QballModel default_qball_model() {
  QballModel m;
  for (const char* k : {"Kf", "Ky", "delta", "m", "l", "Ixx", "Iyy", "Izz", "g"}) m.source[k] = kTableDefault;
  m.source["motor_pwm_min"] = m.source["motor_pwm_max"] = kLimitAssumption;
  return m;
}

QballModel load_qball_model(const std::string& path) {
  const YAML::Node root = load_yaml_file(path);
  check_keys(root, {"model", "parameters", "actuator_limits", "provenance", "identified"}, path);
  const YAML::Node params = root["parameters"];
  if (!params || !params.IsMap()) throw InputError(fmt::format("{}: missing map 'parameters'", path));
  QballModel m = default_qball_model();
  m.file = path;
  qball::Parameters& p = m.parameters;
  std::map<std::string, double*> fields = {{"Kf", &p.Kf},   {"Ky", &p.Ky},   {"delta", &p.delta},
                                           {"m", &p.m},     {"l", &p.l},     {"Ixx", &p.Ixx},
                                           {"Iyy", &p.Iyy}, {"Izz", &p.Izz}, {"g", &p.g}};
  check_keys(params, {"Kf", "Ky", "delta", "m", "l", "Ixx", "Iyy", "Izz", "g"}, path, "parameters");
  for (const auto& kv : params) {
    const auto key = kv.first.as<std::string>();
    auto it = fields.find(key);
    *it->second = number_from_yaml(kv.second, yaml_location(path, "parameters." + key, kv.second));
    m.source[key] = "file";
  }
  if (const YAML::Node lim = root["actuator_limits"]) {
    if (!lim.IsMap()) throw InputError(fmt::format("{}: expected a map", yaml_location(path, "actuator_limits", lim)));
    for (const auto& kv : lim) {
      const auto key = kv.first.as<std::string>();
      const std::string ctx = yaml_location(path, "actuator_limits." + key, kv.second);
      if (key == "motor_pwm_min") p.motor_pwm_min = number_from_yaml(kv.second, ctx);
      else if (key == "motor_pwm_max") p.motor_pwm_max = number_from_yaml(kv.second, ctx);
      else throw InputError(fmt::format("{}: unknown key (known: motor_pwm_min, motor_pwm_max)", ctx));
      m.source[key] = "file";
    }
  }
  if (const YAML::Node prov = root["provenance"]) {
    if (!prov.IsMap()) throw InputError(fmt::format("{}: expected a map", yaml_location(path, "provenance", prov)));
    for (const auto& kv : prov)
      m.provenance[kv.first.as<std::string>()] =
          string_at(kv.second, yaml_location(path, "provenance." + kv.first.as<std::string>(), kv.second));
  }
  if (const YAML::Node id = root["identified"]) {
    if (!id.IsMap()) throw InputError(fmt::format("{}: expected a map", yaml_location(path, "identified", id)));
    for (const auto& kv : id) {
      const auto name = kv.first.as<std::string>();
      if (name != "delta" && name != "Kf")
        throw InputError(
            fmt::format("{}: unknown key (known: delta, Kf)", yaml_location(path, "identified." + name, kv.first)));
      m.identified.push_back(identified_entry(name, kv.second, path));
      check_kf_unit(m.identified.back(), p, yaml_location(path, "identified.Kf.unit", kv.second["unit"]));
    }
  } else {
    for (const char* name : {"delta", "Kf"})
      if (auto e = legacy_identified(name, m)) {
        m.identified.push_back(*e);
        check_kf_unit(*e, p, yaml_location(path, std::string("provenance.") + name, root["provenance"][name]));
      }
  }
  p.validate(path);
  return m;
}

qball::Parameters load_qball_parameters(const std::string& path, std::vector<std::string>* from_file) {
  const QballModel m = load_qball_model(path);
  if (from_file)
    for (const auto& [key, source] : m.source)
      if (source == "file") from_file->push_back(key);
  return m.parameters;
}

void save_qball_parameters(const std::string& path, const qball::Parameters& p,
                           const std::map<std::string, std::string>& provenance,
                           const std::vector<IdentifiedParameter>& identified) {
  p.validate(path);
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap << YAML::Key << "model" << YAML::Value << "qball_x4";
  out << YAML::Key << "parameters" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "Kf" << YAML::Value << p.Kf << YAML::Comment("N per PWM unit");
  out << YAML::Key << "Ky" << YAML::Value << p.Ky << YAML::Comment("N m");
  out << YAML::Key << "delta" << YAML::Value << p.delta << YAML::Comment("rad/s");
  out << YAML::Key << "m" << YAML::Value << p.m << YAML::Comment("kg");
  out << YAML::Key << "l" << YAML::Value << p.l << YAML::Comment("m");
  out << YAML::Key << "Ixx" << YAML::Value << p.Ixx << YAML::Comment("kg m^2");
  out << YAML::Key << "Iyy" << YAML::Value << p.Iyy << YAML::Comment("kg m^2");
  out << YAML::Key << "Izz" << YAML::Value << p.Izz << YAML::Comment("kg m^2");
  out << YAML::Key << "g" << YAML::Value << p.g << YAML::Comment("m/s^2");
  out << YAML::EndMap;
  if (p.motor_pwm_min || p.motor_pwm_max) {
    out << YAML::Key << "actuator_limits" << YAML::Value << YAML::BeginMap;
    if (p.motor_pwm_min) out << YAML::Key << "motor_pwm_min" << YAML::Value << *p.motor_pwm_min;
    if (p.motor_pwm_max) out << YAML::Key << "motor_pwm_max" << YAML::Value << *p.motor_pwm_max;
    out << YAML::EndMap;
  }
  if (!provenance.empty()) {
    out << YAML::Key << "provenance" << YAML::Value << YAML::BeginMap;
    for (const auto& [k, v] : provenance) out << YAML::Key << k << YAML::Value << v;
    out << YAML::EndMap;
  }
  if (!identified.empty()) {
    out << YAML::Key << "identified" << YAML::Value << YAML::BeginMap;
    for (const auto& e : identified) {
      out << YAML::Key << e.name << YAML::Value << YAML::BeginMap;
      out << YAML::Key << "value" << YAML::Value << e.value << YAML::Key << "std" << YAML::Value << e.std;
      out << YAML::Key << "unit" << YAML::Value << e.unit << YAML::Key << "identifiable" << YAML::Value
          << e.identifiable;
      out << YAML::Key << "reason" << YAML::Value << e.reason << YAML::Key << "logs" << YAML::Value << e.logs;
      out << YAML::EndMap;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  write_output_file(path, std::string(out.c_str()) + "\n");
}

nlohmann::json to_json(const QballModel& m) {
  const qball::Parameters& p = m.parameters;
  nlohmann::json identified = nlohmann::json::array();
  for (const auto& e : m.identified)
    identified.push_back({{"parameter", e.name},
                          {"value", e.value},
                          {"std", e.std},
                          {"unit", e.unit},
                          {"identifiable", e.identifiable},
                          {"reason", e.reason},
                          {"logs", e.logs},
                          {"applied", applied(e, p)}});
  return {{"file", m.file.empty() ? nlohmann::json(nullptr) : nlohmann::json(m.file)},
          {"parameters",
           {{"Kf", p.Kf},
            {"Ky", p.Ky},
            {"delta", p.delta},
            {"m", p.m},
            {"l", p.l},
            {"Ixx", p.Ixx},
            {"Iyy", p.Iyy},
            {"Izz", p.Izz},
            {"g", p.g},
            {"motor_pwm_min", p.pwm_min()},
            {"motor_pwm_max", p.pwm_max()},
            {"hover_command", p.hover_command()}}},
          {"source", m.source},
          {"identified", identified}};
}

}  // namespace sdtk
