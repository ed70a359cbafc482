// sdtk security init: the DDS Security directory of the runtime (runtime/security.h).
#include <fmt/format.h>

#include <memory>
#include <sstream>

#include "command_registry.h"
#include "sdtk/runtime/security.h"

namespace sdtk::cli {
namespace {

using namespace sdtk::runtime;

struct InitArgs {
  std::string dir;
  std::string nodes = "plant,controller,attitude,position";
  bool force = false;
  int days = 3650;
  bool json = false;
};

std::vector<std::string> split_nodes(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) out.push_back(item);
  return out;
}

void run_security_init(const InitArgs& a) {
  SecurityInitOptions o;
  o.dir = a.dir;
  o.nodes = split_nodes(a.nodes);
  o.force = a.force;
  o.days = a.days;
  const SecurityInitSummary s = create_security_dir(o);
  nlohmann::json nodes = nlohmann::json::array();
  for (const auto& n : s.nodes) {
    const RoleGrant& g = security_role(n);
    nodes.push_back({{"node", n},
                     {"subject", fmt::format("CN={},O=sdtk", n)},
                     {"certificate", fmt::format("{}/{}/cert.pem", s.dir, n)},
                     {"private_key", fmt::format("{}/{}/key.pem", s.dir, n)},
                     {"permissions", fmt::format("{}/{}/permissions.p7s", s.dir, n)},
                     {"publish", g.publish},
                     {"subscribe", g.subscribe}});
  }
  if (a.json) {
    print_json({{"dir", s.dir},
                {"ca_certificate", s.dir + "/ca_cert.pem"},
                {"ca_private_key", s.dir + "/ca_key.pem"},
                {"governance", s.dir + "/governance.p7s"},
                {"not_before", s.not_before},
                {"not_after", s.not_after},
                {"nodes", nodes}});
    return;
  }
  fmt::print("DDS Security directory {} (valid {} to {} UTC)\n", s.dir, s.not_before, s.not_after);
  fmt::print("  CA: ca_cert.pem (identities and documents), ca_key.pem (keep it off the vehicles)\n");
  fmt::print(
      "  governance.p7s: authentication and join access control, discovery and liveliness encrypted,\n"
      "    every topic read/write access-controlled, payload encrypted, submessages signed\n");
  for (const auto& n : nodes)
    fmt::print("  {}/: cert.pem, key.pem, permissions.p7s: publishes {}\n", n["node"].get<std::string>(),
               fmt::join(n["publish"].get<std::vector<std::string>>(), ", "));
  fmt::print("Run each node with --secure {} (a host needs ca_cert.pem, governance.p7s and its node's folder).\n",
             s.dir);
}

void register_security(CLI::App& app) {
  auto* security =
      app.add_subcommand("security", "DDS Security for the runtime (certificates, governance, permissions)");
  security->require_subcommand(1);
  auto a = std::make_shared<InitArgs>();
  auto* init = security->add_subcommand(
      "init", "Create a CA, one identity per node and the signed governance and permissions (openssl)");
  init->add_option("DIR", a->dir, "directory to create (refused if it exists and is not empty, unless --force)")
      ->required();
  init->add_option("--nodes", a->nodes,
                   "nodes to create identities for, comma-separated: plant, controller, attitude, "
                   "position")
      ->capture_default_str();
  init->add_flag("--force", a->force, "replace an existing non-empty DIR (only once the new one is complete)");
  init->add_option("--days", a->days, "validity of the certificates and permissions, days")
      ->check(CLI::Range(1, 36500))
      ->capture_default_str();
  init->add_flag("--json", a->json, "print one JSON object");
  init->callback([a] { run_security_init(*a); });
}

SDTK_REGISTER_COMMANDS(register_security);

}  // namespace
}  // namespace sdtk::cli
