#pragma once
// Time integration of the nonlinear QBall-X4 model (qball_x4.h) under a held command, as a
// sampled-data loop sees it: the command is constant over [t, t + duration) (zero-order
// hold) and the integrator stops exactly at the end of the interval.
#include <functional>

#include "sdtk/model/qball_x4.h"

namespace sdtk::qball {

struct IntegrationTolerance {
  double absolute = 1e-12;
  double relative = 1e-10;
};

/// Called at every accepted integrator step with the time from the interval start (s) and
/// the state there; lets a caller see the motion between samples.
using StepObserver = std::function<void(double t_s, const State& x)>;

/// Integrates dx/dt = nonlinear_rhs(p, x, u) + disturbance over duration_s (> 0) with the
/// adaptive Dormand-Prince 5(4) method [DormandPrince1980] of Boost.Odeint, u and the additive disturbance
/// (state-derivative units, e.g. m/s^2 on the velocity rows) held constant. Returns the state
/// at the end. Throws InputError for duration_s <= 0 or non-finite inputs.
State advance(const Parameters& p, const State& x, const Input& u, double duration_s,
              const State& disturbance = State::Zero(), const IntegrationTolerance& tol = {},
              const StepObserver& observer = {});

}  // namespace sdtk::qball
