#include "sdtk/model/simulate.h"

#include <boost/numeric/odeint.hpp>
#include <boost/numeric/odeint/external/eigen/eigen.hpp>
#include <fmt/format.h>

#include "sdtk/model/error.h"

namespace sdtk::qball {

State advance(const Parameters& p, const State& x0, const Input& u, double duration_s, const State& disturbance,
              const IntegrationTolerance& tol, const StepObserver& observer) {
  namespace odeint = boost::numeric::odeint;
  if (!(duration_s > 0.0) || !std::isfinite(duration_s))
    throw InputError(fmt::format("advance: duration {} s must be finite and positive", duration_s));
  if (!x0.allFinite() || !u.allFinite() || !disturbance.allFinite())
    throw InputError("advance: state, command or disturbance is not finite");
  using Stepper = odeint::runge_kutta_dopri5<State, double, State, double, odeint::vector_space_algebra>;
  auto rhs = [&](const State& x, State& dxdt, double) { dxdt = nonlinear_rhs(p, x, u) + disturbance; };
  State x = x0;
  auto stepper = odeint::make_dense_output(tol.absolute, tol.relative, Stepper());
  if (observer) {
    odeint::integrate_adaptive(stepper, rhs, x, 0.0, duration_s, duration_s / 4,
                               [&](const State& s, double t) { observer(t, s); });
  } else {
    odeint::integrate_adaptive(stepper, rhs, x, 0.0, duration_s, duration_s / 4);
  }
  return x;
}

}  // namespace sdtk::qball
