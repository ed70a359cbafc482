// Size dispatch of the doubling kernel: fixed-size instantiations for n <= 8 with one input
// (the lab's subsystems: X, Y with 5 states, Z and yaw with 2; each size costs compile time),
// dynamic size otherwise.
#include "doubling_kernel.h"

namespace sdtk::doubling {

template struct Kernel<2, 1>;  // declared extern in doubling_kernel.h (riccati_doubling.cpp uses them)
template struct Kernel<5, 1>;

namespace {

using Eigen::MatrixXd;
using Fn = Attempt (*)(Equation, const MatrixXd&, const MatrixXd&, const MatrixXd&, const MatrixXd&,
                       const MatrixXd&);

template <int N, int M>
Attempt fixed(Equation eq, const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
              const MatrixXd& S) {
  return solve<N, M>(eq, Eigen::Matrix<double, N, N>(A), Eigen::Matrix<double, N, M>(B),
                     Eigen::Matrix<double, N, N>(Q), Eigen::Matrix<double, M, M>(R), Eigen::Matrix<double, N, M>(S));
}

template <int N, int M>
constexpr Fn entry() {
  if constexpr (M <= N) return &fixed<N, M>;
  return nullptr;
}

#define SDTK_FIXED_ROW(N) {nullptr, entry<N, 1>()}
constexpr int kMaxN = 8, kMaxM = 1;
constexpr Fn kTable[kMaxN + 1][kMaxM + 1] = {{},
                                              SDTK_FIXED_ROW(1),
                                              SDTK_FIXED_ROW(2),
                                              SDTK_FIXED_ROW(3),
                                              SDTK_FIXED_ROW(4),
                                              SDTK_FIXED_ROW(5),
                                              SDTK_FIXED_ROW(6),
                                              SDTK_FIXED_ROW(7),
                                              SDTK_FIXED_ROW(8)};
#undef SDTK_FIXED_ROW

}  // namespace

Attempt solve_any_size(Equation eq, const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                       const MatrixXd& S) {
  const auto n = A.rows(), m = B.cols();
  if (n <= kMaxN && m <= kMaxM && kTable[n][m] != nullptr) return kTable[n][m](eq, A, B, Q, R, S);
  return solve<Eigen::Dynamic, Eigen::Dynamic>(eq, A, B, Q, R, S);
}

}  // namespace sdtk::doubling
