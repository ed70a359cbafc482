// Fit time of `sdtk identify` against log length: simulated QBall-X4 rotor logs at 500 Hz
// (PRBS, noise, delay and offset), fitted from the equation-error start with the delay
// estimated, covariance included. Prints a table; the 30k row is the 60 s log at 500 Hz.
// Usage: bench_identify [max_samples]  (default 1000000)
#include <chrono>
#include <cstdlib>
#include <fmt/format.h>

#include "sdtk/identify/fit.h"
#include "sdtk/identify/simulate.h"

int main(int argc, char** argv) {
  using namespace sdtk::identify;
  const long max_samples = argc > 1 ? std::atol(argv[1]) : 1000000;
  fmt::print("{:>9} {:>9} {:>10} {:>6} {:>11} {:>12} {:>10}\n", "samples", "log [s]", "fit [s]", "iter",
             "delta", "std(delta)", "us/sample");
  for (long n : {1000L, 10000L, 30000L, 100000L, 1000000L}) {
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
    const auto t0 = std::chrono::steady_clock::now();
    const FitResult r = fit_motor({log});
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    fmt::print("{:>9} {:>9.1f} {:>10.4f} {:>6} {:>11.5f} {:>12.3g} {:>10.2f}\n", log.size(), s.duration_s, seconds,
               r.iterations, r.delta.value, r.delta.std, 1e6 * seconds / log.size());
  }
  return 0;
}
