#pragma once
// The LMI route to continuous-time H2-optimal output feedback [Thesis, section 5.4], as a
// cross-check of h2.h. With the thesis names (Q_L, P_L, W_L symmetric; X_L, Y_L, U_L, V_L):
//   minimize trace(W_L) subject to
//   [W_L, C1 Q_L + D12 Y_L, C1; *, Q_L, I; *, *, P_L]                          >= eps I
//   -[A Q_L + B2 Y_L + (.)', A + X_L', B1; *, P_L A + U_L C2 + (.)', P_L B1 + U_L D21;
//     *, *, -I]                                                                >= eps I
// which is [Thesis, (5.77)] with D11 = 0 and V_L = Dk = 0 (D11 + D12 V_L D21 = 0 is then met; V_L = 0 is
// its only solution under assumption 4), the strict inequalities as margins eps. The SDP is
// solved by CSDP. The controller is recovered by inverting the change of variables [Thesis, (5.75)]
// with the factorization U V' = I - Q_L P_L, U = I:
//   Dk = 0,  Ck = Y_L,  Bk = V^-1 U_L,  Ak = V^-1 (X_L - P_L A Q_L - P_L B2 Y_L - U_L C2 Q_L)
// (the realization differs from h2.h's by a state transformation; the transfer function is
// the one the LMI certifies). gamma is then computed independently from the Gramian of the
// closed loop [Thesis, (5.61)]; sqrt(trace W_L) is the LMI's upper bound on it in exact arithmetic
// (CSDP's feasibility tolerance, 1e-8, can leave it slightly below).
#include <Eigen/Dense>
#include <string>

#include "sdtk/model/error.h"
#include "sdtk/model/state_space.h"

namespace sdtk {

/// CSDP failed or the SDP has no solution; status() is CSDP's return code (-1: the problem
/// could not be handed to CSDP). The message says which.
class LmiError : public NumericalError {
 public:
  LmiError(int status, const std::string& message) : NumericalError(message), status_(status) {}
  int status() const { return status_; }

 private:
  int status_;
};

struct H2LmiOptions {
  double margin = 1e-9;  ///< eps of the strict inequalities (absolute)
};

struct H2LmiDesign {
  StateSpace controller;    ///< Ak, Bk, Ck, Dk (= 0), Ts = 0
  double gamma = 0;         ///< ||T_zw||_2 of the recovered controller, from the Gramian
  double bound = 0;         ///< sqrt(trace W_L), the LMI objective
  int csdp_status = 0;      ///< 0 success, 3 partial success (reduced accuracy)
  Eigen::MatrixXd Q, P, W;  ///< the Lyapunov-type decision variables Q_L, P_L, W_L
  Eigen::VectorXcd closed_loop_eigenvalues;
};

/// Short description of a CSDP return code ("success", "dual infeasible: ...").
std::string csdp_status_text(int status);

/// Solves the LMIs above for a continuous plant (InputError for a discrete one). D22 != 0 is
/// handled by the loop shift as in h2.h. Throws H2AssumptionError (h2.h) for D11 != 0,
/// LmiError when the LMIs are infeasible or CSDP does not converge (status other than 0 or
/// 3), NumericalError when the recovered controller does not stabilize the loop.
H2LmiDesign h2_lmi(const GeneralizedPlant& plant, const H2LmiOptions& options = {});

}  // namespace sdtk
