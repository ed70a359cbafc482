// c2d against SLICOT (MB05ND), the reference JSON, analytic pole maps and the
// frequency-response identity of each method. Tolerances: ZOH matrices 1e-12 absolute
// (reference JSON) and 1e-11 relative (SLICOT); realization-independent invariants (poles,
// frequency response on a grid up to 0.95 Nyquist, DC gain) 1e-9 relative. The grid stops
// at 0.95: Tustin puts the QBall plant's five zeros at infinity at z = -1, so at 0.99
// Nyquist |H| is 1e-8 of its neighbourhood and no evaluation is accurate to 1e-9 there.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <functional>

#include "discretize_plants.h"
#include "sdtk/discretize/c2d.h"
#include "sdtk/model/qball_x4.h"
#include "support.h"

extern "C" void mb05nd_(const int* n, const double* delta, const double* a, const int* lda, double* ex, const int* ldex,
                        double* exint, const int* ldexin, const double* tol, int* iwork, double* dwork,
                        const int* ldwork, int* info);

using namespace sdtk;
using cd = std::complex<double>;
using test::discretize_plants;
using test::test_periods;

namespace {

/// SLICOT's exp(A T) and int_0^T exp(A s) ds (Pade with scaling and squaring).
std::pair<Eigen::MatrixXd, Eigen::MatrixXd> slicot_exp_and_integral(const Eigen::MatrixXd& A, double T) {
  const int n = static_cast<int>(A.rows()), ldwork = n * (n + 1);
  Eigen::MatrixXd ex(n, n), exint(n, n);
  std::vector<int> iwork(n);
  std::vector<double> dwork(std::max(1, ldwork));
  const double tol = 1e-16;
  int info = 0;
  mb05nd_(&n, &T, A.data(), &n, ex.data(), &n, exint.data(), &n, &tol, iwork.data(), dwork.data(), &ldwork, &info);
  REQUIRE(info == 0);
  return {ex, exint};
}

cd siso(const StateSpace& s, cd p) { return transfer_at(s, p)(0, 0); }

/// e^x - 1 without the cancellation of small |x| (the residue formulas at Ts = 1 ms).
cd expm1(cd x) { return std::abs(x) < 1e-2 ? 2.0 * std::exp(x / 2.0) * std::sinh(x / 2.0) : std::exp(x) - 1.0; }

/// max over the grid of |H_d(e^{jwT}) - expected(w)| / |expected(w)|.
double worst_relative_response(const StateSpace& d, const std::function<cd(double)>& expected) {
  double worst = 0.0;
  for (double w : test::nyquist_grid(d.Ts)) {
    const cd want = expected(w);
    worst = std::max(worst, std::abs(siso(d, std::exp(cd(0, w * d.Ts))) - want) / std::abs(want));
  }
  return worst;
}

/// The continuous pole p under each method's map.
cd mapped_pole(cd p, double T, C2dMethod m, double prewarp) {
  switch (m) {
    case C2dMethod::kTustin: return (1.0 + p * T / 2.0) / (1.0 - p * T / 2.0);
    case C2dMethod::kPrewarp: {
      const double a = prewarp / std::tan(prewarp * T / 2.0);
      return (a + p) / (a - p);
    }
    case C2dMethod::kEuler: return 1.0 + p * T;
    case C2dMethod::kBackwardEuler: return 1.0 / (1.0 - p * T);
    default: return std::exp(p * T);  // zoh, foh, impulse, matched
  }
}

constexpr double kPrewarp = 10.0;  // rad/s, below every Nyquist frequency tested

}  // namespace

TEST_CASE("ZOH of the X subsystem matches the reference at Ts = 5 ms (1e-12 absolute)") {
  const auto ref = test::qball_reference()["zoh_Ts_0.005"];
  const auto d = c2d(qball::x_position(qball::Parameters{}), 0.005, C2dMethod::kZoh);
  CHECK((d.A - test::matrix_from_json(ref["Ad"])).cwiseAbs().maxCoeff() < 1e-12);
  CHECK((d.B - test::matrix_from_json(ref["Bd"])).cwiseAbs().maxCoeff() < 1e-12);
  CHECK(d.Ts == 0.005);
}

