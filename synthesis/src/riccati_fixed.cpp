// Size dispatch of the doubling kernel: fixed-size instantiations for the QBall-X4's
// subsystems, (n, m) = (5, 1) (X, Y) and (2, 1) (Z, yaw); each size costs compile time.
// Other sizes up to kMaxStackSize run the kernel on stack storage, larger ones on the heap.
#include "doubling_kernel.h"

namespace sdtk::doubling {

template struct Kernel<2, 1>;  // declared extern in doubling_kernel.h (riccati_doubling.cpp uses them)
template struct Kernel<5, 1>;
template struct Kernel<Eigen::Dynamic, Eigen::Dynamic, kMaxStackSize, kMaxStackSize>;

namespace {

using Eigen::MatrixXd;

template <int N, int M, int MaxN = N, int MaxM = M>
Attempt fixed(Equation eq, const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
              const MatrixXd& S) {
  return solve<N, M, MaxN, MaxM>(eq, Mat<N, N, MaxN, MaxN>(A), Mat<N, M, MaxN, MaxM>(B), Mat<N, N, MaxN, MaxN>(Q),
                                 Mat<M, M, MaxM, MaxM>(R), Mat<N, M, MaxN, MaxM>(S));
}

}  // namespace

Attempt solve_any_size(Equation eq, const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                       const MatrixXd& S) {
  const auto n = A.rows(), m = B.cols();
  if (n == 2 && m == 1) return fixed<2, 1>(eq, A, B, Q, R, S);
  if (n == 5 && m == 1) return fixed<5, 1>(eq, A, B, Q, R, S);
  if (n <= kMaxStackSize && m <= kMaxStackSize)
    return fixed<Eigen::Dynamic, Eigen::Dynamic, kMaxStackSize, kMaxStackSize>(eq, A, B, Q, R, S);
  return solve<Eigen::Dynamic, Eigen::Dynamic>(eq, A, B, Q, R, S);
}

}  // namespace sdtk::doubling
