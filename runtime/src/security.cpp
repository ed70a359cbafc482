#include "sdtk/runtime/security.h"

#include <dds/dds.h>
#include <dlfcn.h>
#include <fmt/format.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include "sdtk/model/error.h"
#include "sdtk/runtime/process.h"

namespace sdtk::runtime {

namespace fs = std::filesystem;

namespace {

// Cyclone 0.10's access-control parser refuses domain ids above 230 in the documents.
constexpr int kMaxSecureDomain = 230;

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string topics_xml(const std::vector<std::string>& topics) {
  std::string s;
  for (const auto& t : topics) s += fmt::format("<topic>{}</topic>", xml_escape(t));
  return s;
}

std::string utc(std::chrono::system_clock::time_point t) {
  const std::time_t tt = std::chrono::system_clock::to_time_t(t);
  std::tm tm{};
  gmtime_r(&tt, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

}  // namespace

const std::vector<RoleGrant>& security_roles() {
  static const std::vector<RoleGrant> roles{
      {"plant", {"sdtk_measurement*", "sdtk_imu*", "sdtk_mocap*"}, {"sdtk_command*"}},
      {"controller", {"sdtk_command*"}, {"sdtk_measurement*", "sdtk_setpoint*"}},
      {"attitude", {"sdtk_command*"}, {"sdtk_measurement*", "sdtk_imu*", "sdtk_setpoint*"}},
      {"position", {"sdtk_setpoint*"}, {"sdtk_measurement*", "sdtk_mocap*"}},
  };
  return roles;
}

const RoleGrant& security_role(const std::string& role) {
  std::string known;
  for (const auto& r : security_roles()) {
    if (r.role == role) return r;
    known += (known.empty() ? "" : ", ") + r.role;
  }
  throw InputError(fmt::format("security: unknown node '{}' (known: {})", role, known));
}

SecurityFiles security_files(const std::string& dir, const std::string& identity) {
  const fs::path d = fs::absolute(dir);
  if (!fs::is_directory(d))
    throw InputError(fmt::format("security: {} is not a directory (create it with sdtk security init {})", dir, dir));
  const fs::path node = d / identity;
  SecurityFiles f{(d / "ca_cert.pem").string(), (node / "cert.pem").string(),    (node / "key.pem").string(),
                  (d / "ca_cert.pem").string(), (d / "governance.p7s").string(), (node / "permissions.p7s").string()};
  for (const std::string* p : {&f.identity_ca, &f.governance, &f.certificate, &f.private_key, &f.permissions}) {
    if (!fs::is_regular_file(*p))
      throw InputError(
          fmt::format("security: {} is missing: {} has no identity '{}' (create it with sdtk security "
                      "init {} --nodes ...,{})",
                      *p, dir, identity, dir, identity));
  }
  return f;
}

std::string security_plugin_dir() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&dds_create_participant), &info) == 0 || !info.dli_fname)
    throw Error("security: cannot locate the loaded Cyclone DDS library (dladdr)");
  const fs::path lib = fs::path(info.dli_fname).parent_path();
  for (const fs::path& dir : {lib, lib / "libddsc0debian"})
    if (fs::exists(dir / "libdds_security_auth.so") && fs::exists(dir / "libdds_security_ac.so") &&
        fs::exists(dir / "libdds_security_crypto.so"))
      return dir.string();
  throw Error(
      fmt::format("security: Cyclone DDS's security plugins (libdds_security_auth.so, _ac, _crypto) are not "
                  "in {} nor {}/libddsc0debian (Debian package libddsc0debian)",
                  lib.string(), lib.string()));
}

std::string cyclone_security_xml(const SecurityFiles& f) {
  const std::string lib = security_plugin_dir();
  const auto library = [&](const char* name, const char* plugin) {
    return fmt::format(R"(<Library path="{}" initFunction="init_{}" finalizeFunction="finalize_{}"/>)",
                       xml_escape((fs::path(lib) / fmt::format("libdds_security_{}.so", name)).string()), plugin,
                       plugin);
  };
  const auto file = [](const std::string& p) { return xml_escape("file:" + p); };
  return fmt::format(
      "<CycloneDDS><Domain id=\"any\"><Security>"
      "<Authentication>{}<IdentityCA>{}</IdentityCA><IdentityCertificate>{}</IdentityCertificate>"
      "<PrivateKey>{}</PrivateKey></Authentication>"
      "<AccessControl>{}<PermissionsCA>{}</PermissionsCA><Governance>{}</Governance>"
      "<Permissions>{}</Permissions></AccessControl>"
      "<Cryptographic>{}</Cryptographic>"
      "</Security></Domain></CycloneDDS>",
      library("auth", "authentication"), file(f.identity_ca), file(f.certificate), file(f.private_key),
      library("ac", "access_control"), file(f.permissions_ca), file(f.governance), file(f.permissions),
      library("crypto", "crypto"));
}

