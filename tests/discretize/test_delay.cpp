// The input-delay augmentation against an exact simulation of the delayed continuous
// plant: Boost.Odeint (Dormand-Prince, tolerances 1e-12) stopping at every sample and
// every input switch (t = j Ts + delay). Agreement 1e-9 relative to the output's size.
#include <catch2/catch.hpp>

#include <boost/numeric/odeint.hpp>
#include <vector>

#include "discretize_plants.h"
#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/delay.h"

using namespace sdtk;

namespace {

/// y(i Ts), i = 0..steps-1, of the continuous sys from x = 0 with u(t) = u[j] on
/// [j Ts + delay, (j+1) Ts + delay) and 0 before the first arrives.
std::vector<double> simulate_delayed(const StateSpace& sys, double Ts, double delay, const std::vector<double>& u) {
  using State = std::vector<double>;
  namespace ode = boost::numeric::odeint;
  const int n = sys.states();
  auto applied = [&](double t) {
    const double j = std::floor((t - delay) / Ts + 1e-12);
    return j < 0 ? 0.0 : u[static_cast<std::size_t>(j)];
  };
  State x(n, 0.0);
  std::vector<double> y;
  auto stepper = ode::make_controlled<ode::runge_kutta_dopri5<State>>(1e-12, 1e-12);
  double t = 0.0;
  for (std::size_t i = 0; i < u.size(); ++i) {
    const Eigen::Map<const Eigen::VectorXd> xv(x.data(), n);
    y.push_back((sys.C * xv)(0, 0) + sys.D(0, 0) * applied(t));
    // Breakpoints inside (t, t + Ts]: the input switch at j Ts + delay.
    std::vector<double> stops;
    const double first_switch = delay + std::ceil((t - delay) / Ts - 1e-12) * Ts;
    if (first_switch > t + 1e-12 && first_switch < t + Ts - 1e-12) stops.push_back(first_switch);
    stops.push_back(t + Ts);
    for (const double stop : stops) {
      const double u_now = applied(0.5 * (t + stop));
      ode::integrate_adaptive(
          stepper,
          [&](const State& xs, State& dx, double) {
            const Eigen::Map<const Eigen::VectorXd> xe(xs.data(), n);
            Eigen::Map<Eigen::VectorXd>(dx.data(), n) = sys.A * xe + sys.B.col(0) * u_now;
          },
          x, t, stop, 1e-4);
      t = stop;
    }
  }
  return y;
}

}  // namespace

TEST_CASE("ZOH with an input delay matches the exact delayed simulation, fractional and whole") {
  const auto plants = test::discretize_plants();
  const double Ts = 0.01;
  std::vector<double> u(40);
  for (std::size_t k = 0; k < u.size(); ++k) u[k] = std::sin(0.4 * k) + (k % 7 == 0 ? 0.5 : 0.0);
  for (const auto& plant : {plants[0], plants[1], plants[4]}) {
    for (double delay : {0.0, 0.3 * Ts, Ts, 1.7 * Ts, 2.0 * Ts}) {
      INFO(plant.name << " delay = " << delay);
      const auto d = zoh_with_input_delay(plant.sys, Ts, delay);
      const int k = static_cast<int>(std::floor(delay / Ts + 1e-9));
      const bool fractional = std::abs(delay / Ts - std::round(delay / Ts)) > 1e-9;
      CHECK(d.states() == plant.sys.states() + (k + (fractional ? 1 : 0)) * plant.sys.inputs());
      const auto want = simulate_delayed(plant.sys, Ts, delay, u);
      Eigen::VectorXd x = Eigen::VectorXd::Zero(d.states());
      double worst = 0.0, scale = 0.0;
      for (std::size_t i = 0; i < u.size(); ++i) {
        const double y = (d.C * x + d.D * u[i])(0, 0);
        worst = std::max(worst, std::abs(y - want[i]));
        scale = std::max(scale, std::abs(want[i]));
        x = d.A * x + d.B * u[i];
      }
      CHECK(worst < 1e-9 * scale);
    }
  }
}

TEST_CASE("a whole-sample delay of a discrete system equals the exact ZOH delay") {
  const auto plant = test::discretize_plants()[4].sys;
  const auto exact = zoh_with_input_delay(plant, 0.005, 0.01);
  const auto shifted = delay_input_samples(c2d(plant, 0.005, C2dMethod::kZoh), 2);
  CHECK((exact.A - shifted.A).cwiseAbs().maxCoeff() == 0.0);
  CHECK((exact.B - shifted.B).cwiseAbs().maxCoeff() == 0.0);
  CHECK((exact.C - shifted.C).cwiseAbs().maxCoeff() == 0.0);
  CHECK((exact.D - shifted.D).cwiseAbs().maxCoeff() == 0.0);
  CHECK_THROWS_AS(zoh_with_input_delay(plant, 0.005, -0.001), InputError);
  CHECK_THROWS_AS(delay_input_samples(plant, 1), InputError);  // continuous
}
