#pragma once
// DDS Security for the runtime (OMG DDS Security 1.1 with Cyclone DDS 0.10's builtin plugins,
// shipped in Debian's libddsc0debian): a certificate authority, one identity per node, a
// signed governance document and signed per-node permissions, made by `sdtk security init`;
// a node started with `--secure DIR` (or a `security:` section of the runtime YAML) loads
// its own identity (the folder named after its role) into Cyclone's domain configuration, so
// every participant it creates is authenticated, access-controlled and encrypted.
//
// The governance (one rule for every topic, domains 0-230): participants must authenticate
// (allow_unauthenticated_participants false) and hold valid permissions to join
// (enable_join_access_control); discovery and liveliness are encrypted; each topic has read
// and write access control, its payload is encrypted (AES-GCM, so also authenticated) and
// its submessages signed (GMAC), so that neither the data nor the heartbeats and
// acknowledgements can be forged. RTPS-level protection is off: the discovery, liveliness
// and data protections already cover every message that matters, at one operation less per
// packet. A node may publish only its own topics (security_roles()); everything else is
// denied by default.
#include <string>
#include <vector>

namespace sdtk::runtime {

/// Where a node finds its DDS Security files. Disabled when `dir` is empty.
struct SecurityConfig {
  std::string dir;       ///< made by `sdtk security init`
  std::string identity;  ///< the node's folder in dir; empty: the node's role
  bool enabled() const { return !dir.empty(); }
};

/// What one role may publish and subscribe (DDS Security topic expressions, fnmatch).
struct RoleGrant {
  std::string role;                    ///< plant, controller, attitude, position
  std::vector<std::string> publish;    ///< the only topics it may write
  std::vector<std::string> subscribe;  ///< the topics it may read
};

/// The roles `sdtk security init --nodes` knows, with their topics: the plant writes the
/// measurement topics (sdtk_measurement*, and the cascade's IMU and motion-capture topics),
/// the controller and the attitude node write the command topic (sdtk_command*), the
/// position node writes the set-point topic (sdtk_setpoint*).
const std::vector<RoleGrant>& security_roles();
/// The grant of `role`; throws InputError naming the known roles for another.
const RoleGrant& security_role(const std::string& role);

/// The six files of one participant (absolute paths).
struct SecurityFiles {
  std::string identity_ca;     ///< certificate of the CA that signed the identities
  std::string certificate;     ///< the node's identity certificate
  std::string private_key;     ///< its private key
  std::string permissions_ca;  ///< certificate of the CA that signed governance and permissions
  std::string governance;      ///< S/MIME-signed governance document
  std::string permissions;     ///< S/MIME-signed permissions of this node
};

/// The layout `sdtk security init` writes: DIR/ca_cert.pem (identity and permissions CA),
/// DIR/governance.p7s, DIR/<identity>/{cert.pem, key.pem, permissions.p7s}. Throws InputError
/// naming the first missing file (and the command that creates it).
SecurityFiles security_files(const std::string& dir, const std::string& identity);

/// Directory holding Cyclone's security plugins (libdds_security_auth.so, _ac, _crypto): next
/// to the loaded libddsc, or in its libddsc0debian/ subfolder (Debian). Throws Error when
/// they are not installed.
std::string security_plugin_dir();

/// The Cyclone configuration fragment (<CycloneDDS><Domain><Security>...) for these files.
std::string cyclone_security_xml(const SecurityFiles& files);

/// `base` (a Cyclone configuration; when empty, CYCLONEDDS_URI) followed by the security
/// fragment of `security` for `identity` (used when security.identity is empty): the
/// configuration a node passes to its Participant. Returns `base` unchanged when security is
/// disabled. Throws InputError for a missing file or a domain above 230 (the largest the
/// security documents can name in Cyclone 0.10), Error when the plugins are missing.
std::string secure_cyclone_config(const std::string& base, const SecurityConfig& security, const std::string& identity,
                                  int domain);

/// The governance document described in the file comment (unsigned XML).
std::string governance_xml();
/// The permissions document of the subject "CN=<name>,O=sdtk" with `grant`'s topics, in any
/// partition of domains 0-230, valid between the two UTC times ("YYYY-MM-DDTHH:MM:SS"),
/// everything else denied (unsigned XML).
std::string permissions_xml(const std::string& name, const RoleGrant& grant, const std::string& not_before,
                            const std::string& not_after);

struct SecurityInitOptions {
  std::string dir;
  std::vector<std::string> nodes{"plant", "controller", "attitude", "position"};
  bool force = false;  ///< replace an existing non-empty dir
  int days = 3650;     ///< validity of the certificates and permissions
  std::string openssl = "openssl";
};

struct SecurityInitSummary {
  std::string dir;
  std::vector<std::string> nodes;
  std::string not_before, not_after;  ///< UTC, as in the permissions
};

/// Creates the directory of the layout above with openssl: an EC P-256 CA (self-signed), one
/// EC P-256 identity per node signed by it, the governance and one permissions document per
/// node, S/MIME-signed by the CA, each signature and certificate verified. Private keys are
/// mode 0600. Everything is made in a temporary folder beside `dir` and moved into place at
/// the end: on any failure nothing is left behind (and an existing dir is untouched).
/// Throws InputError for an unknown or repeated node, days outside [1, 36500], or an existing
/// non-empty dir without force; Error when openssl is missing or fails.
SecurityInitSummary create_security_dir(const SecurityInitOptions& options);

}  // namespace sdtk::runtime
