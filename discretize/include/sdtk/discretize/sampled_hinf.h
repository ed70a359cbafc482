#pragma once
// The L2-induced (H-infinity) norm of a sampled-data loop: the continuous generalized plant
// x' = A x + B1 w + B2 u, z = C1 x + D12 u, y = C2 x + D21 w, driven through a zero-order
// hold by a discrete controller (period Ts, optionally one sample of computation delay, as
// in sampled_data.h), from the continuous w in L2 to the continuous z:
//   ||T_zw|| = sup_{w != 0} ||z||_L2 / ||w||_L2.
// The loop is periodic, not time-invariant, so this is no transfer-function norm; it is the
// norm of the lifted loop ([BamiehPearson1992], [ChenFrancis1995, ch. 13]).
//
// As in sampled_data_h2_norm, the controller samples y after an averaging anti-alias filter
// over the previous period, y[k] = C2 x(t_k) + D21 (1/Ts) int_{t_k - Ts}^{t_k} w dt (an ideal
// sampler of D21 w would not be bounded on L2); with D21 = 0 this is the ideal sampler.
//
// Method ([BamiehPearson1992]; [ChenFrancis1995, ch. 13]; [KabambaHara1993] for the
// Hamiltonian exponential): lifted over one period, the loop is
// xi[k+1] = Phi xi[k] + Bop w_k, z_k = Cop xi[k] + Dop w_k with xi finite-dimensional and Dop
// the plant's own (A, B1, C1) response inside a period. For gamma > ||Dop||,
// ||T_zw|| < gamma iff the finite-dimensional discrete system
//   Phi_g = Phi + Bop Dop*(g^2 - Dop Dop*)^-1 Cop,  B_g B_g' = Bop (g^2 - Dop* Dop)^-1 Bop*,
//   C_g' C_g = g^2 Cop* (g^2 - Dop Dop*)^-1 Cop
// is stable with ||C_g (zI - Phi_g)^-1 B_g||_inf < 1 (hinf_norm). The three operator products
// are the blocks of the two-point boundary problem of the Hamiltonian
// [[F, G G'/g^2], [-H'H, -F']] over one period (F, G, H the plant with the held u and the
// filter's integrator as extra states): its exponential over Ts / 2^k, then k doublings of the
// scattering form (the structured doubling of [ChuFanLin2005]), each doubling also checking
// that ||Dop|| < gamma on the longer interval. gamma is bracketed from a rigorous lower bound
// (fast_sampled_hinf_lower_bound with one substep; first trial that bound times 1 + tolerance,
// then steps growing tenfold) and bisected.
//
// fast_sampled_hinf_lower_bound is the fast-sampling approximation ([KellerAnderson1992],
// [YamamotoMadievskiAnderson1999] for its convergence): the supremum over inputs w piecewise
// constant on a grid of Ts / N, with ||z||_L2 exact (Van Loan over each substep). It is a
// lower bound of ||T_zw||, nondecreasing when N doubles, converging to it as N grows.
#include <string>

#include "sdtk/model/state_space.h"
#include "sdtk/synthesis/hinf_norm.h"

namespace sdtk {

struct SampledHinfNorm {
  HinfOutcome outcome = HinfOutcome::kFinite;  ///< kUnstable: the sampled loop is not stable
  double norm = 0;      ///< upper end of the final bracket: ||T_zw|| <= norm (infinity when kUnstable)
  double lower = 0;     ///< lower end: lower <= ||T_zw||; (norm - lower) <= tolerance * norm
  int gamma_tests = 0;  ///< equivalent discrete systems checked
  int doublings = 0;    ///< of the scattering form, per test (Ts = 2^doublings times the base step)
  std::string reason;   ///< why the norm is infinite (kUnstable), else empty
};

struct SampledHinfOptions {
  double relative_tolerance = 1e-6;  ///< of the bisection, in [1e-12, 1e-1]
};

/// ||T_zw|| of the loop of `plant` (continuous) and `controller` (discrete, Ts > 0).
/// Throws InputError when the plant is discrete, D22 != 0 or D11 != 0 (a direct w -> z term
/// is not handled by this lifting), the controller is continuous or does not fit C2 / B2, or
/// the tolerance is outside [1e-12, 1e-1]. NumericalError when the Hamiltonian exponential is
/// not finite or a doubling is singular (not seen in the tests).
SampledHinfNorm sampled_data_hinf_norm(const GeneralizedPlant& plant, const StateSpace& controller,
                                       bool computation_delay = false, const SampledHinfOptions& options = {});

/// The fast-sampling lower bound with N = substeps per period (the discrete H-infinity norm of
/// the loop lifted over one period, N nw inputs, N (n + m + nw) outputs); outcome kUnstable
/// when the sampled loop is unstable. D11 is allowed. Throws InputError as
/// sampled_data_hinf_norm (except for D11) and for substeps outside [1, 4096].
HinfNorm fast_sampled_hinf_lower_bound(const GeneralizedPlant& plant, const StateSpace& controller, int substeps,
                                       bool computation_delay = false);

}  // namespace sdtk
