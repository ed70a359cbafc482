#include "sdtk/identify/motor_model.h"

#include <cmath>
#include <fmt/format.h>

#include "lag_propagation.h"
#include "sdtk/model/error.h"

namespace sdtk::identify {

Eigen::VectorXd simulate_lag(const Eigen::Ref<const Eigen::VectorXd>& t, const Eigen::Ref<const Eigen::VectorXd>& u,
                             double delta, double x0, double delay_s) {
  if (!(delta > 0.0) || !std::isfinite(delta))
    throw InputError(fmt::format("motor model: bandwidth delta = {} rad/s must be positive", delta));
  if (!(delay_s >= 0.0)) throw InputError(fmt::format("motor model: delay {} s must be >= 0", delay_s));
  if (u.size() != t.size()) throw InputError("motor model: command and time stamps differ in length");
  const int n = static_cast<int>(t.size());
  Eigen::VectorXd x(n);
  if (n == 0) return x;
  detail::propagate_lag(
      t.data(), n, delta, x0, u[0], n - 1, [&](int i) { return t[i + 1] + delay_s; }, [&](int i) { return u[i + 1]; },
      [&](int k, double v) { x[k] = v; });
  return x;
}

Eigen::VectorXd simulate_output(const MotorLog& log, double delta, double Kf, const LogParameters& p) {
  if (log.spec.has_input()) return (Kf * simulate_lag(log.t, log.u, delta, p.x0, p.delay_s)).array() + p.offset;
  if (!(delta > 0.0)) throw InputError(fmt::format("motor model: bandwidth delta = {} rad/s must be positive", delta));
  const int n = static_cast<int>(log.size());
  const auto& steps = p.step_times_s;
  Eigen::VectorXd y(n);
  detail::propagate_lag(
      log.t.data(), n, delta, 0.0, 0.0, static_cast<int>(steps.size()), [&](int i) { return steps[i]; },
      [&](int i) { return i % 2 == 0 ? 1.0 : 0.0; }, [&](int k, double v) { y[k] = p.amplitude * v + p.offset; });
  return y;
}

}  // namespace sdtk::identify
