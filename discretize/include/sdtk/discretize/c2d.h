#pragma once
// Continuous-to-discrete conversion of LTI systems (plants and controllers) and back
// ([FPW1998]).
//
// Every method returns a discrete StateSpace with the given Ts (s); C and D change only
// where the method requires it. Conventions (T = Ts):
//   zoh             exact for piecewise-constant inputs: one block exponential of
//                   [[A B],[0 0]] T (valid for singular A).
//   foh             triangle hold (inputs linear between samples), MATLAB's c2d 'foh'
//                   realization: state xi = x - G2 u, one block exponential of
//                   [[A B 0],[0 0 I/T],[0 0 0]] T.
//   tustin          s = (2/T) (z - 1)/(z + 1).
//   prewarp         s = (w / tan(w T/2)) (z - 1)/(z + 1): Tustin matching H at w rad/s.
//   matched         SISO pole-zero matching: poles and finite zeros mapped by z = exp(s T);
//                   of the r zeros at infinity, r - 1 are mapped to z = -1 and one stays at
//                   infinity, so that a strictly proper plant keeps one sample of delay
//                   (the rule of MATLAB and Octave). DC gain matched; with k more poles
//                   than zeros at s = 0, the low-frequency asymptotes s^k H(s) and
//                   ((z - 1)/T)^k H_d(z) are matched instead.
//   impulse         impulse invariant with MATLAB's scaling: h_d[k] = T h(kT), so
//                   Dd = T C B, Bd = T e^{AT} B; requires D = 0 (a Dirac cannot be sampled).
//   euler           forward Euler, s = (z - 1)/T: Ad = I + A T, Bd = B T.
//   backward-euler  s = (z - 1)/(T z).
#include <Eigen/Dense>
#include <complex>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "sdtk/model/error.h"
#include "sdtk/model/io.h"
#include "sdtk/model/state_space.h"

namespace sdtk {

enum class C2dMethod { kZoh, kFoh, kTustin, kPrewarp, kMatched, kImpulse, kEuler, kBackwardEuler };

/// The CLI spelling: "zoh", "foh", "tustin", "prewarp", "matched", "impulse", "euler",
/// "backward-euler".
const char* to_string(C2dMethod method);
/// Inverse of to_string; throws InputError listing the valid names.
C2dMethod c2d_method_from_string(const std::string& name);
/// Every method, in the order above.
const std::vector<C2dMethod>& all_c2d_methods();

/// A numerical precondition of a conversion failed (I - A T/2 singular, a pole that has
/// no real logarithm, ...); the message says which.
class DiscretizeError : public NumericalError {
 public:
  using NumericalError::NumericalError;
};

struct C2dOptions {
  /// Prewarp frequency in rad/s, required (0 < w < pi/Ts) for C2dMethod::kPrewarp.
  double prewarp_rad_s = 0.0;
};

/// x[k+1] = Ad x[k] + Bd u[k] for u held constant over one sample of Ts s.
struct ZohMatrices {
  Eigen::MatrixXd Ad, Bd;
};
/// Ad = e^{A Ts}, Bd = int_0^Ts e^{A s} ds B, from one exponential of [[A B],[0 0]] Ts.
/// Requires A square, B with A's rows, Ts >= 0 finite (InputError otherwise).
ZohMatrices zoh_matrices(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                         double Ts);

/// The discrete equivalent of a continuous system (sys.Ts == 0) with period Ts > 0 (s).
/// Throws InputError for a discrete sys, bad Ts or prewarp frequency, a non-SISO system
/// with kMatched, D != 0 with kImpulse; DiscretizeError when the map is singular
/// (Tustin/prewarp with an eigenvalue at 2/T resp. at w/tan(wT/2), backward Euler at 1/T,
/// matched with a pole/zero that makes the DC gain zero or infinite on one side only).
StateSpace c2d(const StateSpace& sys, double Ts, C2dMethod method, const C2dOptions& options = {});

/// The continuous system whose c2d (same method and options) is sys (sys.Ts > 0); only
/// kZoh (principal matrix logarithm) and kTustin / kPrewarp (exact inverse bilinear map)
/// are invertible. Throws InputError for other methods or a continuous sys;
/// DiscretizeError when Ad has an eigenvalue at 0 or on the negative real axis (zoh: no
/// real logarithm) or at -1 (tustin).
StateSpace d2c(const StateSpace& sys, C2dMethod method, const C2dOptions& options = {});

/// C (p I - A)^-1 B + D at the complex point p (s for continuous, z for discrete systems).
/// Throws DiscretizeError when p I - A is exactly singular (p an exact pole) or the result
/// is not finite.
Eigen::MatrixXcd transfer_at(const StateSpace& sys, std::complex<double> p);

/// The DC gain: transfer_at(sys, 0) continuous, transfer_at(sys, 1) discrete; nullopt
/// when A has an eigenvalue there (an integrator: infinite DC gain), decided by a
/// reciprocal condition of 0 I - A resp. I - A below 1e-12.
std::optional<Eigen::MatrixXd> dc_gain(const StateSpace& sys);

/// Eigenvalues of A.
Eigen::VectorXcd poles(const StateSpace& sys);

/// Finite transmission zeros of a SISO system (eigenvalues of the Rosenbrock pencil that
/// are not at infinity). Throws InputError unless sys has one input and one output.
Eigen::VectorXcd siso_zeros(const StateSpace& sys);

/// Emulation: the discrete controller (period Ts s) for a continuous controller
/// xk' = Ak xk + Bk y, u = Ck xk + Dk y. A static gain (no states) is returned unchanged
/// with Ts set; a dynamic one goes through c2d(controller, Ts, method, options).
StateSpace discretize_controller(const StateSpace& controller, double Ts, C2dMethod method,
                                 const C2dOptions& options = {});

/// discretize_controller on a controller file's StateSpace, keeping its provenance and
/// adding `discretized_by` (the method), `Ts` and, for prewarp, `prewarp_rad_s`. The
/// original `Ts = 0` is required (InputError naming `what` otherwise).
ControllerFile discretize_controller_file(const ControllerFile& file, double Ts, C2dMethod method,
                                          const C2dOptions& options = {}, const std::string& what = "controller");

}  // namespace sdtk
