// hinf_norm against closed forms (first and second order, discrete first order), SLICOT's
// AB13DD on random MIMO systems (continuous and discrete), a frequency grid (a lower bound
// everywhere) and the unstable / static cases.
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <numbers>
#include <random>

#include "sdtk/model/error.h"
#include "sdtk/synthesis/hinf_norm.h"
#include "slicot_routines.h"
#include "support.h"

using Eigen::MatrixXd;
using sdtk::StateSpace;
using sdtk::test::random_matrix;

namespace {

struct Reference {
  double norm, frequency;
};

/// AB13DD (JOBE 'I', no equilibration, D present) at tolerance 1e-12.
Reference ab13dd(const StateSpace& sys) {
  const int n = sys.states(), m = sys.inputs(), p = sys.outputs();
  MatrixXd A = sys.A, B = sys.B, C = sys.C, D = sys.D, E(1, 1);
  const int ldwork = 14 * n * n + p * p + m * m + (6 * n + 4) * (p + m) + 3 * p * m + 22 * n + 5 * std::min(p, m) + 64;
  const int lcwork = (n + m) * (n + p) + 2 * std::min(p, m) + std::max(p, m) + 64;
  std::vector<double> dwork(ldwork);
  std::vector<std::complex<double>> cwork(lcwork);
  std::vector<int> iwork(n + 1), bwork(2 * n + 1);
  double fpeak[2] = {0.0, 1.0}, gpeak[2] = {0.0, 0.0};
  const double tol = 1e-12;
  const int lde = 1;
  int info = 0;
  const char dico = sys.is_discrete() ? 'D' : 'C', jobe = 'I', equil = 'N', jobd = 'D';
  ab13dd_(&dico, &jobe, &equil, &jobd, &n, &m, &p, fpeak, A.data(), &n, E.data(), &lde, B.data(), &n, C.data(), &p,
          D.data(), &p, gpeak, &tol, iwork.data(), dwork.data(), &ldwork, cwork.data(), &lcwork, bwork.data(), &info, 1,
          1, 1, 1);
  REQUIRE(info == 0);
  REQUIRE(gpeak[1] != 0.0);
  return {gpeak[0] / gpeak[1], fpeak[1] == 0.0 ? std::numeric_limits<double>::infinity() : fpeak[0] / fpeak[1]};
}

double sigma_at(const StateSpace& sys, std::complex<double> s) {
  Eigen::MatrixXcd M = -sys.A.cast<std::complex<double>>();
  M.diagonal().array() += s;
  const Eigen::MatrixXcd G =
      sys.C.cast<std::complex<double>>() * M.partialPivLu().solve(sys.B.cast<std::complex<double>>()) +
      sys.D.cast<std::complex<double>>();
  return Eigen::JacobiSVD<Eigen::MatrixXcd>(G).singularValues()(0);
}

/// A stable random system: A shifted left of its spectral abscissa (continuous) or scaled
/// inside the unit circle (discrete).
StateSpace random_stable(std::mt19937& rng, int n, int m, int p, double ts) {
  StateSpace s{random_matrix(rng, n, n), random_matrix(rng, n, m), random_matrix(rng, p, n), random_matrix(rng, p, m),
               ts};
  const Eigen::VectorXcd eig = s.A.eigenvalues();
  if (ts == 0.0) s.A -= (eig.real().maxCoeff() + 0.3) * MatrixXd::Identity(n, n);
  else s.A *= 0.95 / eig.cwiseAbs().maxCoeff();
  return s;
}

}  // namespace

TEST_CASE("hinf_norm of first- and second-order systems equals the closed forms", "[hinf]") {
  // k / (s + a): the peak k / a at w = 0.
  const StateSpace first{MatrixXd::Constant(1, 1, -2.0), MatrixXd::Constant(1, 1, 3.0), MatrixXd::Constant(1, 1, 1.0),
                         MatrixXd::Zero(1, 1), 0.0};
  const auto h1 = sdtk::hinf_norm(first);
  CHECK(h1.outcome == sdtk::HinfOutcome::kFinite);
  CHECK(h1.norm == Approx(1.5).epsilon(1e-12));
  CHECK(h1.peak_frequency_rad_s == 0.0);
  // wn^2 / (s^2 + 2 zeta wn s + wn^2): 1 / (2 zeta sqrt(1 - zeta^2)) at wn sqrt(1 - 2 zeta^2).
  for (const double zeta : {0.5, 0.1, 1e-3}) {
    const double wn = 7.0;
    MatrixXd A(2, 2), B(2, 1), C(1, 2);
    A << 0, 1, -wn * wn, -2 * zeta * wn;
    B << 0, wn * wn;
    C << 1, 0;
    const auto h = sdtk::hinf_norm({A, B, C, MatrixXd::Zero(1, 1), 0.0});
    INFO("zeta = " << zeta);
    CHECK(h.norm == Approx(1.0 / (2 * zeta * std::sqrt(1 - zeta * zeta))).epsilon(2e-10));
    CHECK(h.peak_frequency_rad_s == Approx(wn * std::sqrt(1 - 2 * zeta * zeta)).epsilon(1e-4));
  }
  // s / (s + 1) = 1 - 1 / (s + 1): the supremum 1 as w -> infinity.
  const StateSpace high_pass{MatrixXd::Constant(1, 1, -1.0), MatrixXd::Constant(1, 1, 1.0),
                             MatrixXd::Constant(1, 1, -1.0), MatrixXd::Constant(1, 1, 1.0), 0.0};
  const auto hp = sdtk::hinf_norm(high_pass);
  CHECK(hp.norm == Approx(1.0).epsilon(1e-12));
  CHECK(std::isinf(hp.peak_frequency_rad_s));
}

