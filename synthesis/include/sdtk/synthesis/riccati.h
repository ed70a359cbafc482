#pragma once
// Continuous (CARE) and discrete (DARE) algebraic Riccati equations with cross term S and
// descriptor matrix E, solved for the stabilizing solution. Default path (RiccatiMethod::kAuto):
// for E = I and R > 0, structured doubling (riccati_doubling.h; fixed-size Eigen for the
// QBall-X4 sizes (n, m) = (5, 1), (2, 1)) polished by Newton steps and accepted only with a
// relative residual <= max(1e-14, 10 n eps) and a strictly stable closed loop; otherwise, and for
// every other problem, the ordered generalized
// Schur (QZ) decomposition of the extended Hamiltonian / symplectic pencil (LAPACK dgges;
// [ArnoldLaub1984], [VanDooren1981]), with scaling, balancing variants and Newton refinement
// ([Kleinman1968], [Hewer1971]; the better of the two is returned).
//
//   CARE: A'XE + E'XA - (E'XB + S) R^-1 (B'XE + S') + Q = 0,   K = R^-1 (B'XE + S')
//   DARE: A'XA - E'XE - (A'XB + S)(R + B'XB)^-1 (B'XA + S') + Q = 0,
//         K = (R + B'XB)^-1 (B'XA + S')
// The control law is u = -K x; the closed loop is (A - BK, E).
//
// Preconditions (each checked; a violation throws RiccatiError with its failure code):
// square A and E of one order n, B n x m, Q n x n symmetric, R m x m symmetric, S n x m,
// all finite, E nonsingular; for CARE R positive definite; for DARE R may be singular
// (the extended pencil needs no R^-1) but R + B'XB must be nonsingular. (A, B) must be
// stabilizable and the pencil must have no eigenvalues on the stability boundary
// (imaginary axis / unit circle), which with Q - S R^-1 S' >= 0 is detectability. An X whose
// relative residual stays above 1e-10 after refinement is not returned (kIllConditioned, with
// the residual and rcond in the message); nor is one whose closed loop is within rounding of
// the boundary (LAPACK's eigenvalue error bound) or, with R > 0 and Q - S R^-1 S' >= 0, one
// that is not >= 0 (kBoundaryEigenvalues: no stabilizing solution to working precision).
#include <Eigen/Dense>
#include <string>

#include "sdtk/model/enum_names.h"
#include "sdtk/model/error.h"

namespace sdtk {

enum class RiccatiFailure {
  kDimensionMismatch,      ///< a matrix has the wrong shape
  kNonFinite,              ///< NaN or Inf in the data
  kNotSymmetric,           ///< Q or R not symmetric
  kRNotPositiveDefinite,   ///< CARE needs R > 0
  kSingularE,              ///< E is singular
  kNotStabilizable,        ///< (A, B) has an unstable uncontrollable mode
  kNotDetectable,          ///< an unobservable mode on or outside the stability boundary
  kBoundaryEigenvalues,    ///< the pencil has eigenvalues on the imaginary axis / unit circle
  kNoStabilizingSolution,  ///< the stable deflating subspace is not a graph (U11 singular)
  kSingularClosedLoopR,    ///< DARE: R + B'XB is singular
  kIllConditioned,         ///< a stabilizing X was found but no path reaches a relative residual of 1e-10
};

/// The short name of each failure ("not stabilizable", ...), for messages, the Python
/// module's NumericalError.failure and the SLICOT case table (an interface).
inline constexpr EnumNames<RiccatiFailure, 11> kRiccatiFailureNames{
    {{RiccatiFailure::kDimensionMismatch, "dimension mismatch"},
     {RiccatiFailure::kNonFinite, "non-finite data"},
     {RiccatiFailure::kNotSymmetric, "not symmetric"},
     {RiccatiFailure::kRNotPositiveDefinite, "R not positive definite"},
     {RiccatiFailure::kSingularE, "singular E"},
     {RiccatiFailure::kNotStabilizable, "not stabilizable"},
     {RiccatiFailure::kNotDetectable, "not detectable"},
     {RiccatiFailure::kBoundaryEigenvalues, "eigenvalues on the stability boundary"},
     {RiccatiFailure::kNoStabilizingSolution, "no stabilizing solution"},
     {RiccatiFailure::kSingularClosedLoopR, "R + B'XB singular"},
     {RiccatiFailure::kIllConditioned, "ill-conditioned"}}};

/// Short name of a failure, from kRiccatiFailureNames.
inline const char* to_string(RiccatiFailure f) { return enum_name(kRiccatiFailureNames, f); }

class RiccatiError : public NumericalError {
 public:
  RiccatiError(RiccatiFailure failure, const std::string& message) : NumericalError(message), failure_(failure) {}
  RiccatiFailure failure() const { return failure_; }

