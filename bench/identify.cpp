// Fit time of `sdtk identify` against log length: simulated QBall-X4 rotor logs at 500 Hz
// (PRBS, noise, delay and offset), fitted from the equation-error start with the delay
// estimated, covariance included. Prints a table of medians over
// repeated fits; the 30001-sample row is the 60 s log at 500 Hz, against its 1 s budget.
// Usage: bench_identify [max_samples]  (default 1000000)
#include <algorithm>
#include <chrono>
#include <vector>
#include <cstdlib>
#include <fmt/format.h>

#include "sdtk/identify/fit.h"
#include "sdtk/identify/simulate.h"

int main(int argc, char** argv) {
  using namespace sdtk::identify;
  const long max_samples = argc > 1 ? std::atol(argv[1]) : 1000000;
  fmt::print("{:>9} {:>9} {:>6} {:>12} {:>12} {:>6} {:>11} {:>12} {:>10}\n", "samples", "log [s]", "runs",
             "median [s]", "max [s]", "iter", "delta", "std(delta)", "us/sample");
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
               s.duration_s, runs, median, seconds.back(), r.iterations, r.delta.value, r.delta.std,
               1e6 * median / log.size());
  }
  if (budget_case_s >= 0)
    fmt::print("60 s log at 500 Hz: median {:.3f} s against the 1 s budget ({})\n", budget_case_s,
               budget_case_s < 1.0 ? "within" : "OVER");
  return 0;
}