TEST_CASE("ZOH matrices match SLICOT MB05ND for every test plant, 1 ms to 50 ms (1e-11 relative)") {
  auto plants = discretize_plants();
  plants.push_back({"qball_decoupled", qball::decoupled(qball::Parameters{}), false, {}});
  for (const auto& plant : plants) {
    for (double T : test_periods()) {
      INFO(plant.name << " Ts = " << T);
      const auto d = c2d(plant.sys, T, C2dMethod::kZoh);
      const auto [ex, exint] = slicot_exp_and_integral(plant.sys.A, T);
      CHECK(test::relative_difference(d.A, ex) < 1e-11);
      CHECK(test::relative_difference(d.B, exint * plant.sys.B) < 1e-11);
      CHECK(d.C == plant.sys.C);
      CHECK(d.D == plant.sys.D);
    }
  }
}

TEST_CASE("discrete poles are the analytic maps of the continuous ones (1e-9 relative)") {
  for (const auto& plant : discretize_plants()) {
    for (double T : test_periods()) {
      for (const auto method : all_c2d_methods()) {
        if (method == C2dMethod::kImpulse && plant.sys.D(0, 0) != 0.0) continue;
        INFO(plant.name << " Ts = " << T << " " << to_string(method));
        const auto d = c2d(plant.sys, T, method, {kPrewarp});
        REQUIRE(d.states() == plant.sys.states());
        Eigen::VectorXcd want(plant.exact_poles.size());
        for (Eigen::Index i = 0; i < want.size(); ++i) want(i) = mapped_pole(plant.exact_poles(i), T, method, kPrewarp);
        // Cayley-Hamilton with the mapped characteristic polynomial holds for defective
        // (repeated) poles too, whose computed eigenvalues are only eps^(1/k) accurate.
        Eigen::MatrixXcd product = Eigen::MatrixXcd::Identity(d.states(), d.states());
        double scale = 1.0;
        const Eigen::MatrixXcd Ad = d.A.cast<cd>();
        for (Eigen::Index i = 0; i < want.size(); ++i) {
          product = product * (Ad - want(i) * Eigen::MatrixXcd::Identity(d.states(), d.states()));
          scale *= Ad.norm() + std::abs(want(i));
        }
        CHECK(product.norm() / scale < 1e-9);
        if (plant.simple_poles) CHECK(test::pole_set_distance(poles(d), want) < 1e-9);
      }
    }
  }
}

TEST_CASE("bilinear and Euler maps satisfy their frequency-response identities up to Nyquist (1e-9)") {
  for (const auto& plant : discretize_plants()) {
    for (double T : test_periods()) {
      INFO(plant.name << " Ts = " << T);
      const auto& c = plant.sys;
      CHECK(worst_relative_response(c2d(c, T, C2dMethod::kTustin),
                                    [&](double w) { return siso(c, cd(0, 2.0 / T * std::tan(w * T / 2.0))); }) < 1e-9);
      const double alpha = kPrewarp / std::tan(kPrewarp * T / 2.0);
      const auto pw = c2d(c, T, C2dMethod::kPrewarp, {kPrewarp});
      CHECK(worst_relative_response(pw, [&](double w) { return siso(c, cd(0, alpha * std::tan(w * T / 2.0))); }) <
            1e-9);
      // The point of prewarping: exact at the prewarp frequency.
      const cd at_w = siso(c, cd(0, kPrewarp));
      CHECK(std::abs(siso(pw, std::exp(cd(0, kPrewarp * T))) - at_w) / std::abs(at_w) < 1e-9);
      CHECK(worst_relative_response(c2d(c, T, C2dMethod::kEuler),
                                    [&](double w) { return siso(c, (std::exp(cd(0, w * T)) - 1.0) / T); }) < 1e-9);
      CHECK(worst_relative_response(c2d(c, T, C2dMethod::kBackwardEuler), [&](double w) {
              const cd z = std::exp(cd(0, w * T));
              return siso(c, (z - 1.0) / (T * z));
            }) < 1e-9);
    }
  }
}