std::string secure_cyclone_config(const std::string& base, const SecurityConfig& security, const std::string& identity,
                                  int domain) {
  if (!security.enabled()) return base;
  if (domain < 0 || domain > kMaxSecureDomain)
    throw InputError(
        fmt::format("security: domain {} is outside 0-{}, the domains DDS Security documents can name in "
                    "Cyclone DDS 0.10",
                    domain, kMaxSecureDomain));
  const std::string id = security.identity.empty() ? identity : security.identity;
  if (id.empty()) throw InputError("security: no identity given for the node");
  const std::string fragment = cyclone_security_xml(security_files(security.dir, id));
  const char* env = std::getenv("CYCLONEDDS_URI");
  const std::string b = !base.empty() ? base : env ? env : "";
  return b.empty() ? fragment : b + "," + fragment;
}

std::string governance_xml() {
  return fmt::format(
      R"(<?xml version="1.0" encoding="UTF-8"?>
<!-- sdtk governance (sdtk security init): every participant authenticates and needs valid
     permissions to join; discovery and liveliness encrypted; on every topic read and write
     access control, the payload encrypted (AES-GCM) and the submessages signed (GMAC). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>{}</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>SIGN</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
)",
      kMaxSecureDomain);
}

std::string permissions_xml(const std::string& name, const RoleGrant& grant, const std::string& not_before,
                            const std::string& not_after) {
  const std::string scope =
      fmt::format("<domains><id_range><min>0</min><max>{}</max></id_range></domains>", kMaxSecureDomain);
  const std::string any_partition = "<partitions><partition>*</partition></partitions>";
  return fmt::format(
      R"(<?xml version="1.0" encoding="UTF-8"?>
<!-- sdtk permissions of {0} (sdtk security init): it may publish only its own topics. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="{0}">
      <subject_name>CN={0},O=sdtk</subject_name>
      <validity><not_before>{1}</not_before><not_after>{2}</not_after></validity>
      <allow_rule>
        {3}
        <publish><topics>{4}</topics>{6}</publish>
        <subscribe><topics>{5}</topics>{6}</subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
)",
      xml_escape(name), not_before, not_after, scope, topics_xml(grant.publish), topics_xml(grant.subscribe),
      any_partition);
}

namespace {

// Runs openssl with `args` in `work`; throws Error with its stderr when it fails.
class OpenSsl {
 public:
  OpenSsl(std::string program, fs::path work) : program_(std::move(program)), work_(std::move(work)) {}

  void operator()(std::vector<std::string> args) const {
    const std::string out = (work_ / ".openssl.out").string(), err = (work_ / ".openssl.err").string();
    args.insert(args.begin(), program_);
    int rc;
    try {
      ChildProcess p(args, out, err);
      rc = p.wait(std::chrono::seconds(60));
    } catch (const Error& e) {
      throw Error(fmt::format("security init: {} (install the Debian package openssl)", e.what()));
    }
    if (rc != 0) {
      std::string cmd;
      for (const auto& a : args) cmd += " " + a;
      throw Error(fmt::format("security init: openssl failed (exit {}):{}\n{}", rc, cmd, read_text_file(err)));
    }
  }
  void clean() const {
    fs::remove(work_ / ".openssl.out");
    fs::remove(work_ / ".openssl.err");
  }

 private:
  std::string program_;
  fs::path work_;
};

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out.flush()) throw Error(fmt::format("security init: cannot write {}", path.string()));
}

// An EC P-256 key, mode 0600 (genpkey writes it so only after the fact: tighten at once).
void make_key(const OpenSsl& openssl, const fs::path& key) {
  openssl({"genpkey", "-algorithm", "EC", "-pkeyopt", "ec_paramgen_curve:P-256", "-out", key.string()});
  fs::permissions(key, fs::perms::owner_read | fs::perms::owner_write, fs::perm_options::replace);
}

std::string random_serial() {
  std::random_device rd;
  return fmt::format("0x{:08x}{:08x}", rd() & 0x7fffffffu, rd());
}

void sign(const OpenSsl& openssl, const fs::path& xml, const fs::path& p7s, const fs::path& ca_cert,
          const fs::path& ca_key) {
  openssl({"smime", "-sign", "-text", "-in", xml.string(), "-out", p7s.string(), "-signer", ca_cert.string(), "-inkey",
           ca_key.string()});
  openssl({"smime", "-verify", "-in", p7s.string(), "-CAfile", ca_cert.string(), "-out", "/dev/null"});
}

