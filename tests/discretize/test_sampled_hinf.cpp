// The sampled-data loop's L2-induced norm (sampled_hinf.h), each value checked a second way:
// a zero controller leaves the plant's own H-infinity norm; the fast-sampling lower bounds
// rise towards the lifted value as the grid is refined; no simulated input (random, fine
// steps, a route independent of the library's loop assembly) has a larger gain; as Ts -> 0
// an emulated controller's value tends to the continuous closed loop's norm.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/compare.h"
#include "sdtk/discretize/matrix_functions.h"
#include "sdtk/discretize/sampled_data.h"
#include "sdtk/discretize/sampled_hinf.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/hinf_norm.h"
#include "sdtk/lab/qball_designs.h"

namespace {

using namespace sdtk;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using sdtk::lab::qball_h2_design;

// A lightly damped mass-spring (w_n = sqrt(2) rad/s) with force noise, a weighted control
// and a noisy position measurement (D21 != 0: the averaging filter is part of the loop).
GeneralizedPlant small_plant() {
  GeneralizedPlant p;
  p.A = (MatrixXd(2, 2) << 0, 1, -2, -0.5).finished();
  p.B1 = (MatrixXd(2, 2) << 0, 0, 1, 0).finished();
  p.B2 = (MatrixXd(2, 1) << 0, 1).finished();
  p.C1 = (MatrixXd(2, 2) << 1, 0, 0, 0).finished();
  p.D11 = MatrixXd::Zero(2, 2);
  p.D12 = (MatrixXd(2, 1) << 0, 0.3).finished();
  p.C2 = (MatrixXd(1, 2) << 1, 0).finished();
  p.D21 = (MatrixXd(1, 2) << 0, 0.2).finished();
  p.D22 = MatrixXd::Zero(1, 1);
  return p;
}

// A first-order discrete controller with feedthrough at Ts = 0.2 s.
StateSpace small_controller(double Ts = 0.2) {
  return {MatrixXd::Constant(1, 1, 0.5), MatrixXd::Constant(1, 1, 1.0), MatrixXd::Constant(1, 1, -0.5),
          MatrixXd::Constant(1, 1, -1.0), Ts};
}

// The gain ||z||_L2 / ||w||_L2 of the hybrid loop for a w piecewise constant on Ts / substeps,
// simulated directly: the plant propagated exactly over each substep (one exponential of
// [[A B2 B1],[0 0 0],[0 0 0]] h), the controller updated at the samples from the averaged
// noise, |z|^2 integrated by the trapezoidal rule. w is applied for `active` periods, then
// the loop runs free for `tail` periods.
double simulated_gain(const GeneralizedPlant& p, const StateSpace& k, bool delay, const MatrixXd& w, int substeps,
                      int tail) {
  const int n = p.states(), m = p.controls(), nw = p.disturbances();
  const double h = k.Ts / substeps;
  MatrixXd F = MatrixXd::Zero(n + m + nw, n + m + nw);
  F.topLeftCorner(n, n) = p.A;
  F.block(0, n, n, m) = p.B2;
  F.block(0, n + m, n, nw) = p.B1;
  const MatrixXd E = matrix_exponential(F * h);
  const MatrixXd Ad = E.topLeftCorner(n, n), Bu = E.block(0, n, n, m), Bw = E.block(0, n + m, n, nw);
  VectorXd x = VectorXd::Zero(n), xc = VectorXd::Zero(k.states()), u_prev = VectorXd::Zero(m),
           mean_w = VectorXd::Zero(nw);
  double zz = 0.0, ww = 0.0;
  const long periods = w.cols() / substeps + tail;
  for (long j = 0; j < periods; ++j) {
    const VectorXd y = p.C2 * x + p.D21 * mean_w;
    const VectorXd u_new = k.C * xc + k.D * y;
    xc = k.A * xc + k.B * y;
    const VectorXd u = delay ? u_prev : u_new;
    u_prev = u_new;
    mean_w.setZero();
    for (int i = 0; i < substeps; ++i) {
      const long col = j * substeps + i;
      const VectorXd wi = col < w.cols() ? VectorXd(w.col(col)) : VectorXd::Zero(nw);
      const VectorXd z0 = p.C1 * x + p.D12 * u;
      x = Ad * x + Bu * u + Bw * wi;
      const VectorXd z1 = p.C1 * x + p.D12 * u;
      zz += 0.5 * h * (z0.squaredNorm() + z1.squaredNorm());
      ww += h * wi.squaredNorm();
      mean_w += wi / substeps;
    }
  }
  return std::sqrt(zz / ww);
}

const qball::Parameters kTable31;

}  // namespace