TEST_CASE("ZOH and impulse invariant match the residue formulas (1e-9 relative)") {
  for (const auto& plant : discretize_plants()) {
    if (!plant.simple_poles) continue;
    const auto& c = plant.sys;
    Eigen::EigenSolver<Eigen::MatrixXd> eig(c.A);
    const Eigen::MatrixXcd V = eig.eigenvectors(), W = V.inverse();
    const Eigen::VectorXcd p = eig.eigenvalues();
    // H(s) = D + sum r_i / (s - p_i) with r_i = (C v_i)(w_i' B).
    const Eigen::VectorXcd r = ((c.C.cast<cd>() * V).transpose().array() * (W * c.B.cast<cd>()).array()).matrix();
    for (double T : test_periods()) {
      INFO(plant.name << " Ts = " << T);
      // ZOH: (1 - 1/z) Z{H(s)/s} = D + sum r_i (e^{p_i T} - 1) / (p_i (z - e^{p_i T})),
      // the p_i = 0 term being r_i T / (z - 1).
      CHECK(worst_relative_response(c2d(c, T, C2dMethod::kZoh), [&](double w) {
              const cd z = std::exp(cd(0, w * T));
              cd h = c.D(0, 0);
              for (Eigen::Index i = 0; i < p.size(); ++i)
                h += std::abs(p(i)) == 0.0 ? r(i) * T / (z - 1.0)
                                           : r(i) * expm1(p(i) * T) / (p(i) * (z - std::exp(p(i) * T)));
              return h;
            }) < 1e-9);
      if (c.D(0, 0) != 0.0) continue;
      // Impulse invariant, MATLAB scaling: T sum_k h(kT) z^-k = T sum r_i z / (z - e^{p_i T}).
      CHECK(worst_relative_response(c2d(c, T, C2dMethod::kImpulse), [&](double w) {
              const cd z = std::exp(cd(0, w * T));
              cd h = 0.0;
              for (Eigen::Index i = 0; i < p.size(); ++i) h += T * r(i) * z / (z - std::exp(p(i) * T));
              return h;
            }) < 1e-9);
    }
  }
}

TEST_CASE("ZOH and impulse of the triple integrator match the closed-form z-transforms") {
  const auto chain = discretize_plants()[2];
  REQUIRE(chain.name == "triple_integrator");
  for (double T : test_periods()) {
    INFO("Ts = " << T);
    CHECK(worst_relative_response(c2d(chain.sys, T, C2dMethod::kZoh), [&](double w) {
            const cd z = std::exp(cd(0, w * T));
            return std::pow(T, 3) * (z * z + 4.0 * z + 1.0) / (6.0 * std::pow(z - 1.0, 3));
          }) < 1e-9);
    CHECK(worst_relative_response(c2d(chain.sys, T, C2dMethod::kImpulse), [&](double w) {
            const cd z = std::exp(cd(0, w * T));  // h(t) = t^2/2
            return std::pow(T, 3) / 2.0 * z * (z + 1.0) / std::pow(z - 1.0, 3);
          }) < 1e-9);
  }
}

TEST_CASE("every method but impulse keeps the DC gain of plants without integrators (1e-9)") {
  for (const auto& plant : discretize_plants()) {
    const auto dc = dc_gain(plant.sys);
    if (!dc) {
      CHECK(!dc_gain(c2d(plant.sys, 0.01, C2dMethod::kZoh)));  // the integrator stays one
      continue;
    }
    for (double T : test_periods())
      for (const auto method : all_c2d_methods()) {
        if (method == C2dMethod::kImpulse) continue;
        INFO(plant.name << " Ts = " << T << " " << to_string(method));
        const auto dd = dc_gain(c2d(plant.sys, T, method, {kPrewarp}));
        REQUIRE(dd);
        CHECK(std::abs((*dd)(0, 0) - (*dc)(0, 0)) < 1e-9 * std::abs((*dc)(0, 0)));
      }
  }
}

