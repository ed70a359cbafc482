#pragma once
// The rotor model [Thesis, (3.18)], f(s) = Kf delta / (s + delta) u, on the sample
// instants of a log: the lag state x (command units) is integrated exactly between time
// stamps with the command held constant (zero-order hold), so non-uniform stamps and a
// continuous input delay are exact too. The output is y = Kf x + offset.
//
// Command logs (stand, flight): x(t0) = x0, the command u[k] acts on [t_k + delay,
// t_{k+1} + delay) and u[0] before that. Step logs: the command is 0 until the first step
// time, then alternates 1, 0, 1, ... at each further step time (a pulse test is two steps),
// x starts at rest (0), and y = amplitude x + offset with amplitude the output change of
// the first step (Kf * step_command when the command change is known).
#include <Eigen/Dense>
#include <vector>

#include "sdtk/identify/log.h"

namespace sdtk::identify {

/// The per-log parameters of the model (those not shared between logs).
struct LogParameters {
  double offset = 0.0;               ///< output units
  double x0 = 0.0;                   ///< command logs: initial lag state, command units
  double delay_s = 0.0;              ///< command logs: input delay, s (>= 0)
  double amplitude = 1.0;            ///< step logs: output change of the first step, output units
  std::vector<double> step_times_s;  ///< step logs: increasing step times, s
};

/// The model output at the log's time stamps for bandwidth delta (rad/s) and gain Kf
/// (output units per command unit; unused by a step log, which uses `amplitude`).
/// Precondition: delta > 0, the log's time stamps increasing; throws InputError otherwise.
Eigen::VectorXd simulate_output(const MotorLog& log, double delta, double Kf, const LogParameters& p);

/// Step response of the lag state to `u` over `t` for a command log (the building block
/// of simulate_output, exposed for simulate-log): x(t_k), x(t_0) = x0.
Eigen::VectorXd simulate_lag(const Eigen::Ref<const Eigen::VectorXd>& t, const Eigen::Ref<const Eigen::VectorXd>& u,
                             double delta, double x0, double delay_s);

}  // namespace sdtk::identify