TEST_CASE("with a zero controller the sampled-data norm is the plant's own H-infinity norm", "[sampled_hinf]") {
  // K = 0 leaves the time-invariant plant (A, B1, C1): the lifting must give its norm at every Ts.
  const GeneralizedPlant p = small_plant();
  const double exact = hinf_norm(StateSpace{p.A, p.B1, p.C1, p.D11, 0.0}).norm;
  for (double Ts : {0.01, 0.2, 1.0, 5.0}) {
    const StateSpace zero{MatrixXd::Zero(0, 0), MatrixXd::Zero(0, 1), MatrixXd::Zero(1, 0), MatrixXd::Zero(1, 1), Ts};
    const SampledHinfNorm r = sampled_data_hinf_norm(p, zero);
    INFO("Ts = " << Ts << ": [" << r.lower << ", " << r.norm << "], exact " << exact << ", " << r.gamma_tests
                 << " tests, " << r.doublings << " doublings");
    CHECK(r.outcome == HinfOutcome::kFinite);
    CHECK(r.lower <= exact * (1 + 1e-9));
    CHECK(r.norm >= exact * (1 - 1e-9));
    CHECK(r.norm - r.lower <= 1e-6 * r.norm);
  }
}

TEST_CASE("the fast-sampling lower bounds rise to the lifted sampled-data norm", "[sampled_hinf]") {
  struct Case {
    std::string name;
    GeneralizedPlant plant;
    StateSpace controller;
    int finest;       // substeps of the last lower bound
    double last_gap;  // (norm - bound) / norm allowed there
  };
  const CompareDesign h2 = qball_h2_design(kTable31);
  const std::vector<Case> cases{{"small plant", small_plant(), small_controller(), 64, 2e-5},
                                {"QBall-X4 X axis H2, tustin at 100 Hz", h2.plant,
                                 discretize_controller(h2.controller, 0.01, C2dMethod::kTustin), 16, 1e-3},
                                {"QBall-X4 X axis H2, dh2 at 20 Hz", h2.plant,
                                 h2_synthesis(sampled_h2_plant(h2.plant, 0.05)).controller, 16, 1e-3}};
  for (const Case& c : cases) {
    for (bool delay : {false, true}) {
      const SampledHinfNorm exact = sampled_data_hinf_norm(c.plant, c.controller, delay);
      if (exact.outcome != HinfOutcome::kFinite) {
        INFO(c.name << (delay ? " delayed: " : ": ") << exact.reason);
        CHECK(delay);  // only a delayed loop may be unstable
        continue;
      }
      double previous = 0.0, previous_gap = INFINITY;
      for (int N = 1; N <= c.finest; N *= 2) {
        const double bound = fast_sampled_hinf_lower_bound(c.plant, c.controller, N, delay).norm;
        const double gap = (exact.norm - bound) / exact.norm;
        INFO(c.name << (delay ? " delayed" : "") << ": N = " << N << " bound " << bound << ", lifted [" << exact.lower
                    << ", " << exact.norm << "], gap " << gap);
        CHECK(bound <= exact.norm * (1 + 1e-9));  // a lower bound
        // Nested input sets: nondecreasing, up to the bound's own rounding (the N-substep system's
        // exponentials and factorizations): for the QBall-X4 case at 100 Hz the bounds of N = 4,
        // 8, 16 differ by 4e-8, -4e-9 and 1.3e-8 relative, and a change in the last bits of the
        // H2 controller (session 9's Riccati kernel) turned the 4 -> 8 step from a rise into that
        // fall; the converging steps before it are 1e-7 and more.
        CHECK(bound >= previous * (1 - 2e-8));
        // Converging, about 4x per doubling, until the gap reaches the bisection's 1e-6.
        if (previous_gap > 1e-5) CHECK(gap < 0.6 * previous_gap);
        previous = bound;
        previous_gap = gap;
      }
      CHECK(previous_gap < c.last_gap);
    }
  }
}