// The node's key, certificate (signed by the CA, verified) and signed permissions in work/name.
void make_node(const OpenSsl& openssl, const fs::path& work, const std::string& name, int days,
               const SecurityInitSummary& s) {
  const fs::path dir = work / name, ca_cert = work / "ca_cert.pem", ca_key = work / "ca_key.pem";
  fs::create_directory(dir);
  make_key(openssl, dir / "key.pem");
  openssl({"req", "-new", "-key", (dir / "key.pem").string(), "-subj", fmt::format("/O=sdtk/CN={}", name), "-out",
           (dir / "cert.csr").string()});
  openssl({"x509", "-req", "-in", (dir / "cert.csr").string(), "-CA", ca_cert.string(), "-CAkey", ca_key.string(),
           "-set_serial", random_serial(), "-days", std::to_string(days), "-sha256", "-out",
           (dir / "cert.pem").string()});
  fs::remove(dir / "cert.csr");
  openssl({"verify", "-CAfile", ca_cert.string(), (dir / "cert.pem").string()});
  write_file(dir / "permissions.xml", permissions_xml(name, security_role(name), s.not_before, s.not_after));
  sign(openssl, dir / "permissions.xml", dir / "permissions.p7s", ca_cert, ca_key);
}

void check_init_options(const SecurityInitOptions& o) {
  if (o.dir.empty()) throw InputError("security init: no directory given");
  if (o.days < 1 || o.days > 36500)
    throw InputError(fmt::format("security init: --days {} is outside [1, 36500]", o.days));
  if (o.nodes.empty()) throw InputError("security init: --nodes is empty");
  std::set<std::string> seen;
  for (const auto& n : o.nodes) {
    security_role(n);
    if (!seen.insert(n).second) throw InputError(fmt::format("security init: node '{}' is given twice", n));
  }
  const fs::path dir = fs::absolute(o.dir);
  if (fs::exists(dir) && !fs::is_directory(dir))
    throw InputError(fmt::format("security init: {} exists and is not a directory", o.dir));
  if (fs::is_directory(dir) && !fs::is_empty(dir) && !o.force)
    throw InputError(fmt::format("security init: {} exists and is not empty (--force replaces it)", o.dir));
  if (!fs::is_directory(dir.parent_path()))
    throw InputError(fmt::format("security init: the folder {} does not exist", dir.parent_path().string()));
}

// Moves the finished `work` folder to `dir`, replacing an old one only once work is complete.
void move_into_place(const fs::path& work, const fs::path& dir) {
  if (!fs::exists(dir)) {
    fs::rename(work, dir);
    return;
  }
  std::string old = dir.string() + ".old-XXXXXX";
  if (!mkdtemp(old.data())) throw Error(fmt::format("security init: cannot create a folder beside {}", dir.string()));
  fs::remove(old);
  fs::rename(dir, old);
  fs::rename(work, dir);
  fs::remove_all(old);
}

}  // namespace

SecurityInitSummary create_security_dir(const SecurityInitOptions& o) {
  check_init_options(o);
  const fs::path dir = fs::absolute(o.dir).lexically_normal();
  std::string tmpl = (dir.parent_path() / (dir.filename().string() + ".tmp-XXXXXX")).string();
  if (!mkdtemp(tmpl.data())) throw Error(fmt::format("security init: cannot create a folder beside {}", o.dir));
  const fs::path work = tmpl;
  SecurityInitSummary s;
  s.dir = dir.string();
  s.nodes = o.nodes;
  const auto now = std::chrono::system_clock::now();
  s.not_before = utc(now);
  s.not_after = utc(now + std::chrono::hours(24) * o.days);
  try {
    const OpenSsl openssl(o.openssl, work);
    make_key(openssl, work / "ca_key.pem");
    openssl({"req", "-x509", "-new", "-key", (work / "ca_key.pem").string(), "-subj", "/O=sdtk/CN=sdtk CA", "-sha256",
             "-days", std::to_string(o.days), "-set_serial", random_serial(), "-out", (work / "ca_cert.pem").string()});
    write_file(work / "governance.xml", governance_xml());
    sign(openssl, work / "governance.xml", work / "governance.p7s", work / "ca_cert.pem", work / "ca_key.pem");
    for (const auto& n : o.nodes) make_node(openssl, work, n, o.days, s);
    openssl.clean();
    move_into_place(work, dir);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(work, ec);
    throw;
  }
  return s;
}

}  // namespace sdtk::runtime
