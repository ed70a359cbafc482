#include "sdtk/runtime/process.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <pthread.h>
#include <sched.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <climits>
#include <filesystem>
#include <csignal>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

#include "sdtk/model/error.h"

extern char** environ;

namespace sdtk::runtime {
namespace {

// The calling thread on `cpu` (>= 0) while it lives, its own affinity again after: a child
// spawned meanwhile inherits the one CPU (posix_spawn has no affinity attribute).
class ThreadOnCpu {
 public:
  explicit ThreadOnCpu(int cpu) : active_(cpu >= 0) {
    if (!active_) return;
    if (const int rc = pthread_getaffinity_np(pthread_self(), sizeof(saved_), &saved_); rc != 0)
      throw Error(fmt::format("cannot read this thread's CPU affinity: {}", std::strerror(rc)));
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(cpu, &one);
    if (const int rc = pthread_setaffinity_np(pthread_self(), sizeof(one), &one); rc != 0)
      throw Error(fmt::format("cannot place a process on CPU {}: {}", cpu, std::strerror(rc)));
  }
  ~ThreadOnCpu() {
    if (active_) pthread_setaffinity_np(pthread_self(), sizeof(saved_), &saved_);
  }
  ThreadOnCpu(const ThreadOnCpu&) = delete;
  ThreadOnCpu& operator=(const ThreadOnCpu&) = delete;

 private:
  bool active_;
  cpu_set_t saved_{};
};

}  // namespace

ChildProcess::ChildProcess(const std::vector<std::string>& argv, const std::string& out_path,
                           const std::string& err_path, const std::vector<std::string>& env, int cpu) {
  if (argv.empty()) throw Error("ChildProcess: no program given");
  const ThreadOnCpu placed(cpu);  // first: its refusal leaves nothing to release
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  const std::string out = out_path.empty() ? "/dev/null" : out_path;
  const std::string err = err_path.empty() ? "/dev/null" : err_path;
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);

  std::vector<std::string> environment;
  for (char** e = environ; *e; ++e) {
    const std::string entry(*e);
    const auto name = entry.substr(0, entry.find('='));
    bool replaced = false;
    for (const auto& add : env) replaced |= add.substr(0, add.find('=')) == name;
    if (!replaced) environment.push_back(entry);
  }
  environment.insert(environment.end(), env.begin(), env.end());
  std::vector<char*> args, envp;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  for (const auto& e : environment) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);

  const int rc = posix_spawnp(&pid_, args[0], &actions, nullptr, args.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    pid_ = -1;
    throw Error(fmt::format("cannot start {}: {}", argv[0], std::strerror(rc)));
  }
}

ChildProcess::~ChildProcess() {
  if (running()) {
    ::kill(pid_, SIGKILL);
    waitpid(pid_, &status_, 0);
  }
}

bool ChildProcess::running() {
  if (pid_ <= 0 || status_ != -1) return false;
  const pid_t r = waitpid(pid_, &status_, WNOHANG);
  if (r == 0) {
    status_ = -1;
    return true;
  }
  return false;
}

void ChildProcess::signal(int sig) {
  if (running()) ::kill(pid_, sig);
}

int ChildProcess::wait(std::chrono::milliseconds timeout) {
  const auto give_up = std::chrono::steady_clock::now() + timeout;
  bool timed_out = false;
  while (running()) {
    if (std::chrono::steady_clock::now() > give_up) {
      timed_out = true;
      ::kill(pid_, SIGTERM);
      std::this_thread::sleep_for(std::chrono::seconds(1));
      if (running()) ::kill(pid_, SIGKILL);
      waitpid(pid_, &status_, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (timed_out) return -1;
  if (WIFEXITED(status_)) return WEXITSTATUS(status_);
  if (WIFSIGNALED(status_)) return 128 + WTERMSIG(status_);
  return -1;
}

std::string read_text_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string self_executable() {
  char buf[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n <= 0) throw Error("cannot read /proc/self/exe");
  return std::string(buf, static_cast<std::size_t>(n));
}

std::string file_in(const std::string& dir, const std::string& name) {
  return (std::filesystem::path(dir) / name).string();
}

std::vector<std::string> node_command(const std::string& sdtk, const std::string& node,
                                      const std::vector<std::string>& args, int domain, const std::string& log,
                                      const std::optional<NodeScheduling>& scheduling) {
  std::vector<std::string> cmd{sdtk, "run", node};
  cmd.insert(cmd.end(), args.begin(), args.end());
  cmd.insert(cmd.end(), {"--domain", std::to_string(domain)});
  if (scheduling)
    cmd.insert(cmd.end(),
               {"--priority", std::to_string(scheduling->fifo_priority), "--cpu", std::to_string(scheduling->cpu)});
  cmd.insert(cmd.end(), {"--json", "--log", log});
  return cmd;
}

}  // namespace sdtk::runtime
