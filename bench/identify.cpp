// Fit time of `sdtk identify` against log length: simulated QBall-X4 rotor logs at 500 Hz
// (PRBS, noise, delay and offset), fitted from the equation-error start with the delay
// estimated, covariance included. Prints a table of medians over
// repeated fits; the 30001-sample row is the 60 s log at 500 Hz, against its 1 s budget.
//
// Then the CSV reader (read_log, streamed): a one-hour flight at 500 Hz (1.8 M rows) read in a
// child process each time, so that its peak RSS is the reader's own; against the baseline of
// reading the same bytes and counting lines in the same run. With read_rows >= 10000000 also
// the 10 M-row log, which the row limit (SDTK_MAX_LOG_ROWS) refuses.
// Usage: bench_identify [max_samples] [read_rows]  (defaults 1000000, 1800001)
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>
#include <cstdlib>
#include <fmt/format.h>

#include "sdtk/identify/fit.h"
#include "sdtk/identify/log.h"
#include "sdtk/identify/simulate.h"
#include "sdtk/model/error.h"

namespace {

using namespace sdtk::identify;

// A t,u,y log of `rows` rows at 500 Hz written with 17 significant digits, as simulate-log does.
void write_csv(const std::string& path, long rows) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  std::fputs("t,u,y\n", f);
  for (long k = 0; k < rows; ++k)
    fmt::print(f, "{:.17g},{:.17g},{:.17g}\n", k / 500.0, 0.05 + 0.02 * ((k / 25) % 2 ? 1 : -1),
               5.0 + 1e-3 * static_cast<double>(k % 977));
  std::fclose(f);
}

struct ChildRun {
  double seconds = 0;
  double peak_mb = 0;
  bool ok = false;
  std::string message;
};

// Runs `work` in a child; the peak RSS is the child's (wait4), the time the child's wall time.
template <typename F>
ChildRun in_child(F&& work) {
  int fds[2];
  if (pipe(fds) != 0) return {};
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    std::string msg = work();
    (void)!write(fds[1], msg.data(), msg.size());
    _exit(msg.rfind("ok", 0) == 0 ? 0 : 1);
  }
  close(fds[1]);
  char buf[512];
  std::string msg;
  for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;) msg.append(buf, n);
  close(fds[0]);
  int status = 0;
  rusage usage{};
  wait4(pid, &status, 0, &usage);
  ChildRun r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.peak_mb = usage.ru_maxrss / 1024.0;  // kB on Linux
  r.ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  r.message = msg;
  return r;
}

void bench_read(long rows) {
  const std::string path =
      (std::filesystem::temp_directory_path() / fmt::format("sdtk-bench-log-{}-{}.csv", rows, getpid())).string();
  write_csv(path, rows);
  const double mb = std::filesystem::file_size(path) / 1e6;
  LogSpec spec;
  spec.time = "t";
  spec.input = "u";
  spec.output = "y";
  std::vector<ChildRun> reads, raws;
  for (int i = 0; i < 3; ++i) {
    raws.push_back(in_child([&] {
      std::ifstream in(path, std::ios::binary);
      std::vector<char> block(1 << 16);
      long lines = 0;
      while (in.read(block.data(), block.size()) || in.gcount() > 0)
        lines += std::count(block.data(), block.data() + in.gcount(), '\n');
      return fmt::format("ok {} lines", lines);
    }));
    reads.push_back(in_child([&]() -> std::string {
      try {
        return fmt::format("ok {} samples", read_log(path, spec).size());
      } catch (const sdtk::InputError& e) {
        return std::string("refused: ") + e.what();
      }
    }));
  }
  std::filesystem::remove(path);
  auto median = [](std::vector<ChildRun> v, double ChildRun::*field) {
    std::sort(v.begin(), v.end(), [&](const auto& a, const auto& b) { return a.*field < b.*field; });
    return v[v.size() / 2].*field;
  };
  const double t = median(reads, &ChildRun::seconds), raw = median(raws, &ChildRun::seconds);
  fmt::print("{:>9} {:>8.1f} {:>12.3f} {:>12.0f} {:>14.3f} {:>10.1f}  {}\n", rows, mb, t,
             median(reads, &ChildRun::peak_mb), raw, t / raw, reads.front().message.substr(0, 90));
}

}  // namespace

int main(int argc, char** argv) {
  const long max_samples = argc > 1 ? std::atol(argv[1]) : 1000000;
  const long read_rows = argc > 2 ? std::atol(argv[2]) : 1800001;
  fmt::print("{:>9} {:>9} {:>6} {:>12} {:>12} {:>6} {:>11} {:>12} {:>10}\n", "samples", "log [s]", "runs", "median [s]",
             "max [s]", "iter", "delta", "std(delta)", "us/sample");
  double budget_case_s = -1;
  for (long n : {1000L, 10000L, 30001L, 100000L, 1000000L}) {
    if (n > max_samples) break;
    SimulationSpec s;
    s.rate_hz = 500.0;
    s.duration_s = (n - 1) / s.rate_hz;
    s.excitation = Excitation::kPrbs;
    s.period_s = 0.05;
    s.noise_std = 0.2;
    s.delay_s = 0.005;
    s.offset = 0.3;
    s.seed = 42;
    const MotorLog log = simulate_log(s);
    const int runs = n <= 100000 ? 5 : 1;
    std::vector<double> seconds;
    FitResult r;
    for (int i = 0; i < runs; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      r = fit_motor({log});
      seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(seconds.begin(), seconds.end());
    const double median = seconds[seconds.size() / 2];
    if (n == 30001) budget_case_s = median;
    fmt::print("{:>9} {:>9.1f} {:>6} {:>12.4f} {:>12.4f} {:>6} {:>11.5f} {:>12.3g} {:>10.2f}\n", log.size(),
               s.duration_s, runs, median, seconds.back(), r.summary.iterations, r.delta.value, r.delta.std,
               1e6 * median / log.size());
  }
  if (budget_case_s >= 0)
    fmt::print("60 s log at 500 Hz: median {:.3f} s against the 1 s budget ({})\n", budget_case_s,
               budget_case_s < 1.0 ? "within" : "OVER");

  fmt::print("\nread_log (streamed CSV, a child process per run, median of 3):\n");
  fmt::print("{:>9} {:>8} {:>12} {:>12} {:>14} {:>10}  {}\n", "rows", "MB", "read [s]", "peak [MB]", "raw read [s]",
             "ratio", "outcome");
  for (long rows : {30001L, 1800001L, 10000000L})
    if (rows <= read_rows) bench_read(rows);
  return 0;
}
