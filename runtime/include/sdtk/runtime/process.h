#pragma once
// Child processes for the demo, the benchmark and the tests: the nodes (and ddsperf,
// cyclictest) run as separate programs, started with posix_spawnp, with stdout and stderr
// redirected to files and a timeout, so that a hung child cannot hang its parent.
#include <chrono>
#include <optional>
#include <string>
#include <sys/types.h>
#include <vector>

namespace sdtk::runtime {

class ChildProcess {
 public:
  /// Starts argv[0] (searched in PATH) with argv; the environment is the parent's plus
  /// `env` entries ("NAME=value", replacing the parent's). stdout and stderr go to the
  /// given files (empty: /dev/null). With `cpu` >= 0 the child starts with that one CPU as its
  /// affinity, which every thread it creates inherits (a node's and Cyclone's threads alike).
  /// Throws Error when it cannot be started or placed.
  ChildProcess(const std::vector<std::string>& argv, const std::string& stdout_path,
               const std::string& stderr_path = "", const std::vector<std::string>& env = {}, int cpu = -1);
  /// Kills (SIGKILL) and reaps a child that is still running.
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  bool running();
  /// Sends `signal` if the child is still running.
  void signal(int signal);
  /// Waits up to `timeout`; then SIGTERM, one more second, SIGKILL. Returns the exit code,
  /// or 128 + the signal number for a child killed by a signal (-1 if it timed out).
  int wait(std::chrono::milliseconds timeout);

 private:
  pid_t pid_ = -1;
  int status_ = -1;
};

/// The whole content of a text file (empty when it cannot be read).
std::string read_text_file(const std::string& path);
/// The path of the running executable (/proc/self/exe), to start nodes of the same build.
std::string self_executable();
/// The path `dir`/`name`.
std::string file_in(const std::string& dir, const std::string& name);

/// A real-time node's scheduling on the command line (`--priority`, `--cpu`; realtime.h).
struct NodeScheduling {
  int fifo_priority = 0;  ///< SCHED_FIFO priority 1..99; 0 keeps the default policy
  int cpu = -2;           ///< pinned CPU; -1: the last online CPU; -2: no pinning
};
/// The command line of a node that a benchmark or soak starts: `sdtk run <node> <args...>
/// --domain D [--priority P --cpu C] --json --log LOG` (the JSON summary on stdout, the
/// steps in LOG; priority and cpu only with `scheduling`).
std::vector<std::string> node_command(const std::string& sdtk, const std::string& node,
                                      const std::vector<std::string>& args, int domain, const std::string& log,
                                      const std::optional<NodeScheduling>& scheduling = std::nullopt);

}  // namespace sdtk::runtime
