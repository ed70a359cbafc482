#include "sdtk/discretize/van_loan.h"

#include <fmt/format.h>

#include <cmath>
#include <string>

#include "sdtk/discretize/matrix_functions.h"
#include "sdtk/model/error.h"
#include "sdtk/model/state_space.h"

namespace sdtk {

namespace {

void require_shape(const Eigen::Ref<const Eigen::MatrixXd>& M, Eigen::Index rows, Eigen::Index cols, const char* fn,
                   const char* name) {
  if (M.rows() != rows || M.cols() != cols)
    throw InputError(fmt::format("{}: {} is {}x{}, expected {}x{}", fn, name, M.rows(), M.cols(), rows, cols));
  if (!all_finite(M)) throw InputError(fmt::format("{}: {} has a non-finite entry", fn, name));
}

void require_period(double Ts, const char* fn) {
  if (!std::isfinite(Ts) || Ts <= 0.0)
    throw InputError(fmt::format("{}: Ts = {} s must be positive and finite", fn, Ts));
}

Eigen::MatrixXd symmetric_part(const Eigen::MatrixXd& M) { return 0.5 * (M + M.transpose()); }

/// Halvings that bring ||A||_1 Ts to at most 1: the block exponential contains e^{-A Ts},
/// which overflows for stiff A (e^{+200} at -1e4 1/s, 20 ms), so the integral is taken
/// over Ts / 2^k and doubled k times.
int halvings(const Eigen::Ref<const Eigen::MatrixXd>& A, double Ts) {
  const double size = A.cwiseAbs().colwise().sum().maxCoeff() * Ts;
  return size > 1.0 ? static_cast<int>(std::ceil(std::log2(size))) : 0;
}

}  // namespace

SampledCost van_loan_cost(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                          const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                          const Eigen::Ref<const Eigen::MatrixXd>& N, double Ts) {
  const auto n = A.rows(), m = B.cols();
  require_shape(A, n, n, "van_loan_cost", "A");
  require_shape(B, n, m, "van_loan_cost", "B");
  require_shape(Q, n, n, "van_loan_cost", "Q");
  require_shape(R, m, m, "van_loan_cost", "R");
  if (N.size() != 0) require_shape(N, n, m, "van_loan_cost", "N");
  require_period(Ts, "van_loan_cost");
  const auto k = n + m;
  Eigen::MatrixXd F = Eigen::MatrixXd::Zero(k, k), W(k, k);
  F.topLeftCorner(n, n) = A;
  F.topRightCorner(n, m) = B;
  const Eigen::MatrixXd Nm = N.size() != 0 ? Eigen::MatrixXd(N) : Eigen::MatrixXd::Zero(n, m);
  W << symmetric_part(Q), Nm, Nm.transpose(), symmetric_part(R);
  const int doublings = halvings(F, Ts);
  const double h = std::ldexp(Ts, -doublings);
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(2 * k, 2 * k);
  M.topLeftCorner(k, k) = -F.transpose() * h;
  M.topRightCorner(k, k) = W * h;
  M.bottomRightCorner(k, k) = F * h;
  const Eigen::MatrixXd E = matrix_exponential(M);
  Eigen::MatrixXd Phi = E.bottomRightCorner(k, k);  // e^{F h}
  Eigen::MatrixXd cost = symmetric_part(Phi.transpose() * E.topRightCorner(k, k));
  // int_0^{2h} = int_0^h + e^{F'h} (int_0^h) e^{Fh}.
  for (int i = 0; i < doublings; ++i) {
    cost = symmetric_part(cost + Phi.transpose() * cost * Phi);
    Phi = Phi * Phi;
  }
  return {Phi.topLeftCorner(n, n), Phi.topRightCorner(n, m), cost.topLeftCorner(n, n), cost.bottomRightCorner(m, m),
          cost.topRightCorner(n, m)};
}

SampledNoise van_loan_noise(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& G,
                            const Eigen::Ref<const Eigen::MatrixXd>& Qn, double Ts) {
  const auto n = A.rows(), q = G.cols();
  require_shape(A, n, n, "van_loan_noise", "A");
  require_shape(G, n, q, "van_loan_noise", "G");
  require_shape(Qn, q, q, "van_loan_noise", "Qn");
  require_period(Ts, "van_loan_noise");
  const int doublings = halvings(A, Ts);
  const double h = std::ldexp(Ts, -doublings);
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  M.topLeftCorner(n, n) = -A * h;
  M.topRightCorner(n, n) = G * symmetric_part(Qn) * G.transpose() * h;
  M.bottomRightCorner(n, n) = A.transpose() * h;
  const Eigen::MatrixXd E = matrix_exponential(M);
  Eigen::MatrixXd Ad = E.bottomRightCorner(n, n).transpose();  // e^{A h}
  Eigen::MatrixXd Qd = symmetric_part(Ad * E.topRightCorner(n, n));
  // int_0^{2h} = int_0^h + e^{Ah} (int_0^h) e^{A'h}.
  for (int i = 0; i < doublings; ++i) {
    Qd = symmetric_part(Qd + Ad * Qd * Ad.transpose());
    Ad = Ad * Ad;
  }
  return {Ad, Qd};
}

}  // namespace sdtk