TEST_CASE("matched maps finite zeros by exp(sT), r - 1 zeros to -1, and matches the asymptote") {
  for (const auto& plant : discretize_plants()) {
    for (double T : {0.005, 0.05}) {
      INFO(plant.name << " Ts = " << T);
      const auto d = c2d(plant.sys, T, C2dMethod::kMatched);
      const Eigen::VectorXcd zc = siso_zeros(plant.sys);
      const int r = plant.sys.D(0, 0) != 0.0 ? 0 : static_cast<int>(plant.sys.states() - zc.size());
      Eigen::VectorXcd want(zc.size() + std::max(0, r - 1));
      for (Eigen::Index i = 0; i < zc.size(); ++i) want(i) = std::exp(zc(i) * T);
      for (Eigen::Index i = zc.size(); i < want.size(); ++i) want(i) = -1.0;
      CHECK(test::pole_set_distance(siso_zeros(d), want) < 1e-7);  // zeros: QZ, less accurate
      CHECK((d.D(0, 0) == 0.0) == (plant.sys.D(0, 0) == 0.0));     // strictly proper stays so
      // Low-frequency asymptote: s^k H(s) ~ ((z - 1)/T)^k H_d(z) near s = 0, z = 1.
      const int k = static_cast<int>((plant.exact_poles.array().abs() == 0.0).count());
      const double eps = 1e-4;  // rad/s; both sides are O(eps / |nearest nonzero pole|) off
      const cd hc = siso(plant.sys, eps) * std::pow(eps, k);
      const cd hd = siso(d, std::exp(eps * T)) * std::pow((std::exp(eps * T) - 1.0) / T, k);
      CHECK(std::abs(hd - hc) < 1e-3 * std::abs(hc));
    }
  }
}

TEST_CASE("FOH is exact for inputs linear between samples (against a fine simulation)") {
  // The triangle-hold definition: with u(t) interpolating u[k] linearly, y(kT) = y_d[k].
  for (const auto& plant : discretize_plants()) {
    const auto& c = plant.sys;
    const double T = 0.02;
    const auto d = c2d(c, T, C2dMethod::kFoh);
    const int n = c.states(), steps = 25;
    std::vector<double> u(steps + 1);
    for (int k = 0; k <= steps; ++k) u[k] = k == 0 ? 0.0 : std::sin(0.7 * k) + 0.3 * std::cos(2.1 * k);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n), xi = Eigen::VectorXd::Zero(n);  // u[0] = 0: xi = x
    double worst = 0.0, scale = 0.0;
    for (int k = 0; k < steps; ++k) {
      // Exact step of x' = A x + B (u_k + (u_{k+1} - u_k) t/T) from the augmented
      // exponential of [x; u; du] (independent of the FOH formulas: one Taylor series).
      Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + 2, n + 2);
      M.topLeftCorner(n, n) = c.A * T;
      M.block(0, n, n, 1) = c.B * T;
      M(n, n + 1) = 1.0;
      Eigen::VectorXd z(n + 2);
      z << x, u[k], u[k + 1] - u[k];
      // exp by a long Taylor series with scaling and squaring (16 halvings).
      Eigen::MatrixXd S = M / 65536.0, E = Eigen::MatrixXd::Identity(n + 2, n + 2), term = E;
      for (int j = 1; j < 30; ++j) term = term * S / j, E += term;
      for (int j = 0; j < 16; ++j) E = E * E;
      x = (E * z).head(n);
      xi = d.A * xi + d.B * u[k];
      const double y = (c.C * x + c.D * u[k + 1])(0, 0), yd = (d.C * xi + d.D * u[k + 1])(0, 0);
      worst = std::max(worst, std::abs(y - yd));
      scale = std::max(scale, std::abs(y));
    }
    INFO(plant.name);
    CHECK(worst < 1e-9 * scale);
  }
}

