#pragma once
// Running the two nodes as processes in the runtime tests: a private scratch directory,
// a DDS domain and partition no other test uses, and a loopback-only Cyclone configuration.
#include <unistd.h>

#include <fmt/format.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "sdtk/runtime/csv_log.h"
#include "sdtk/runtime/process.h"
#include "support.h"

namespace sdtk::test {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define SDTK_TEST_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define SDTK_TEST_SANITIZED 1
#endif
#endif

/// How long a test waits for `sdtk run demo`, whose first stage designs the controllers: 120 s,
/// and 900 s in a sanitizer build (-O0 and instrumented, the design alone took 340 s under TSan
/// on the loaded 2-core machine: docs/testing.md). A limit on a hang, not a timing check.
#ifdef SDTK_TEST_SANITIZED
inline constexpr std::chrono::seconds kDemoWait{900};
#else
inline constexpr std::chrono::seconds kDemoWait{120};
#endif

/// Cyclone on 127.0.0.1 only: no multicast on loopback, so unicast discovery with a peer
/// and participant indices.
inline std::string loopback_cyclone_config() {
  return "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/>"
         "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>"
         "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>"
         "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>";
}

class NodeFixture {
 public:
  /// `slot` (1..10) separates the test cases; the process id separates concurrent runs.
  explicit NodeFixture(int slot)
      : domain_(static_cast<int>(getpid() % 20) * 10 + slot),
        partition_("sdtk-test-" + std::to_string(getpid())),
        dir_(std::filesystem::temp_directory_path() /
             ("sdtk-runtime-test-" + std::to_string(getpid()) + "-" + std::to_string(slot))) {
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  ~NodeFixture() { std::filesystem::remove_all(dir_); }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  int domain() const { return domain_; }
  const std::string& partition() const { return partition_; }

  /// `sdtk run <node> ...` with this fixture's domain and partition.
  std::vector<std::string> node_command(const std::string& node, std::vector<std::string> args) const {
    std::vector<std::string> cmd{SDTK_CLI, "run", node, "--domain", std::to_string(domain_), "--partition", partition_};
    cmd.insert(cmd.end(), args.begin(), args.end());
    return cmd;
  }

  /// Starts a node with stdout to <name>.json and stderr to <name>.err in the scratch dir.
  std::unique_ptr<runtime::ChildProcess> start(const std::string& name, const std::vector<std::string>& cmd) const {
    return std::make_unique<runtime::ChildProcess>(
        cmd, path(name + ".json"), path(name + ".err"),
        std::vector<std::string>{"CYCLONEDDS_URI=" + loopback_cyclone_config()});
  }

  nlohmann::json summary(const std::string& name) const {
    return nlohmann::json::parse(runtime::read_text_file(path(name + ".json")));
  }
  std::string errors(const std::string& name) const { return runtime::read_text_file(path(name + ".err")); }

 private:
  int domain_;
  std::string partition_;
  std::filesystem::path dir_;
};

}  // namespace sdtk::test