TEST_CASE("hinf_norm of discrete first-order systems peaks at theta = 0 or pi", "[hinf]") {
  const double ts = 0.01;
  for (const double a : {0.8, -0.8}) {
    // b / (z - a): |G| = b / |e^{j theta} - a|, largest at theta = 0 (a > 0) or pi (a < 0).
    const auto h = sdtk::hinf_norm({MatrixXd::Constant(1, 1, a), MatrixXd::Constant(1, 1, 0.5),
                                    MatrixXd::Constant(1, 1, 1.0), MatrixXd::Zero(1, 1), ts});
    INFO("a = " << a);
    CHECK(h.norm == Approx(0.5 / (1 - std::abs(a))).epsilon(1e-11));
    CHECK(h.peak_frequency_rad_s == Approx(a > 0 ? 0.0 : std::numbers::pi / ts).margin(1e-6));
  }
}

TEST_CASE("hinf_norm matches AB13DD on random MIMO systems and bounds a frequency grid", "[hinf]") {
  std::mt19937 rng(31);
  for (const double ts : {0.0, 0.05}) {
    for (auto [n, m, p] : {std::tuple{2, 1, 1}, {4, 2, 3}, {8, 3, 2}, {15, 2, 2}, {30, 4, 3}}) {
      const StateSpace sys = random_stable(rng, n, m, p, ts);
      const auto h = sdtk::hinf_norm(sys);
      const Reference ref = ab13dd(sys);
      INFO("Ts = " << ts << ", n = " << n << ": ours " << h.norm << " at " << h.peak_frequency_rad_s << ", AB13DD "
                   << ref.norm << " at " << ref.frequency);
      REQUIRE(h.outcome == sdtk::HinfOutcome::kFinite);
      CHECK(h.norm == Approx(ref.norm).epsilon(1e-9));
      // The norm is attained at the reported frequency and no grid point exceeds it.
      const auto at = [&](double w) {
        return sigma_at(sys, ts == 0.0 ? std::complex<double>(0.0, w) : std::polar(1.0, w * ts));
      };
      if (std::isfinite(h.peak_frequency_rad_s)) CHECK(at(h.peak_frequency_rad_s) == Approx(h.norm).epsilon(1e-12));
      const double w_max = ts == 0.0 ? 1e3 : std::numbers::pi / ts;
      for (int k = 0; k <= 400; ++k) {
        const double w = ts == 0.0 ? 1e-3 * std::pow(1e6, k / 400.0) : w_max * k / 400.0;
        CHECK(at(w) <= h.norm * (1 + 1e-10));
      }
    }
  }
}

TEST_CASE("hinf_norm reports unstable systems as infinite and static gains as sigma_max(D)", "[hinf]") {
  const StateSpace integrator{MatrixXd::Zero(1, 1), MatrixXd::Ones(1, 1), MatrixXd::Ones(1, 1), MatrixXd::Zero(1, 1),
                              0.0};
  const auto h = sdtk::hinf_norm(integrator);
  CHECK(h.outcome == sdtk::HinfOutcome::kUnstable);
  CHECK(std::isinf(h.norm));
  CHECK_THAT(h.reason, Catch::Contains("unstable"));
  const StateSpace outside{MatrixXd::Constant(1, 1, 1.01), MatrixXd::Ones(1, 1), MatrixXd::Ones(1, 1),
                           MatrixXd::Zero(1, 1), 0.1};
  CHECK(sdtk::hinf_norm(outside).outcome == sdtk::HinfOutcome::kUnstable);
  MatrixXd D(2, 2);
  D << 3, 0, 0, 4;
  const auto g = sdtk::hinf_norm({MatrixXd(0, 0), MatrixXd(0, 2), MatrixXd(2, 0), D, 0.0});
  CHECK(g.norm == Approx(4.0));
  CHECK_THROWS_AS(sdtk::hinf_norm(integrator, {.tolerance = 0.5}), sdtk::InputError);
}
