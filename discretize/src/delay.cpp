#include "sdtk/discretize/delay.h"

#include <fmt/format.h>

#include <cmath>

#include "sdtk/discretize/c2d.h"
#include "sdtk/model/error.h"
#include "sdtk/model/io.h"

namespace sdtk {

namespace {

/// The plant x[i+1] = Ad x + B_old u_0 + B_new u_1, y = C x + D_old u_0 + D_new u_1, fed by a
/// shift register of `blocks` held inputs, oldest (u_0) first; u_1 is the next stored one,
/// or the current input when only one block is stored.
StateSpace pipeline(const Eigen::MatrixXd& Ad, const Eigen::MatrixXd& B_old, const Eigen::MatrixXd& B_new,
                    const Eigen::MatrixXd& C, const Eigen::MatrixXd& D_old, const Eigen::MatrixXd& D_new, int blocks,
                    double Ts) {
  const auto n = Ad.rows(), m = B_old.cols(), p = C.rows();
  const auto N = n + blocks * m;
  StateSpace s{Eigen::MatrixXd::Zero(N, N), Eigen::MatrixXd::Zero(N, m), Eigen::MatrixXd::Zero(p, N),
               Eigen::MatrixXd::Zero(p, m), Ts};
  s.A.topLeftCorner(n, n) = Ad;
  s.C.leftCols(n) = C;
  // Stored block j (0 = oldest) sits at n + j m; each step shifts them one block older.
  for (int j = 0; j + 1 < blocks; ++j) s.A.block(n + j * m, n + (j + 1) * m, m, m).setIdentity();
  if (blocks > 0) s.B.bottomRows(m).setIdentity();
  auto add_input = [&](int block, const Eigen::MatrixXd& Bx, const Eigen::MatrixXd& Dy) {
    if (block < blocks) {
      s.A.block(0, n + block * m, n, m) += Bx;
      s.C.block(0, n + block * m, p, m) += Dy;
    } else {
      s.B.topRows(n) += Bx;
      s.D += Dy;
    }
  };
  add_input(0, B_old, D_old);
  add_input(1, B_new, D_new);
  return s;
}

// The delayed system stores (samples + 1) inputs as states: it must stay within the matrix
// dimension limit (and `samples` within int) like any system read from a file.
void require_delay_fits(double samples, Eigen::Index states, Eigen::Index inputs) {
  const double order = static_cast<double>(states) + (std::ceil(samples) + 1.0) * static_cast<double>(inputs);
  const long limit = input_limits().max_matrix_dim;
  if (order > static_cast<double>(limit))
    throw InputError(
        fmt::format("input delay: {:.6g} samples make a system of {:.6g} states, more than the matrix "
                    "dimension limit {} (SDTK_MAX_MATRIX_DIM)",
                    samples, order, limit));
}

}  // namespace

StateSpace zoh_with_input_delay(const StateSpace& sys, double Ts, double delay_s) {
  sys.validate("delayed plant");
  if (sys.is_discrete()) throw InputError("input delay: the plant must be continuous (Ts = 0)");
  if (!std::isfinite(Ts) || Ts <= 0.0) throw InputError(fmt::format("input delay: Ts = {} s must be positive", Ts));
  if (!std::isfinite(delay_s) || delay_s < 0.0)
    throw InputError(fmt::format("input delay: delay = {} s must be finite and >= 0", delay_s));
  double samples = delay_s / Ts;
  require_delay_fits(samples, sys.states(), sys.inputs());
  if (std::abs(samples - std::round(samples)) <= 1e-9 * std::max(1.0, samples)) samples = std::round(samples);
  const int k = static_cast<int>(std::floor(samples));
  const double tau = (samples - k) * Ts;
  const auto n = sys.states(), m = sys.inputs();
  const Eigen::MatrixXd zero_x = Eigen::MatrixXd::Zero(n, m), zero_y = Eigen::MatrixXd::Zero(sys.outputs(), m);
  if (tau == 0.0) {
    const auto [Ad, Bd] = zoh_matrices(sys.A, sys.B, Ts);
    // k stored inputs; u[i-k] is the oldest (block 0), or the current input when k = 0.
    return k == 0 ? StateSpace{Ad, Bd, sys.C, sys.D, Ts} : pipeline(Ad, Bd, zero_x, sys.C, sys.D, zero_y, k, Ts);
  }
  const auto late = zoh_matrices(sys.A, sys.B, Ts - tau);  // after the switch at tau
  const auto early = zoh_matrices(sys.A, sys.B, tau);      // before it
  const Eigen::MatrixXd Ad = late.Ad * early.Ad;
  const Eigen::MatrixXd G1 = late.Ad * early.Bd;
  // k + 1 stored inputs: u[i-k-1] (oldest, G1, applied at the sample instant) and u[i-k].
  return pipeline(Ad, G1, late.Bd, sys.C, sys.D, zero_y, k + 1, Ts);
}

StateSpace delay_input_samples(const StateSpace& sys, int samples) {
  sys.validate("delayed system");
  if (!sys.is_discrete()) throw InputError("input delay in samples: the system must be discrete (Ts > 0)");
  if (samples < 0) throw InputError(fmt::format("input delay: {} samples must be >= 0", samples));
  require_delay_fits(samples, sys.states(), sys.inputs());
  if (samples == 0) return sys;
  const Eigen::MatrixXd zero_x = Eigen::MatrixXd::Zero(sys.states(), sys.inputs());
  const Eigen::MatrixXd zero_y = Eigen::MatrixXd::Zero(sys.outputs(), sys.inputs());
  return pipeline(sys.A, sys.B, zero_x, sys.C, sys.D, zero_y, samples, sys.Ts);
}

}  // namespace sdtk
