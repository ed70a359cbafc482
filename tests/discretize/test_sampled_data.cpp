// Sampled-data loop algebra (sampled_data.h) on the QBall-X4 designs, each number checked a
// second, independent way: the cost by a fine-step simulation of the linear hybrid loop
// with Simpson quadrature, Ts_max by a fine grid scan, the H2 norm against the discrete
// H2 synthesis' own Gramian, the continuous cost against the Octave reference P.
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/compare.h"
#include "sdtk/discretize/lqrd.h"
#include "sdtk/discretize/matrix_functions.h"
#include "sdtk/discretize/sampled_data.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/lab/qball_designs.h"
#include "support.h"

namespace {

using namespace sdtk;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using sdtk::lab::qball_h2_design;
using sdtk::lab::qball_lqr_design;

// int_0^T x'Qx + 2x'Nu + u'Ru dt of the linear hybrid loop: the plant is propagated exactly on
// a grid of Ts / substeps (exp of [[A B],[0 0]] h, a different route from Van Loan), the
// controller updated at the samples, the integrand integrated by Simpson's rule.
double simulated_cost(const CompareDesign& d, const StateSpace& k, bool delay, long periods, int substeps) {
  const int n = d.plant.states(), m = d.plant.controls();
  const double Ts = k.Ts, h = Ts / substeps;
  MatrixXd F = MatrixXd::Zero(n + m, n + m);
  F.topLeftCorner(n, n) = d.plant.A;
  F.topRightCorner(n, m) = d.plant.B2;
  const MatrixXd step = matrix_exponential(F * h);
  MatrixXd W = MatrixXd::Zero(n + m, n + m);
  W.topLeftCorner(n, n) = d.cost.Q;
  W.topRightCorner(n, m) = d.cost.N;
  W.bottomLeftCorner(m, n) = d.cost.N.transpose();
  W.bottomRightCorner(m, m) = d.cost.R;
  VectorXd s(n + m), xk = VectorXd::Zero(k.states()), u_prev = VectorXd::Zero(m);
  s.head(n) = d.x0;
  double J = 0.0;
  for (long p = 0; p < periods; ++p) {
    const VectorXd y = d.plant.C2 * s.head(n);
    const VectorXd u = k.C * xk + k.D * y;
    xk = k.A * xk + k.B * y;
    s.tail(m) = delay ? u_prev : u;
    u_prev = u;
    double sum = s.dot(W * s);  // Simpson weights 1, 4, 2, ..., 4, 1 over the period
    for (int i = 1; i <= substeps; ++i) {
      s = step * s;
      sum += (i == substeps ? 1.0 : (i % 2 ? 4.0 : 2.0)) * s.dot(W * s);
    }
    J += sum * h / 3.0;
  }
  return J;
}

const qball::Parameters kTable31;

}  // namespace

TEST_CASE("continuous LQR cost from x0 is x0' P x0 of the reference", "[sampled_data]") {
  const auto ref = test::qball_reference();
  const MatrixXd P = test::matrix_from_json(ref["lqr_rho_1"]["P"]);
  const CompareDesign d = qball_lqr_design(kTable31);
  const double J = continuous_loop_cost(d.plant, d.controller, d.cost, d.x0);
  // The reference P holds to 1e-9 relative.
  CHECK(J == Approx(d.x0.dot(P * d.x0)).epsilon(1e-9));
}

TEST_CASE("exact sampled-data cost equals a fine-step simulation of the linear hybrid loop", "[sampled_data][heavy]") {
  // Simpson on Ts/200 steps: quadrature error far below 1e-8 relative; the horizon runs until
  // the slowest mode has decayed by e^-25 (rho^k), so 1e-7 relative is the stated tolerance.
  int checked = 0;
  for (const CompareDesign& d : {qball_lqr_design(kTable31), qball_h2_design(kTable31)}) {
    for (double Ts : {0.001, 0.002, 0.005}) {
      for (bool delay : {false, true}) {
        for (C2dMethod method : {C2dMethod::kZoh, C2dMethod::kTustin}) {
          const StateSpace k = discretize_controller(d.controller, Ts, method);
          const SampledLoop loop = sample_loop(d.plant, k, delay);
          const double rho = spectral_radius(loop);
          if (rho >= 1.0) continue;  // beyond this emulation's Ts_max
          ++checked;
          const auto periods = static_cast<long>(std::ceil(-25.0 / std::log(rho)));
          INFO(d.name << " Ts = " << Ts << " delay " << delay << " " << to_string(method) << ", " << periods
                      << " periods");
          const double exact = sampled_data_cost(loop, d.cost, d.x0);
          CHECK(simulated_cost(d, k, delay, periods, 200) == Approx(exact).epsilon(1e-7));
        }
      }
    }
  }
  CHECK(checked >= 12);
}

