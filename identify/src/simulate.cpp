#include "sdtk/identify/simulate.h"

#include <cmath>
#include <fmt/format.h>
#include <numbers>
#include <random>

#include "sdtk/identify/motor_model.h"
#include "sdtk/model/error.h"
#include "sdtk/model/io.h"

namespace sdtk::identify {

const char* to_string(Excitation e) { return enum_name(kExcitationNames, e); }

Excitation excitation_from_string(const std::string& s) { return parse_enum(kExcitationNames, s, "excitation"); }

MotorLog simulate_log(const SimulationSpec& s) {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw InputError("simulate-log: " + what);
  };
  require(s.delta > 0 && std::isfinite(s.delta), fmt::format("delta = {} rad/s must be positive", s.delta));
  require(s.rate_hz > 0 && s.duration_s > 0, "rate and duration must be positive");
  require(s.noise_std >= 0 && s.delay_s >= 0, "noise and delay must be >= 0");
  require(s.jitter >= 0 && s.jitter < 0.5, fmt::format("jitter {} must be in [0, 0.5)", s.jitter));
  require(s.period_s > 0, "period must be positive");
  require(s.duration_s * s.rate_hz < static_cast<double>(input_limits().max_log_rows),
          fmt::format("{} s at {} Hz is more than {} samples (limit SDTK_MAX_LOG_ROWS)", s.duration_s, s.rate_hz,
                      input_limits().max_log_rows));
  const int n = static_cast<int>(std::floor(s.duration_s * s.rate_hz)) + 1;
  require(n >= 10, fmt::format("{} samples: at least 10 needed", n));

  std::mt19937_64 rng(s.seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double dt = 1.0 / s.rate_hz;
  MotorLog log;
  log.name = fmt::format("simulated {} (seed {})", to_string(s.excitation), s.seed);
  log.spec.time = "t";
  log.spec.input = "u";
  log.spec.output = "y";
  log.spec.input_unit = "PWM";
  log.spec.output_unit = "N";
  log.t.resize(n);
  log.u.resize(n);
  for (int k = 0; k < n; ++k) log.t[k] = k * dt + (k > 0 && k < n - 1 ? s.jitter * dt * uniform(rng) : 0.0);

  // PRBS: a random sign held for a whole number of clock periods (geometric dwell).
  const int clock = std::max(1, static_cast<int>(std::lround(s.period_s * s.rate_hz)));
  double sign = 1.0;
  for (int k = 0; k < n; ++k) {
    const double tk = log.t[k];
    switch (s.excitation) {
      case Excitation::kSteps:
        log.u[k] = s.level + (static_cast<long>(std::floor(tk / s.period_s)) % 2 == 0 ? -1.0 : 1.0) * s.amplitude;
        break;
      case Excitation::kPrbs:
        if (k % clock == 0 && uniform(rng) < 0.0) sign = -sign;
        log.u[k] = s.level + sign * s.amplitude;
        break;
      case Excitation::kChirp: {
        const double rate = (s.chirp_f1_hz - s.chirp_f0_hz) / s.duration_s;
        const double phase = 2.0 * std::numbers::pi * (s.chirp_f0_hz * tk + 0.5 * rate * tk * tk);
        log.u[k] = s.level + s.amplitude * std::sin(phase);
        break;
      }
    }
  }
  LogParameters p;
  p.offset = s.offset;
  p.x0 = log.u[0];
  p.delay_s = s.delay_s;
  log.y = simulate_output(log, s.delta, s.Kf, p);
  for (int k = 0; k < n; ++k) log.y[k] += s.noise_std * gauss(rng);
  log.first_line = 2;
  log.last_line = n + 1;
  return log;
}

}  // namespace sdtk::identify
