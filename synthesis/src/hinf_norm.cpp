// H-infinity norm by the Bruinsma-Steinbuch iteration (hinf_norm.h).
#include "sdtk/synthesis/hinf_norm.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <numbers>
#include <vector>

#include "sdtk/model/error.h"

namespace sdtk {
namespace {

using Eigen::Index;
using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using Complex = std::complex<double>;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMaxIterations = 50;

struct Peak {
  double gamma = 0;
  double omega = 0;  ///< rad/s of the continuous system, may be infinite
  int iterations = 0;
};

double sigma_max(const MatrixXcd& M) {
  if (M.size() == 0) return 0.0;
  return Eigen::JacobiSVD<MatrixXcd>(M).singularValues()(0);
}

/// sigma_max(C (s I - A)^-1 B + D) at s = j omega (omega = inf: sigma_max(D)).
double gain(const StateSpace& sys, double omega) {
  if (std::isinf(omega) || sys.states() == 0) return sigma_max(sys.D.cast<Complex>());
  MatrixXcd M = -sys.A.cast<Complex>();
  M.diagonal().array() += Complex(0.0, omega);
  const MatrixXcd G = sys.C.cast<Complex>() * M.partialPivLu().solve(sys.B.cast<Complex>()) + sys.D.cast<Complex>();
  return sigma_max(G);
}

/// Frequencies to start from (Bruinsma & Steinbuch, section 3): 0, infinity and |lambda| of the
/// poles with the least relative damping (a resonance is where the peak usually is).
std::vector<double> initial_frequencies(const Eigen::VectorXcd& poles) {
  std::vector<double> omegas{0.0, kInf};
  std::vector<std::pair<double, double>> by_damping;  // (relative damping, |lambda|)
  for (const auto& p : poles) {
    const double r = std::abs(p);
    if (r > 0.0) by_damping.emplace_back(std::abs(p.real()) / r, r);
  }
  std::sort(by_damping.begin(), by_damping.end());
  for (std::size_t k = 0; k < by_damping.size() && k < 5; ++k) omegas.push_back(by_damping[k].second);
  return omegas;
}

/// The Hamiltonian H(gamma) of the file comment, gamma > sigma_max(D).
MatrixXd hamiltonian(const StateSpace& sys, double gamma) {
  const Index n = sys.states(), m = sys.inputs(), p = sys.outputs();
  const MatrixXd R = sys.D.transpose() * sys.D - gamma * gamma * MatrixXd::Identity(m, m);
  const MatrixXd S = sys.D * sys.D.transpose() - gamma * gamma * MatrixXd::Identity(p, p);
  const Eigen::LDLT<MatrixXd> r_ldlt(R);
  const MatrixXd Ar = sys.A - sys.B * r_ldlt.solve(sys.D.transpose() * sys.C);
  MatrixXd H(2 * n, 2 * n);
  H.topLeftCorner(n, n) = Ar;
  H.topRightCorner(n, n) = -gamma * sys.B * r_ldlt.solve(sys.B.transpose());
  H.bottomLeftCorner(n, n) = gamma * sys.C.transpose() * Eigen::LDLT<MatrixXd>(S).solve(sys.C);
  H.bottomRightCorner(n, n) = -Ar.transpose();
  return H;
}

/// The non-negative frequencies w of the eigenvalues j w of H on the imaginary axis, sorted.
/// The test is loose (1e-6 relative): a stable eigenvalue taken for an imaginary one only costs
/// an evaluation at a midpoint, a missed one would end the iteration early.
std::vector<double> imaginary_frequencies(const MatrixXd& H) {
  const Eigen::VectorXcd lambda = Eigen::EigenSolver<MatrixXd>(H, false).eigenvalues();
  const double h = H.norm();
  std::vector<double> omegas;
  for (const auto& l : lambda)
    if (l.imag() >= 0.0 && std::abs(l.real()) <= 1e-6 * std::abs(l) + 1e-10 * h) omegas.push_back(l.imag());
  std::sort(omegas.begin(), omegas.end());
  return omegas;
}

Peak continuous_peak(const StateSpace& sys, const Eigen::VectorXcd& poles, double tolerance) {
  Peak best;
  for (const double w : initial_frequencies(poles)) {
    const double g = gain(sys, w);
    if (g > best.gamma) best = {g, w, 0};
  }
  if (best.gamma == 0.0) {
    // G vanishes at every start frequency; it vanishes identically unless B and C both act.
    if (sys.B.norm() == 0.0 || sys.C.norm() == 0.0) return best;
    best.gamma = std::numeric_limits<double>::min();
  }
  for (int it = 1; it <= kMaxIterations; ++it) {
    best.iterations = it;
    const std::vector<double> omegas = imaginary_frequencies(hamiltonian(sys, (1.0 + 2.0 * tolerance) * best.gamma));
    if (omegas.empty()) return best;
    const double before = best.gamma;
    std::vector<double> candidates;
    if (omegas.size() == 1) candidates.push_back(omegas.front());
    for (std::size_t k = 0; k + 1 < omegas.size(); ++k) candidates.push_back(0.5 * (omegas[k] + omegas[k + 1]));
    for (const double w : candidates) {
      const double g = gain(sys, w);
      if (g > best.gamma) best = {g, w, it};
    }
    // No progress: the remaining "imaginary" eigenvalues are stable ones close to the axis.
    if (!(best.gamma > (1.0 + tolerance) * before)) return best;
  }
  throw NumericalError(
      fmt::format("hinf_norm: no convergence in {} iterations (tolerance {:.1e})", kMaxIterations, tolerance));
}

/// The continuous system with the same H-infinity norm (z = (1 + s) / (1 - s)).
StateSpace bilinear_to_continuous(const StateSpace& sys) {
  const Index n = sys.states();
  const Eigen::PartialPivLU<MatrixXd> lu(sys.A + MatrixXd::Identity(n, n));
  StateSpace c;
  const MatrixXd inv_B = lu.solve(sys.B);
  c.A = lu.solve(sys.A - MatrixXd::Identity(n, n));
  c.B = std::sqrt(2.0) * inv_B;
  c.C = std::sqrt(2.0) * sys.C * lu.inverse();
  c.D = sys.D - sys.C * inv_B;
  return c;
}

/// sigma_max(G(e^{j theta})) of a discrete system.
double discrete_gain(const StateSpace& sys, double theta) {
  MatrixXcd M = -sys.A.cast<Complex>();
  M.diagonal().array() += std::polar(1.0, theta);
  return sigma_max(sys.C.cast<Complex>() * M.partialPivLu().solve(sys.B.cast<Complex>()) + sys.D.cast<Complex>());
}

}  // namespace

HinfNorm hinf_norm(const StateSpace& sys, const HinfNormOptions& options) {
  sys.validate("hinf_norm");
  if (!(options.tolerance >= 1e-14 && options.tolerance <= 1e-2))
    throw InputError(fmt::format("hinf_norm: tolerance {} is outside [1e-14, 1e-2]", options.tolerance));
  HinfNorm r;
  if (sys.states() == 0) {
    r.norm = sigma_max(sys.D.cast<Complex>());
    return r;
  }
  const Eigen::VectorXcd poles = Eigen::EigenSolver<MatrixXd>(sys.A, false).eigenvalues();
  if (!sys.is_discrete()) {
    const double abscissa = poles.real().maxCoeff();
    if (abscissa >= 0.0) {
      r.outcome = HinfOutcome::kUnstable;
      r.norm = r.peak_frequency_rad_s = kInf;
      r.reason = fmt::format("unstable: a pole has real part {:.6g} >= 0", abscissa);
      return r;
    }
    const Peak peak = continuous_peak(sys, poles, options.tolerance);
    r.norm = peak.gamma;
    r.peak_frequency_rad_s = peak.omega;
    r.iterations = peak.iterations;
    return r;
  }
  const double radius = poles.cwiseAbs().maxCoeff();
  if (radius >= 1.0) {
    r.outcome = HinfOutcome::kUnstable;
    r.norm = r.peak_frequency_rad_s = kInf;
    r.reason = fmt::format("unstable: a pole has magnitude {:.6g} >= 1", radius);
    return r;
  }
  const StateSpace c = bilinear_to_continuous(sys);
  const Peak peak = continuous_peak(c, Eigen::EigenSolver<MatrixXd>(c.A, false).eigenvalues(), options.tolerance);
  const double theta = std::isinf(peak.omega) ? std::numbers::pi : 2.0 * std::atan(peak.omega);
  r.norm = std::max(peak.gamma, discrete_gain(sys, theta));
  r.peak_frequency_rad_s = theta / sys.Ts;
  r.iterations = peak.iterations;
  return r;
}

}  // namespace sdtk