TEST_CASE("an unstable sampled loop has infinite cost", "[sampled_data]") {
  const CompareDesign d = qball_lqr_design(kTable31);
  const StateSpace k = discretize_controller(d.controller, 0.2, C2dMethod::kZoh);
  const SampledLoop loop = sample_loop(d.plant, k);
  REQUIRE(spectral_radius(loop) > 1.0);
  CHECK(std::isinf(sampled_data_cost(loop, d.cost, d.x0)));
}

TEST_CASE("as Ts -> 0 the emulated cost ratio -> 1 and the poles -> exp(s Ts)", "[sampled_data]") {
  for (const CompareDesign& d : {qball_lqr_design(kTable31), qball_h2_design(kTable31)}) {
    const double J = continuous_loop_cost(d.plant, d.controller, d.cost, d.x0);
    const Eigen::VectorXcd s = closed_loop(d.plant, d.controller).A.eigenvalues();
    double previous_ratio_error = std::numeric_limits<double>::infinity(), previous_pole_error = previous_ratio_error;
    for (double Ts : {2e-3, 1e-3, 1e-4}) {
      const SampledLoop loop = sample_loop(d.plant, discretize_controller(d.controller, Ts, C2dMethod::kTustin));
      const double ratio_error = std::abs(sampled_data_cost(loop, d.cost, d.x0) / J - 1.0);
      // Each exp(s Ts) has a sampled pole nearby, relative to |s| Ts (the pole's motion).
      const Eigen::VectorXcd z = loop_poles(loop);
      double pole_error = 0.0;
      for (const auto& si : s) {
        const std::complex<double> target = std::exp(si * Ts);
        pole_error = std::max(pole_error, (z.array() - target).abs().minCoeff() / (std::abs(si) * Ts));
      }
      INFO(d.name << " Ts = " << Ts << ": cost ratio error " << ratio_error << ", pole error " << pole_error);
      CHECK(ratio_error < previous_ratio_error);
      CHECK(pole_error < previous_pole_error);
      previous_ratio_error = ratio_error;
      previous_pole_error = pole_error;
    }
    // At 10 kHz: cost within 0.1 %, poles within 2 % of their own motion |s| Ts (the
    // error falls linearly with Ts).
    CHECK(previous_ratio_error < 1e-3);
    CHECK(previous_pole_error < 0.02);
  }
}

TEST_CASE("Ts_max by scan and bisection matches a fine grid scan of the spectral radius", "[sampled_data]") {
  for (const CompareDesign& d : {qball_lqr_design(kTable31), qball_h2_design(kTable31)}) {
    for (C2dMethod method : {C2dMethod::kZoh, C2dMethod::kTustin}) {
      for (bool delay : {false, true}) {
        const auto loop_at = [&](double Ts) {
          return sample_loop(d.plant, discretize_controller(d.controller, Ts, method), delay);
        };
        const auto Ts_max = largest_stable_period(loop_at);
        REQUIRE(Ts_max.has_value());
        // Grid in steps of 1e-5 s from 1e-4 s: the first unstable grid point lies just above.
        double Ts = 1e-4;
        while (spectral_radius(loop_at(Ts)) < 1.0) Ts += 1e-5;
        INFO(d.name << " " << to_string(method) << " delay " << delay << ": bisection " << *Ts_max << " s, grid " << Ts
                    << " s");
        CHECK(*Ts_max < Ts);
        CHECK(*Ts_max >= Ts - 1e-5);
        // The bisection itself is converged to 1e-6 relative: just above it, unstable.
        CHECK(spectral_radius(loop_at(*Ts_max)) < 1.0);
        CHECK(spectral_radius(loop_at(*Ts_max * (1 + 2e-6))) >= 1.0);
      }
    }
  }
}

TEST_CASE("largest_stable_period on x' = -x + u, u = g x: analytic limit, unbounded, unstable", "[sampled_data]") {
  GeneralizedPlant p;
  p.A = -MatrixXd::Identity(1, 1);
  p.B1 = MatrixXd::Zero(1, 0);
  p.B2 = MatrixXd::Ones(1, 1);
  p.C1 = MatrixXd::Zero(0, 1);
  p.D11 = MatrixXd::Zero(0, 0);
  p.D12 = MatrixXd::Zero(0, 1);
  p.C2 = MatrixXd::Ones(1, 1);
  p.D21 = MatrixXd::Zero(1, 0);
  p.D22 = MatrixXd::Zero(1, 1);
  const auto gain = [&](double g) {
    return [&, g](double Ts) {
      return sample_loop(
          p, {MatrixXd::Zero(0, 0), MatrixXd::Zero(0, 1), MatrixXd::Zero(1, 0), MatrixXd::Constant(1, 1, g), Ts});
    };
  };
  // Pole e^-T - 10 (1 - e^-T) reaches -1 at T = ln(11/9).
  const auto limit = largest_stable_period(gain(-10.0));
  REQUIRE(limit.has_value());
  CHECK(*limit == Approx(std::log(11.0 / 9.0)).epsilon(2e-6));
  CHECK_FALSE(largest_stable_period(gain(0.0)).has_value());          // open loop stable at any T
  CHECK_THROWS_AS(largest_stable_period(gain(2.0)), NumericalError);  // pole 2 - e^-T > 1 always
}

