#pragma once
// H2-optimal output feedback for the generalized plant [Thesis, (5.7)] by the two Riccati
// equations [Thesis, (5.59)-(5.60)] ([DGKF1989]), generalized to cross terms (thesis assumption 6 is not required):
//   X:  care/dare(A,  B2,  C1'C1, D12'D12, S = C1'D12),  F = -K_X  (u = F x_hat)
//   Y:  care/dare(A', C2', B1 B1', D21 D21', S = B1 D21'), L = -K_Y' (thesis sign, L C2 < 0)
// The controller returned is the observer-based realization [Thesis, (5.55)] whose state is the
// estimate x_hat of the plant state:
//   x_hat' = A x_hat + B2 u + L (C2 x_hat - y),  u = F x_hat
//   =>  Ak = A + B2 F + L C2,  Bk = -L,  Ck = F,  Dk = 0.
// [Thesis, (5.57)-(5.58)] (Bk = L, Ck = -F) is the same controller with the state sign flipped, -x_hat.
// In discrete time the same formulas with the DARE solutions give the predictor form
// (x_hat[k+1] uses y[k], u[k] = F x_hat[k|k-1]): the optimal strictly proper controller.
// The current-estimator form (DiscreteH2Form::kCurrent) also uses y[k] in u[k], the optimal
// controller with feedthrough ([ZDG1996, ch. 21]): with R_x = D12'D12 + B2'X B2,
//   F0 = -R_x^-1 (B2'X B1 + D12'D11),  L0 = (F Y C2' + F0 D21') (C2 Y C2' + D21 D21')^-1,
//   Ak = A + B2 F + L C2 - B2 L0 C2,  Bk = B2 L0 - L,  Ck = F - L0 C2,  Dk = L0,
// and gamma^2 = tr(B1'X B1 + D11'D11 - F0'R_x F0)
//             + tr(R_x [(L0 C2 - F) Y (L0 C2 - F)' + (L0 D21 - F0)(L0 D21 - F0)'])
// (completion of squares about the full-information law u = F x + F0 w; L0 = 0 gives the
// predictor's formula below).
//
// gamma = ||T_zw||_2 is computed from the Lyapunov Gramian of the closed loop [Thesis, (5.61)-(5.62)]
// (h2_norm(closed_loop(...))); gamma_riccati from the Riccati formula
//   continuous  gamma^2 = tr(B1'X B1) + tr(D12'D12 F Y F')
//   discrete    gamma^2 = tr(B1'X B1) + tr(D11'D11) + tr((D12'D12 + B2'X B2) F Y F')
// (completion of squares with u = F x + v, v = -F e, e = x - x_hat of covariance Y).
// D22 != 0 is handled by the loop shift: the controller is designed for y - D22 u and then
// rewritten for y (Dk = 0: Ak - Bk D22 Ck; else with (I + Dk D22)^-1); gamma is unchanged.
#include <Eigen/Dense>
#include <string>

#include "sdtk/model/enum_names.h"
#include "sdtk/model/error.h"
#include "sdtk/model/state_space.h"
#include "sdtk/synthesis/riccati.h"

namespace sdtk {

/// The assumptions of section 5.2 [Thesis] that can fail (2 and 6 are handled, not required).
enum class H2Failure {
  kD11NonZero,             ///< 1) continuous time needs D11 = 0 for a finite H2 norm
  kNotStabilizable,        ///< 3) (A, B2) has an uncontrollable mode that is not stable
  kNotDetectable,          ///< 3) (C2, A) has an unobservable mode that is not stable
  kD12RankDeficient,       ///< 4) D12 does not have full column rank
  kD21RankDeficient,       ///< 4) D21 does not have full row rank
  kControlZeroOnBoundary,  ///< 5) [A - jw I, B2; C1, D12] loses column rank (unit circle: z)
  kSensorZeroOnBoundary,   ///< 5) [A - jw I, B1; C2, D21] loses row rank
};

/// "assumption 3: (A, B2) not stabilizable", ...: the assumption's number and its condition
/// (in H2AssumptionError's message and the Python module's NumericalError.failure: an interface).
inline constexpr EnumNames<H2Failure, 7> kH2FailureNames{
    {{H2Failure::kD11NonZero, "assumption 1: D11 != 0 (infinite continuous-time H2 norm)"},
     {H2Failure::kNotStabilizable, "assumption 3: (A, B2) not stabilizable"},
     {H2Failure::kNotDetectable, "assumption 3: (C2, A) not detectable"},
     {H2Failure::kD12RankDeficient, "assumption 4: D12 does not have full column rank"},
     {H2Failure::kD21RankDeficient, "assumption 4: D21 does not have full row rank"},
     {H2Failure::kControlZeroOnBoundary,
      "assumption 5: [A - sI, B2; C1, D12] loses column rank on the stability boundary"},
     {H2Failure::kSensorZeroOnBoundary,
      "assumption 5: [A - sI, B1; C2, D21] loses row rank on the stability boundary"}}};

/// The assumption's name, from kH2FailureNames.
inline const char* to_string(H2Failure f) { return enum_name(kH2FailureNames, f); }
/// The number of the thesis assumption (1, 3, 4 or 5).
int assumption_number(H2Failure f);

class H2AssumptionError : public NumericalError {
 public:
  H2AssumptionError(H2Failure failure, const std::string& message) : NumericalError(message), failure_(failure) {}
  H2Failure failure() const { return failure_; }

