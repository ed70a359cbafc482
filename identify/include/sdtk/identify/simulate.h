#pragma once
// Synthetic motor logs from the QBall-X4 rotor model [Thesis, (3.18)], for tests, benchmarks and
// demonstrations of `sdtk identify`: a known excitation through the exact lag, plus white
// Gaussian measurement noise.
#include <cstdint>
#include <string>

#include "sdtk/identify/log.h"

namespace sdtk::identify {

enum class Excitation { kSteps, kPrbs, kChirp };
inline constexpr EnumNames<Excitation, 3> kExcitationNames{
    {{Excitation::kSteps, "steps"}, {Excitation::kPrbs, "prbs"}, {Excitation::kChirp, "chirp"}}};
/// "steps", "prbs", "chirp"; the inverse throws InputError.
const char* to_string(Excitation e);
Excitation excitation_from_string(const std::string& s);

struct SimulationSpec {
  double delta = 15.0;     ///< rad/s ([Thesis, Table 3.1])
  double Kf = 120.0;       ///< output units per command unit (N per PWM unit)
  double delay_s = 0.0;    ///< input delay, s
  double offset = 0.0;     ///< added to the output
  double noise_std = 0.0;  ///< output noise standard deviation
  double rate_hz = 100.0;  ///< sample rate
  double duration_s = 5.0;
  double jitter = 0.0;  ///< time stamp jitter as a fraction of the period (0 <= j < 0.5)
  Excitation excitation = Excitation::kPrbs;
  double level = 0.05;                          ///< mean command (PWM units)
  double amplitude = 0.02;                      ///< command swing about the level
  double period_s = 0.5;                        ///< steps: dwell per level; PRBS: minimum dwell (clock) period
  double chirp_f0_hz = 0.1, chirp_f1_hz = 5.0;  ///< chirp sweep (linear in frequency)
  std::uint64_t seed = 1;
};

/// A stand log (command and output). The lag starts at rest at the first command, so
/// x0 = u[0]. Throws InputError unless delta, rate, duration are positive, noise, delay >= 0
/// and jitter in [0, 0.5).
MotorLog simulate_log(const SimulationSpec& spec);

}  // namespace sdtk::identify