TEST_CASE("lqrd's sampled-data cost is its Riccati value and beats dlqr and emulation", "[sampled_data]") {
  const CompareDesign d = qball_lqr_design(kTable31);
  for (double Ts : {0.002, 0.01, 0.05}) {
    const LqrdDesign design = lqrd(d.plant.A, d.plant.B2, {d.cost.Q, d.cost.R, d.cost.N}, Ts);
    const StateSpace k{MatrixXd::Zero(0, 0), MatrixXd::Zero(0, 5), MatrixXd::Zero(1, 0), -design.riccati.K, Ts};
    const double J = sampled_data_cost(sample_loop(d.plant, k), d.cost, d.x0);
    INFO("Ts = " << Ts);
    CHECK(J == Approx(d.x0.dot(design.riccati.X * d.x0)).epsilon(1e-8));
    const StateSpace zoh = discretize_controller(d.controller, Ts, C2dMethod::kZoh);
    const StateSpace dl{MatrixXd::Zero(0, 0), MatrixXd::Zero(0, 5), MatrixXd::Zero(1, 0),
                        -dlqr_zoh(d.plant.A, d.plant.B2, {d.cost.Q, d.cost.R, d.cost.N}, Ts).K, Ts};
    CHECK(J <= sampled_data_cost(sample_loop(d.plant, zoh), d.cost, d.x0));
    CHECK(J <= sampled_data_cost(sample_loop(d.plant, dl), d.cost, d.x0));
  }
}

TEST_CASE("hybrid H2 norm: discrete H2 design on the sampled plant, consistency and limit", "[sampled_data]") {
  const CompareDesign d = qball_h2_design(kTable31);
  const double gamma = test::qball_reference()["h2_seed_plant"]["gamma"].get<double>();
  for (double Ts : {0.002, 0.01, 0.05}) {
    const H2Design dh2 = h2_synthesis(sampled_h2_plant(d.plant, Ts));
    const double hybrid = sampled_data_h2_norm(d.plant, dh2.controller);
    INFO("Ts = " << Ts);
    // The synthesis' gamma comes from its own closed-loop Gramian of the discrete plant.
    CHECK(hybrid * hybrid == Approx(dh2.gamma * dh2.gamma + intersample_noise_power(d.plant, Ts)).epsilon(1e-8));
    // dh2 is the best strictly proper controller; the ZOH emulation is strictly proper too
    // (Tustin's Dk != 0 uses y[k] at once and can do better).
    const StateSpace k = discretize_controller(d.controller, Ts, C2dMethod::kZoh);
    if (spectral_radius(sample_loop(d.plant, k)) < 1.0) CHECK(hybrid <= sampled_data_h2_norm(d.plant, k));
    // The current-estimator form uses y[k] in u[k] as Tustin does; it is the best of those.
    const H2Design dh2c = h2_synthesis(sampled_h2_plant(d.plant, Ts), DiscreteH2Form::kCurrent);
    const double hybrid_c = sampled_data_h2_norm(d.plant, dh2c.controller);
    CHECK(hybrid_c * hybrid_c == Approx(dh2c.gamma * dh2c.gamma + intersample_noise_power(d.plant, Ts)).epsilon(1e-8));
    CHECK(hybrid_c < hybrid);
    const StateSpace t = discretize_controller(d.controller, Ts, C2dMethod::kTustin);
    if (spectral_radius(sample_loop(d.plant, t)) < 1.0) CHECK(hybrid_c <= sampled_data_h2_norm(d.plant, t));
  }
  // Towards the continuous optimum (Octave h2syn, 1e-9): 1 % at 10 kHz, 5 % at 1 kHz.
  CHECK(sampled_data_h2_norm(d.plant, discretize_controller(d.controller, 1e-4, C2dMethod::kTustin)) ==
        Approx(gamma).epsilon(0.01));
  CHECK(sampled_data_h2_norm(d.plant, h2_synthesis(sampled_h2_plant(d.plant, 1e-3)).controller) ==
        Approx(gamma).epsilon(0.05));
}

TEST_CASE("sampled-data functions reject what they cannot handle", "[sampled_data]") {
  const CompareDesign d = qball_lqr_design(kTable31);
  CHECK_THROWS_AS(sample_loop(d.plant, d.controller), InputError);  // continuous controller
  const StateSpace k = discretize_controller(d.controller, 0.01, C2dMethod::kZoh);
  CHECK_THROWS_AS(sampled_data_cost(sample_loop(d.plant, k), d.cost, VectorXd::Zero(3)), InputError);
  GeneralizedPlant correlated = qball_h2_design(kTable31).plant;
  correlated.D21(0, 0) = 1.0;  // w1 now enters both the wind filter and the X measurement
  const StateSpace kh = discretize_controller(qball_h2_design(kTable31).controller, 0.01, C2dMethod::kZoh);
  CHECK_THROWS_AS(sampled_data_h2_norm(correlated, kh), InputError);
}