TEST_CASE("d2c inverts c2d for zoh, tustin and prewarp (1e-9 relative)") {
  for (const auto& plant : discretize_plants()) {
    for (double T : test_periods()) {
      if ((plant.exact_poles.array() * T).real().minCoeff() < -20.0) continue;  // e^{pT} ~ 0: see below
      for (const auto method : {C2dMethod::kZoh, C2dMethod::kTustin, C2dMethod::kPrewarp}) {
        INFO(plant.name << " Ts = " << T << " " << to_string(method));
        const auto back = d2c(c2d(plant.sys, T, method, {kPrewarp}), method, {kPrewarp});
        CHECK(back.Ts == 0.0);
        CHECK(test::relative_difference(back.A, plant.sys.A) < 1e-9);
        CHECK(test::relative_difference(back.B, plant.sys.B) < 1e-9);
        CHECK(test::relative_difference(back.C, plant.sys.C) < 1e-9);
        CHECK(test::relative_difference(back.D, plant.sys.D) < 1e-9);
      }
    }
  }
}

TEST_CASE("d2c refuses poles without a real logarithm or at -1") {
  StateSpace d{(Eigen::MatrixXd(2, 2) << -0.5, 0, 0, 0.9).finished(), Eigen::MatrixXd::Ones(2, 1),
               Eigen::MatrixXd::Ones(1, 2), Eigen::MatrixXd::Zero(1, 1), 0.01};
  CHECK_THROWS_AS(d2c(d, C2dMethod::kZoh), DiscretizeError);
  CHECK_NOTHROW(d2c(d, C2dMethod::kTustin));
  d.A(0, 0) = 0.0;
  CHECK_THROWS_AS(d2c(d, C2dMethod::kZoh), DiscretizeError);
  d.A(0, 0) = -1.0;
  CHECK_THROWS_AS(d2c(d, C2dMethod::kTustin), DiscretizeError);
  // The stiff pole e^{-1e4 * 0.05} underflows to 0: no logarithm, refused rather than wrong.
  CHECK_THROWS_AS(d2c(c2d(discretize_plants()[3].sys, 0.05, C2dMethod::kZoh), C2dMethod::kZoh), DiscretizeError);
  CHECK_THROWS_AS(d2c(d, C2dMethod::kFoh), InputError);
}

TEST_CASE("c2d rejects bad input with InputError and singular maps with DiscretizeError") {
  const auto plants = discretize_plants();
  const auto& c = plants[3].sys;
  CHECK_THROWS_AS(c2d(c, 0.0, C2dMethod::kZoh), InputError);
  CHECK_THROWS_AS(c2d(c, std::nan(""), C2dMethod::kZoh), InputError);
  CHECK_THROWS_AS(c2d(c2d(c, 0.01, C2dMethod::kZoh), 0.01, C2dMethod::kZoh), InputError);
  CHECK_THROWS_AS(c2d(c, 0.01, C2dMethod::kPrewarp), InputError);                                       // no frequency
  CHECK_THROWS_AS(c2d(c, 0.01, C2dMethod::kPrewarp, {M_PI / 0.01}), InputError);                        // at Nyquist
  CHECK_THROWS_AS(c2d(plants[4].sys, 0.01, C2dMethod::kImpulse), InputError);                           // D != 0
  CHECK_THROWS_AS(c2d(qball::x_position(qball::Parameters{}), 0.01, C2dMethod::kMatched), InputError);  // MIMO
  const StateSpace at_two_over_T{Eigen::MatrixXd::Constant(1, 1, 200.0), Eigen::MatrixXd::Ones(1, 1),
                                 Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Zero(1, 1)};
  CHECK_THROWS_AS(c2d(at_two_over_T, 0.01, C2dMethod::kTustin), DiscretizeError);
  CHECK_THROWS_AS(c2d(at_two_over_T, 0.005, C2dMethod::kBackwardEuler), DiscretizeError);
  CHECK_THROWS_AS(c2d_method_from_string("bilinear"), InputError);
  for (const auto m : all_c2d_methods()) CHECK(c2d_method_from_string(to_string(m)) == m);
}
