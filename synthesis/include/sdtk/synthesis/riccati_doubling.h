#pragma once
// The stabilizing Riccati solution by the structured doubling algorithm (SDA; [ChuFanLin2005])
// for E = I, polished by Newton steps. care / dare (riccati.h) use the same kernel as
// their default path and fall back to their QZ solver; these functions give the doubling alone
// and refuse anything they cannot verify, so a caller may catch RiccatiError and use care / dare.
//
//   DARE  A'XA - X - (A'XB + S)(R + B'XB)^-1 (B'XA + S') + Q = 0,  K = (R + B'XB)^-1 (B'XA + S')
//   CARE  A'X + XA - (XB + S) R^-1 (B'X + S') + Q = 0,             K = R^-1 (B'X + S')
//
// Method: the cross term is removed first (A - B R^-1 S', Q - S R^-1 S'), G = B R^-1 B' (LLT of
// R). DARE: A_0 = A, G_0 = G, H_0 = Q and, with W = I + G_k H_k (LU solves, no inverse),
//   A_{k+1} = A_k W^-1 A_k,  G_{k+1} = G_k + A_k W^-1 G_k A_k',  H_{k+1} = H_k + A_k' H_k W^-1 A_k,
// until ||H_{k+1} - H_k||_F <= 1e-9 ||H_{k+1}||_F (H_k -> X quadratically, so the error is then
// about the square of that). CARE: the Hamiltonian is mapped to a symplectic pencil by the
// Cayley transform with gamma = max(1, max_i |A_ii|, ||A||_F / sqrt(n)), then the same
// iteration. Then up to two Newton steps ([Hewer1971] / [Kleinman1968]) on the true residual, each
// correction from a Smith iteration (CARE: after a Cayley transform of the closed loop), kept
// only if it lowers the residual. The work is done in fixed-size Eigen matrices for (n, m) =
// (2, 1) and (5, 1) and in dynamic-size ones on stack storage for n, m <= 20 (in both, the
// kernel allocates nothing on the heap but the result it copies out; these entry points add a
// fixed number for their dynamic inputs' copies and R's check, 12 in all per solve, whatever the
// doublings and Newton steps: docs/riccati.md, Session 10), in heap-allocated ones above.
//
// Preconditions (each checked, RiccatiError with the matching RiccatiFailure): A n x n, B n x m,
// Q n x n, R m x m, S n x m (empty S means 0); all finite (kNonFinite); Q and R symmetric
// (kNotSymmetric); R positive definite (kRNotPositiveDefinite, also for the DARE). The result
// is verified: more than 60 doublings, a singular W, a relative residual
// (dare_relative_residual / care_relative_residual) above 1e-10 or a closed loop that is not
// strictly stable (sqrt(eps) margin) all throw RiccatiError(kNoStabilizingSolution): this is how
// a non-stabilizable (A, B) or eigenvalues on the stability boundary show up here.
// The solution's rcond is that of riccati.h (doubling path), its method kDoubling.
#include <Eigen/Dense>

#include "sdtk/synthesis/riccati.h"

namespace sdtk {

/// Stabilizing DARE solution by SDA (see above). Throws RiccatiError.
RiccatiSolution dare_doubling(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                              const Eigen::Ref<const Eigen::MatrixXd>& S = Eigen::MatrixXd());

/// Stabilizing CARE solution by Cayley transform and SDA (see above). Throws RiccatiError.
RiccatiSolution care_doubling(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                              const Eigen::Ref<const Eigen::MatrixXd>& S = Eigen::MatrixXd());

/// Fixed-size entry points (no conversion from dynamic matrices), same results and errors.
/// Instantiated for (N, M) = (2, 1) and (5, 1) (the QBall-X4 5-state model); the dynamic-size
/// functions above dispatch to the fixed-size kernel themselves for these sizes.
template <int N, int M>
RiccatiSolution dare_doubling_fixed(const Eigen::Matrix<double, N, N>& A, const Eigen::Matrix<double, N, M>& B,
                                    const Eigen::Matrix<double, N, N>& Q, const Eigen::Matrix<double, M, M>& R,
                                    const Eigen::Matrix<double, N, M>& S = Eigen::Matrix<double, N, M>::Zero());
template <int N, int M>
RiccatiSolution care_doubling_fixed(const Eigen::Matrix<double, N, N>& A, const Eigen::Matrix<double, N, M>& B,
                                    const Eigen::Matrix<double, N, N>& Q, const Eigen::Matrix<double, M, M>& R,
                                    const Eigen::Matrix<double, N, M>& S = Eigen::Matrix<double, N, M>::Zero());

#define SDTK_DOUBLING_SIZE(N, M)                                                                                  \
  extern template RiccatiSolution dare_doubling_fixed<N, M>(                                                      \
      const Eigen::Matrix<double, N, N>&, const Eigen::Matrix<double, N, M>&, const Eigen::Matrix<double, N, N>&, \
      const Eigen::Matrix<double, M, M>&, const Eigen::Matrix<double, N, M>&);                                    \
  extern template RiccatiSolution care_doubling_fixed<N, M>(                                                      \
      const Eigen::Matrix<double, N, N>&, const Eigen::Matrix<double, N, M>&, const Eigen::Matrix<double, N, N>&, \
      const Eigen::Matrix<double, M, M>&, const Eigen::Matrix<double, N, M>&);
SDTK_DOUBLING_SIZE(2, 1)
SDTK_DOUBLING_SIZE(5, 1)
#undef SDTK_DOUBLING_SIZE

}  // namespace sdtk
