#include "sdtk/synthesis/h2.h"

#include <cmath>
#include <fmt/format.h>

#include "sdtk/synthesis/lyapunov.h"

namespace sdtk {
namespace {

constexpr double kRankTolerance = 1e-10;
constexpr double kBoundaryTolerance = 1e-8;
constexpr double kGammaAgreement = 1e-6;  // relative

double norm_scale(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) { return std::max({1.0, a.norm(), b.norm()}); }

// A restricted to the uncontrollable subspace of (A, B) (its eigenvalues are the
// uncontrollable modes), from the orthogonal controllability staircase: each step splits off the
// directions that B (or the coupling from the part already reached) excites, with SVD rank
// decisions at `tol`. Empty when (A, B) is controllable.
Eigen::MatrixXd uncontrollable_block(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double tol) {
  Eigen::MatrixXd a = A, b = B;
  while (a.rows() > 0) {
    if (b.cols() == 0) return a;
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(b, Eigen::ComputeFullU);
    const Eigen::VectorXd& s = svd.singularValues();
    Eigen::Index rank = 0;
    while (rank < s.size() && s(rank) > tol) ++rank;
    if (rank == 0) return a;
    if (rank == a.rows()) break;
    const Eigen::MatrixXd t = svd.matrixU().transpose() * a * svd.matrixU();
    const Eigen::Index rest = a.rows() - rank;
    b = t.bottomLeftCorner(rest, rank);
    a = t.bottomRightCorner(rest, rest);
  }
  return Eigen::MatrixXd(0, 0);
}

std::string format_mode(std::complex<double> s) {
  return s.imag() == 0.0 ? fmt::format("{:.6g}", s.real()) : fmt::format("{:.6g}{:+.6g}i", s.real(), s.imag());
}

// The point of the stability boundary nearest to s.
std::complex<double> nearest_boundary_point(std::complex<double> s, bool discrete) {
  if (!discrete) return {0.0, s.imag()};
  return std::abs(s) == 0.0 ? std::complex<double>(1.0, 0.0) : s / std::abs(s);
}

// A mode of `a` (a block of uncontrollable or unobservable modes) on the stability boundary, or
// "" when there is none. Tested by the smallest singular value of a - mu I at the boundary point
// mu nearest each computed eigenvalue: unlike the computed eigenvalues themselves, which scatter
// by eps^(1/k) around a k-fold defective eigenvalue (the integrator chain of the QBall), this
// stays small for a Jordan block on the boundary.
std::string boundary_mode(const Eigen::MatrixXd& a, bool discrete, double scale) {
  if (a.size() == 0) return "";
  const Eigen::VectorXcd eig = a.eigenvalues();
  for (Eigen::Index i = 0; i < eig.size(); ++i) {
    const std::complex<double> mu = nearest_boundary_point(eig(i), discrete);
    const Eigen::MatrixXcd shifted =
        a.cast<std::complex<double>>() - mu * Eigen::MatrixXcd::Identity(a.rows(), a.rows());
    const Eigen::VectorXd s = Eigen::JacobiSVD<Eigen::MatrixXcd>(shifted).singularValues();
    if (s(s.size() - 1) <= kBoundaryTolerance * scale) return format_mode(mu);
  }
  return "";
}

// A mode of `a` that is not asymptotically stable (outside or on the boundary), or "".
std::string unstable_mode(const Eigen::MatrixXd& a, bool discrete, double scale) {
  if (a.size() == 0) return "";
  const Eigen::VectorXcd eig = a.eigenvalues();
  for (Eigen::Index i = 0; i < eig.size(); ++i) {
    if (discrete ? std::abs(eig(i)) > 1.0 : eig(i).real() > 0.0) return format_mode(eig(i));
  }
  return boundary_mode(a, discrete, scale);
}

bool full_rank(const Eigen::MatrixXd& m, bool columns) {
  if (columns ? m.rows() < m.cols() : m.cols() < m.rows()) return false;
  if (m.size() == 0) return true;
  const Eigen::VectorXd s = Eigen::JacobiSVD<Eigen::MatrixXd>(m).singularValues();
  return s(s.size() - 1) > kRankTolerance * std::max(s(0), std::numeric_limits<double>::min());
}

Eigen::MatrixXd symmetric(const Eigen::MatrixXd& m) { return 0.5 * (m + m.transpose()); }

RiccatiSolution solve(bool discrete, const char* which, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                      const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R, const Eigen::MatrixXd& S) {
  try {
    return discrete ? dare(A, B, Q, R, S) : care(A, B, Q, R, S);
  } catch (const RiccatiError& e) {
    throw RiccatiError(e.failure(), fmt::format("H2 {} Riccati equation (5.60): {}", which, e.what()));
  }
}

}  // namespace

int assumption_number(H2Failure f) {
  switch (f) {
    case H2Failure::kD11NonZero: return 1;
    case H2Failure::kNotStabilizable:
    case H2Failure::kNotDetectable: return 3;
    case H2Failure::kD12RankDeficient:
    case H2Failure::kD21RankDeficient: return 4;
    case H2Failure::kControlZeroOnBoundary:
    case H2Failure::kSensorZeroOnBoundary: return 5;
  }
  return 0;
}

void check_h2_assumptions(const GeneralizedPlant& p) {
  p.validate();
  const bool discrete = p.is_discrete();
  auto fail = [](H2Failure f, const std::string& detail) {
    throw H2AssumptionError(f, fmt::format("H2 synthesis: {}{}", to_string(f), detail));
  };
  if (!discrete && p.D11.size() > 0 && p.D11.cwiseAbs().maxCoeff() != 0.0)
    fail(H2Failure::kD11NonZero, fmt::format(" (max |D11| = {:.3g})", p.D11.cwiseAbs().maxCoeff()));

  const double scale = norm_scale(p.A, p.B2);
  if (auto m = unstable_mode(uncontrollable_block(p.A, p.B2, kRankTolerance * scale), discrete, scale); !m.empty())
    fail(H2Failure::kNotStabilizable, fmt::format(" (uncontrollable mode {})", m));
  const double obs_scale = norm_scale(p.A, p.C2);
  if (auto m = unstable_mode(uncontrollable_block(p.A.transpose(), p.C2.transpose(), kRankTolerance * obs_scale),
                             discrete, obs_scale);
      !m.empty())
    fail(H2Failure::kNotDetectable, fmt::format(" (unobservable mode {})", m));

  if (!full_rank(p.D12, true)) fail(H2Failure::kD12RankDeficient, "");
  if (!full_rank(p.D21, false)) fail(H2Failure::kD21RankDeficient, "");

  // With D12 of full column rank, [A - sI, B2; C1, D12] has full column rank exactly where
  // (C1~, A~) is observable, A~ = A - B2 R1^-1 D12'C1, C1~ = (I - D12 R1^-1 D12') C1;
  // dually for the sensor side with D21 of full row rank.
  const Eigen::MatrixXd R1 = p.D12.transpose() * p.D12;
  const Eigen::MatrixXd gain_x = R1.ldlt().solve(p.D12.transpose() * p.C1);
  const Eigen::MatrixXd Ax = p.A - p.B2 * gain_x;
  const Eigen::MatrixXd Cx = p.C1 - p.D12 * gain_x;
  const double x_scale = norm_scale(Ax, Cx);
  if (auto m = boundary_mode(uncontrollable_block(Ax.transpose(), Cx.transpose(), kRankTolerance * x_scale), discrete,
                             x_scale);
      !m.empty())
    fail(H2Failure::kControlZeroOnBoundary, fmt::format(" (invariant zero {})", m));

  const Eigen::MatrixXd R2 = p.D21 * p.D21.transpose();
  const Eigen::MatrixXd gain_y = R2.ldlt().solve(p.D21 * p.B1.transpose()).transpose();
  const Eigen::MatrixXd Ay = p.A - gain_y * p.C2;
  const Eigen::MatrixXd By = p.B1 - gain_y * p.D21;
  const double y_scale = norm_scale(Ay, By);
  if (auto m = boundary_mode(uncontrollable_block(Ay, By, kRankTolerance * y_scale), discrete, y_scale); !m.empty())
    fail(H2Failure::kSensorZeroOnBoundary, fmt::format(" (invariant zero {})", m));
}

H2Design h2_synthesis(const GeneralizedPlant& p, DiscreteH2Form form) {
  check_h2_assumptions(p);
  const bool discrete = p.is_discrete();
  H2Design d;
  d.x = solve(discrete, "X", p.A, p.B2, symmetric(p.C1.transpose() * p.C1), symmetric(p.D12.transpose() * p.D12),
              p.C1.transpose() * p.D12);
  d.y = solve(discrete, "Y", p.A.transpose(), p.C2.transpose(), symmetric(p.B1 * p.B1.transpose()),
              symmetric(p.D21 * p.D21.transpose()), p.B1 * p.D21.transpose());
  d.F = -d.x.K;
  d.L = -d.y.K.transpose();

  const Eigen::MatrixXd& X = d.x.X;
  const Eigen::MatrixXd& Y = d.y.X;
  const bool current = discrete && form == DiscreteH2Form::kCurrent;
  const Eigen::MatrixXd Rx = p.D12.transpose() * p.D12 + (discrete ? Eigen::MatrixXd(p.B2.transpose() * X * p.B2)
                                                                   : Eigen::MatrixXd::Zero(p.controls(), p.controls()));
  Eigen::MatrixXd F0;
  if (current) {
    // R_x and C2 Y C2' + D21 D21' are positive definite when the DAREs were solvable.
    F0 = -Rx.ldlt().solve(p.B2.transpose() * X * p.B1 + p.D12.transpose() * p.D11);
    const Eigen::MatrixXd innovation = p.C2 * Y * p.C2.transpose() + p.D21 * p.D21.transpose();
    d.L0 = innovation.ldlt().solve((d.F * Y * p.C2.transpose() + F0 * p.D21.transpose()).transpose()).transpose();
  }

  StateSpace& k = d.controller;
  k.A = p.A + p.B2 * d.F + d.L * p.C2;
  k.B = -d.L;
  k.C = d.F;
  k.D = Eigen::MatrixXd::Zero(p.controls(), p.measurements());
  if (current) {
    k.A -= p.B2 * d.L0 * p.C2;
    k.B += p.B2 * d.L0;
    k.C -= d.L0 * p.C2;
    k.D = d.L0;
  }
  k.Ts = p.Ts;

  // The controller above is designed for the measurement y - D22 u; its closed loop with the
  // plant with D22 removed is the closed loop of the loop-shifted controller with the plant.
  GeneralizedPlant shifted = p;
  shifted.D22.setZero();
  const StateSpace cl = closed_loop(shifted, k);
  d.closed_loop_eigenvalues = cl.A.eigenvalues();
  std::string reason;
  d.gamma = h2_norm(cl, &reason);
  if (!std::isfinite(d.gamma))
    throw NumericalError("H2 synthesis: the closed loop (5.61) of the DGKF controller has no finite H2 norm: " +
                         reason);

  double gamma2 = (p.B1.transpose() * X * p.B1).trace();
  if (discrete) gamma2 += (p.D11.transpose() * p.D11).trace();
  if (current) {
    const Eigen::MatrixXd state_part = d.L0 * p.C2 - d.F, noise_part = d.L0 * p.D21 - F0;
    gamma2 += (Rx * (state_part * Y * state_part.transpose() + noise_part * noise_part.transpose())).trace() -
              (F0.transpose() * Rx * F0).trace();
  } else {
    gamma2 += (Rx * d.F * Y * d.F.transpose()).trace();
  }
  d.gamma_riccati = std::sqrt(std::max(gamma2, 0.0));
  // The two routes to gamma share only X and Y; a disagreement means one of them is inaccurate.
  if (std::abs(d.gamma - d.gamma_riccati) > kGammaAgreement * d.gamma)
    throw NumericalError(
        fmt::format("H2 synthesis: gamma from the closed-loop Gramian ({:.12g}) and from the "
                    "Riccati formula ({:.12g}) disagree; X or Y is inaccurate (residuals {:.3g}, "
                    "{:.3g})",
                    d.gamma, d.gamma_riccati, d.x.relative_residual, d.y.relative_residual));

  if (p.D22.size() > 0 && p.D22.cwiseAbs().maxCoeff() != 0.0) {
    // u = Ck xk + Dk (y - D22 u)  =>  u = S (Ck xk + Dk y) with S = (I + Dk D22)^-1.
    const Eigen::MatrixXd S =
        (Eigen::MatrixXd::Identity(p.controls(), p.controls()) + k.D * p.D22).partialPivLu().inverse();
    const Eigen::MatrixXd Cs = S * k.C, Ds = S * k.D;
    k.A -= k.B * p.D22 * Cs;
    k.B -= k.B * p.D22 * Ds;
    k.C = Cs;
    k.D = Ds;
    d.loop_shifted = true;
  }
  return d;
}

StateSpace closed_loop_with_d22(const GeneralizedPlant& plant, const StateSpace& controller) {
  plant.validate();
  controller.validate("controller");
  if (plant.D22.size() == 0 || plant.D22.cwiseAbs().maxCoeff() == 0.0 || controller.D.size() == 0)
    return closed_loop(plant, controller);
  if (controller.inputs() != plant.measurements() || controller.outputs() != plant.controls())
    return closed_loop(plant, controller);  // throws the dimension error
  const Eigen::Index m = plant.controls();
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(Eigen::MatrixXd::Identity(m, m) - controller.D * plant.D22);
  if (!(lu.rcond() > 1e-12))
    throw NumericalError(
        fmt::format("closed loop: I - Dk D22 is singular (rcond {:.3g}); the loop of the "
                    "controller and the plant is not well posed",
                    lu.rcond()));
  StateSpace k = controller;
  const Eigen::MatrixXd Cs = lu.solve(controller.C), Ds = lu.solve(controller.D);
  k.A = controller.A + controller.B * plant.D22 * Cs;
  k.B = controller.B + controller.B * plant.D22 * Ds;
  k.C = Cs;
  k.D = Ds;
  GeneralizedPlant shifted = plant;
  shifted.D22.setZero();
  return closed_loop(shifted, k);
}

}  // namespace sdtk
