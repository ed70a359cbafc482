#include "sdtk/discretize/van_loan.h"

#include <fmt/format.h>

#include <cmath>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>

#include "sdtk/model/error.h"
#include "sdtk/model/state_space.h"

namespace sdtk {

namespace {

void require_shape(const Eigen::Ref<const Eigen::MatrixXd>& M, Eigen::Index rows, Eigen::Index cols,
                   const char* fn, const char* name) {
  if (M.rows() != rows || M.cols() != cols)
    throw InputError(fmt::format("{}: {} is {}x{}, expected {}x{}", fn, name, M.rows(), M.cols(), rows, cols));
  if (!all_finite(M)) throw InputError(fmt::format("{}: {} has a non-finite entry", fn, name));
}

void require_period(double Ts, const char* fn) {
  if (!std::isfinite(Ts) || Ts <= 0.0) throw InputError(fmt::format("{}: Ts = {} s must be positive and finite", fn, Ts));
}

Eigen::MatrixXd symmetric_part(const Eigen::MatrixXd& M) { return 0.5 * (M + M.transpose()); }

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
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(2 * k, 2 * k);
  M.topLeftCorner(k, k) = -F.transpose() * Ts;
  M.topRightCorner(k, k) = W * Ts;
  M.bottomRightCorner(k, k) = F * Ts;
  const Eigen::MatrixXd E = M.exp();
  const Eigen::MatrixXd Phi = E.bottomRightCorner(k, k);  // e^{F Ts}
  const Eigen::MatrixXd cost = symmetric_part(Phi.transpose() * E.topRightCorner(k, k));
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
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  M.topLeftCorner(n, n) = -A * Ts;
  M.topRightCorner(n, n) = G * symmetric_part(Qn) * G.transpose() * Ts;
  M.bottomRightCorner(n, n) = A.transpose() * Ts;
  const Eigen::MatrixXd E = M.exp();
  const Eigen::MatrixXd Ad = E.bottomRightCorner(n, n).transpose();
  return {Ad, symmetric_part(Ad * E.topRightCorner(n, n))};
}

}  // namespace sdtk