 private:
  RiccatiFailure failure_;
};

/// How the solution was (or is to be) computed.
enum class RiccatiMethod {
  kAuto,      ///< options only: doubling first where it applies, verified, else QZ
  kDoubling,  ///< structured doubling + Newton polish (E = I, R > 0)
  kSchur,     ///< ordered QZ of the extended pencil + Newton refinement
};

struct RiccatiSolution {
  Eigen::MatrixXd X;                         ///< the stabilizing solution (symmetric)
  Eigen::MatrixXd K;                         ///< the gain, u = -K x
  Eigen::VectorXcd closed_loop_eigenvalues;  ///< eigenvalues of (A - B K, E)
  /// ||F(X)||_F divided by the sum of the Frobenius norms of the terms of F (see
  /// care_relative_residual / dare_relative_residual).
  double relative_residual = 0;
  /// Reciprocal condition of U11, the x-block of an orthonormal basis of the stable deflating
  /// subspace of the scaled problem (X / sigma, sigma = ||Q||_1 + ||R||_1 + ||S||_1): QZ path, the
  /// LAPACK 1-norm estimate; doubling path, exactly sqrt(1 + min|l|^2) / sqrt(1 + max|l|^2) over the
  /// eigenvalues l of X / sigma. Small (say < 1e-8): X is large or ill-determined.
  double rcond = 0;
  RiccatiMethod method = RiccatiMethod::kSchur;  ///< the path that produced X
};

struct RiccatiOptions {
  /// Balance the compressed pencil (LAPACK dggbal) before QZ. When the balanced solve finds no
  /// stabilizing solution or leaves a relative residual above max(1e-14, 10 n eps), the
  /// unbalanced pencil is solved too and the better result kept (balancing helps CAREX 2.1 and
  /// DAREX 2.3 but hurts DAREX 2.4, CAREX 2.2 and 2.4 at small eps). Which precondition fails is
  /// diagnosed only after both variants failed. With balance = false only the unbalanced pencil
  /// is used.
  bool balance = true;
  /// At most this many Newton (Kleinman / Hewer) steps after the Schur solution (0 = none);
  /// a step is kept only if it lowers the relative residual, and refinement stops at the
  /// first step that does not or once the residual is below machine epsilon.
  int refinement_steps = 3;
  /// kAuto: doubling where it applies (E = I, R > 0), verified, QZ otherwise; kSchur: QZ only;
  /// kDoubling: doubling only (RiccatiError(kNoStabilizingSolution) where it does not deliver).
  RiccatiMethod method = RiccatiMethod::kAuto;
};

/// Stabilizing solution of the CARE. Empty S means 0, empty E means I. Throws RiccatiError.
RiccatiSolution care(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                     const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                     const Eigen::Ref<const Eigen::MatrixXd>& S = Eigen::MatrixXd(),
                     const Eigen::Ref<const Eigen::MatrixXd>& E = Eigen::MatrixXd(),
                     const RiccatiOptions& options = {});

/// Stabilizing solution of the DARE. Empty S means 0, empty E means I. Throws RiccatiError.
RiccatiSolution dare(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                     const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                     const Eigen::Ref<const Eigen::MatrixXd>& S = Eigen::MatrixXd(),
                     const Eigen::Ref<const Eigen::MatrixXd>& E = Eigen::MatrixXd(),
                     const RiccatiOptions& options = {});

/// Residual matrices F(X) of the equations above (for tests and reports). Same preconditions on
/// the data as care / dare (RiccatiError otherwise); X must be n x n. dare_residual throws
/// kSingularClosedLoopR when R + B'XB is singular.
Eigen::MatrixXd care_residual(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                              const Eigen::Ref<const Eigen::MatrixXd>& S, const Eigen::Ref<const Eigen::MatrixXd>& E,
                              const Eigen::Ref<const Eigen::MatrixXd>& X);
Eigen::MatrixXd dare_residual(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                              const Eigen::Ref<const Eigen::MatrixXd>& S, const Eigen::Ref<const Eigen::MatrixXd>& E,
                              const Eigen::Ref<const Eigen::MatrixXd>& X);

/// The relative residual that RiccatiSolution reports, for any X:
///   CARE  ||F||_F / (||Q||_F + 2 ||A'XE||_F + ||(E'XB + S) K||_F)
///   DARE  ||F||_F / (||Q||_F + ||A'XA||_F + ||E'XE||_F + ||(A'XB + S) K||_F)
/// with K the gain that X defines. Throws like care_residual / dare_residual.
double care_relative_residual(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                              const Eigen::Ref<const Eigen::MatrixXd>& S, const Eigen::Ref<const Eigen::MatrixXd>& E,
                              const Eigen::Ref<const Eigen::MatrixXd>& X);
double dare_relative_residual(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                              const Eigen::Ref<const Eigen::MatrixXd>& S, const Eigen::Ref<const Eigen::MatrixXd>& E,
                              const Eigen::Ref<const Eigen::MatrixXd>& X);

}  // namespace sdtk
