#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "sdtk/model/io.h"
#include "sdtk/runtime/nodes.h"

namespace sdtk::runtime {

namespace {

// The `reliability` key's values (QosSettings::reliable).
enum class Reliability { kReliable, kBestEffort };
constexpr EnumNames<Reliability, 2> kReliabilityNames{
    {{Reliability::kReliable, "reliable"}, {Reliability::kBestEffort, "best-effort"}}};

// security: {dir: DIR, identity: NAME}; dir relative to the configuration file's folder.
SecurityConfig load_security_section(const YAML::Node& node, const std::string& path) {
  const int line = node.Mark().line + 1;
  if (!node.IsMap() || !node["dir"])
    throw InputError(
        fmt::format("{}: line {}: security must be a map with the key dir (and optionally identity)", path, line));
  SecurityConfig s;
  for (const auto& kv : node) {
    const auto key = kv.first.as<std::string>();
    if (key != "dir" && key != "identity")
      throw InputError(fmt::format("{}: line {}: unknown key 'security.{}' (known: dir, identity)", path,
                                   kv.first.Mark().line + 1, key));
    if (!kv.second.IsScalar() || kv.second.as<std::string>().empty())
      throw InputError(
          fmt::format("{}: line {}: security.{} must be a non-empty text", path, kv.second.Mark().line + 1, key));
  }
  const std::filesystem::path dir = node["dir"].as<std::string>();
  s.dir = (dir.is_absolute() ? dir : std::filesystem::path(path).parent_path() / dir).string();
  if (node["identity"]) s.identity = node["identity"].as<std::string>();
  return s;
}

}  // namespace

NodeConfig load_node_config(const std::string& path) {
  const YAML::Node root = load_yaml_file(path);
  if (!root.IsMap()) throw InputError(fmt::format("{}: a runtime configuration is a map of keys", path));
  static const std::set<std::string> known{"domain",         "partition",  "reliability",    "history_depth",
                                           "max_blocking_s", "cyclonedds", "peer_timeout_s", "security"};
  for (const auto& kv : root) {
    const auto key = kv.first.as<std::string>();
    if (!known.count(key))
      throw InputError(
          fmt::format("{}: line {}: unknown key '{}' (known: domain, partition, reliability, "
                      "history_depth, max_blocking_s, cyclonedds, peer_timeout_s, security)",
                      path, kv.first.Mark().line + 1, key));
  }
  NodeConfig c;
  const auto integer = [&](const char* key, double lo, double hi) {
    const double v = scalar_from_yaml(root, key, path);
    if (v != std::floor(v) || v < lo || v > hi)
      throw InputError(fmt::format("{}: {} = {} must be an integer in [{}, {}]", path, key, v, lo, hi));
    return static_cast<int>(v);
  };
  if (root["domain"]) c.domain = integer("domain", 0, 232);
  if (root["history_depth"]) c.qos.history_depth = integer("history_depth", 1, 1000);
  if (root["max_blocking_s"]) {
    c.qos.max_blocking_s = scalar_from_yaml(root, "max_blocking_s", path);
    if (c.qos.max_blocking_s < 0) throw InputError(fmt::format("{}: max_blocking_s must not be negative", path));
  }
  if (root["partition"]) c.qos.partition = text_from_yaml(root, "partition", path);
  if (root["reliability"]) {
    const auto r = parse_enum(kReliabilityNames, text_from_yaml(root, "reliability", path),
                              fmt::format("{}: line {}: reliability", path, root["reliability"].Mark().line + 1));
    c.qos.reliable = r == Reliability::kReliable;
  }
  if (root["cyclonedds"]) c.cyclone_config = text_from_yaml(root, "cyclonedds", path);
  if (root["peer_timeout_s"]) {
    c.peer_timeout_s = scalar_from_yaml(root, "peer_timeout_s", path);
    if (!(c.peer_timeout_s > 0) || !std::isfinite(c.peer_timeout_s))
      throw InputError(fmt::format("{}: peer_timeout_s must be positive and finite", path));
  }
  if (root["security"]) c.security = load_security_section(root["security"], path);
  return c;
}

}  // namespace sdtk::runtime