 private:
  H2Failure failure_;
};

/// Checks assumptions 1, 3, 4, 5 (continuous: imaginary axis; discrete, plant.Ts > 0: unit
/// circle; assumption 1 only in continuous time). Rank decisions use singular values
/// relative to the data's norm (1e-10), boundary decisions |Re s| resp. ||z| - 1| <= 1e-8
/// relative. Throws InputError for inconsistent dimensions, H2AssumptionError naming the
/// first assumption that fails.
void check_h2_assumptions(const GeneralizedPlant& plant);

/// Discrete time only: the estimate the control uses (see the file comment).
enum class DiscreteH2Form {
  kPredictor,  ///< u[k] = F x_hat[k|k-1]: strictly proper (Dk = 0), allows a computation delay
  kCurrent,    ///< u[k] uses y[k] too (Dk = L0): the smaller gamma, needs y[k] before u[k]
};
/// The names of `sdtk h2 --form`.
inline constexpr EnumNames<DiscreteH2Form, 2> kDiscreteH2FormNames{
    {{DiscreteH2Form::kPredictor, "predictor"}, {DiscreteH2Form::kCurrent, "current"}}};

struct H2Design {
  StateSpace controller;                     ///< Ak, Bk, Ck, Dk, Ts = plant.Ts; realization above
  Eigen::MatrixXd F;                         ///< state feedback, u = F x_hat
  Eigen::MatrixXd L;                         ///< estimator gain (thesis sign)
  Eigen::MatrixXd L0;                        ///< current form: the feedthrough Dk (empty otherwise)
  RiccatiSolution x;                         ///< the X equation (x.X, x.K = -F, residual, rcond)
  RiccatiSolution y;                         ///< the Y equation (y.X is Y, y.K = -L')
  double gamma = 0;                          ///< ||T_zw||_2 from the closed-loop Gramian
  double gamma_riccati = 0;                  ///< from the Riccati formula above
  Eigen::VectorXcd closed_loop_eigenvalues;  ///< of the closed-loop A [Thesis, (5.62)], 2n of them
  bool loop_shifted = false;                 ///< D22 != 0 was handled by the loop shift
};

/// The H2-optimal controller of `plant` (continuous or discrete by plant.Ts). Checks the
/// assumptions first (H2AssumptionError), then solves the two Riccati equations
/// (RiccatiError if one fails anyway) and verifies that the closed loop is stable and that
/// gamma and gamma_riccati agree to 1e-6 relative (NumericalError otherwise). `form` selects
/// the discrete controller; it is ignored in continuous time.
H2Design h2_synthesis(const GeneralizedPlant& plant, DiscreteH2Form form = DiscreteH2Form::kPredictor);

/// Closed loop [Thesis, (5.61)-(5.62)] of `plant` with `controller` (xk' = Ak xk + Bk y, u = Ck xk + Dk y)
/// for any D22, by the loop shift: the controller is rewritten for y - D22 u,
///   S = (I - Dk D22)^-1:  Ak + Bk D22 S Ck,  Bk + Bk D22 S Dk,  S Ck,  S Dk,
/// and closed with the plant without D22 (closed_loop). With D22 = 0 this is closed_loop.
/// Throws InputError as closed_loop does (dimensions, sample periods) and NumericalError when
/// I - Dk D22 is singular (rcond <= 1e-12): the interconnection is not well posed.
StateSpace closed_loop_with_d22(const GeneralizedPlant& plant, const StateSpace& controller);

}  // namespace sdtk
