#pragma once
// H-infinity norm of a stable continuous or discrete LTI system,
//   ||G||_inf = sup_w sigma_max(G(jw))   (continuous),   sup_theta sigma_max(G(e^{j theta}))  (discrete),
// by the Bruinsma-Steinbuch iteration ([BruinsmaSteinbuch1990]; [BoydBalakrishnan1990] for the
// convergence): for gamma slightly above the best lower bound, the imaginary-axis eigenvalues
// of the Hamiltonian
//   H(gamma) = [A - B R^-1 D'C,           -gamma B R^-1 B';
//               gamma C' S^-1 C,  -(A - B R^-1 D'C)'],   R = D'D - gamma^2 I,  S = DD' - gamma^2 I
// are the frequencies where gamma is a singular value of G(jw); sigma_max at the midpoints of
// consecutive ones raises the lower bound. The iteration stops when H((1 + 2 tol) gamma_lb)
// has no imaginary eigenvalue, so gamma_lb <= ||G||_inf <= (1 + 2 tol) gamma_lb. A discrete
// system is mapped to a continuous one with the same H-infinity norm by the bilinear map
// z = (1 + s) / (1 - s) (theta = 2 atan(w)), which needs A + I nonsingular (true when A is
// stable).
//
// Preconditions: sys.validate() (InputError); tolerance in [1e-14, 1e-2] (InputError). An
// unstable system (a pole with Re >= 0, resp. |z| >= 1) has an infinite norm: the result
// says so (outcome kUnstable) instead of throwing, as h2_norm does. NumericalError if the
// iteration does not converge in 50 steps (not seen in the tests).
#include <Eigen/Dense>
#include <string>

#include "sdtk/model/state_space.h"

namespace sdtk {

enum class HinfOutcome {
  kFinite,    ///< the system is stable; norm and peak frequency are set
  kUnstable,  ///< a pole on or beyond the stability boundary: the norm is infinite
};

struct HinfNorm {
  HinfOutcome outcome = HinfOutcome::kFinite;
  double norm = 0;  ///< ||G||_inf (infinity when kUnstable)
  /// rad/s; continuous: w of the peak (infinity when the peak is at w -> inf, i.e. sigma_max(D));
  /// discrete: theta / Ts in [0, pi / Ts].
  double peak_frequency_rad_s = 0;
  int iterations = 0;  ///< Hamiltonian eigenvalue problems solved
  std::string reason;  ///< why the norm is infinite (kUnstable), else empty
};

struct HinfNormOptions {
  double tolerance = 1e-10;  ///< relative: the true norm is within (1 + 2 tolerance) of `norm`
};

/// The H-infinity norm of sys (continuous when sys.Ts = 0, else discrete with period Ts).
HinfNorm hinf_norm(const StateSpace& sys, const HinfNormOptions& options = {});

}  // namespace sdtk