TEST_CASE("no simulated input has a larger L2 gain than the sampled-data norm", "[sampled_hinf]") {
  const CompareDesign h2 = qball_h2_design(kTable31);
  struct Case {
    GeneralizedPlant plant;
    StateSpace controller;
  };
  const std::vector<Case> cases{{small_plant(), small_controller()},
                                {h2.plant, discretize_controller(h2.controller, 0.01, C2dMethod::kTustin)}};
  std::mt19937 rng(12);
  std::normal_distribution<double> normal;
  for (const Case& c : cases) {
    const double norm = sampled_data_hinf_norm(c.plant, c.controller).norm;
    double largest = 0.0;
    for (int draw = 0; draw < 8; ++draw) {
      // White, and for half the draws low-pass (a random walk), inputs over 50 periods.
      MatrixXd w(c.plant.disturbances(), 50 * 40);
      VectorXd walk = VectorXd::Zero(w.rows());
      for (Eigen::Index j = 0; j < w.cols(); ++j)
        for (Eigen::Index i = 0; i < w.rows(); ++i) {
          walk(i) = draw % 2 ? 0.98 * walk(i) + normal(rng) : normal(rng);
          w(i, j) = walk(i);
        }
      largest = std::max(largest, simulated_gain(c.plant, c.controller, false, w, 40, 400));
    }
    INFO("largest simulated gain " << largest << ", norm " << norm);
    CHECK(largest > 0.0);
    CHECK(largest <= norm * (1 + 1e-6));
  }
}

TEST_CASE("as Ts -> 0 an emulated controller's sampled-data norm tends to the continuous norm", "[sampled_hinf]") {
  const CompareDesign d = qball_h2_design(kTable31);
  const double continuous = hinf_norm(closed_loop(d.plant, d.controller)).norm;
  double previous_error = INFINITY;
  for (double Ts : {1e-2, 1e-3, 1e-4}) {
    const SampledHinfNorm r =
        sampled_data_hinf_norm(d.plant, discretize_controller(d.controller, Ts, C2dMethod::kTustin));
    const double error = std::abs(r.norm / continuous - 1.0);
    INFO("Ts = " << Ts << ": " << r.norm << " against continuous " << continuous << " (" << error << ")");
    CHECK(error < previous_error);
    previous_error = error;
  }
  CHECK(previous_error < 1e-3);
}

TEST_CASE("sampled-data H-infinity refusals", "[sampled_hinf]") {
  const GeneralizedPlant p = small_plant();
  const StateSpace k = small_controller();
  GeneralizedPlant feedthrough = p;
  feedthrough.D11(0, 0) = 0.1;
  CHECK_THROWS_AS(sampled_data_hinf_norm(feedthrough, k), InputError);
  CHECK(fast_sampled_hinf_lower_bound(feedthrough, k, 2).norm >= 0.1);  // allowed there
  GeneralizedPlant direct = p;
  direct.D22 = MatrixXd::Constant(1, 1, 0.1);
  CHECK_THROWS_AS(sampled_data_hinf_norm(direct, k), InputError);
  StateSpace continuous = k;
  continuous.Ts = 0.0;
  CHECK_THROWS_AS(sampled_data_hinf_norm(p, continuous), InputError);
  CHECK_THROWS_AS(sampled_data_hinf_norm(p, k, false, {0.5}), InputError);
  CHECK_THROWS_AS(fast_sampled_hinf_lower_bound(p, k, 0), InputError);
  // A gain that destabilizes the sampled loop: infinite, with the reason.
  const StateSpace wild{MatrixXd::Zero(0, 0), MatrixXd::Zero(0, 1), MatrixXd::Zero(1, 0), MatrixXd::Constant(1, 1, -40),
                        0.2};
  const SampledHinfNorm r = sampled_data_hinf_norm(p, wild);
  CHECK(r.outcome == HinfOutcome::kUnstable);
  CHECK(std::isinf(r.norm));
  CHECK(r.reason.find("unstable") != std::string::npos);
}
