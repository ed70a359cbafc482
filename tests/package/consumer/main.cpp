// The QBall-X4 X subsystem sampled at 500 Hz and its dlqr gain, through the installed headers
// and libraries; exits 1 unless the gain is the stabilizing one with a small residual.
#include <cstdio>

#include "sdtk/discretize/c2d.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/synthesis/lqr.h"

int main() {
  const sdtk::StateSpace plant = sdtk::qball::x_position(sdtk::qball::Parameters{});
  const sdtk::StateSpace sampled = sdtk::c2d(plant, 0.002, sdtk::C2dMethod::kZoh);
  const sdtk::RiccatiSolution s = sdtk::dlqr(sampled.A, sampled.B, sdtk::output_weights(sampled.C, 1, 1.0));
  const double radius = s.closed_loop_eigenvalues.cwiseAbs().maxCoeff();
  std::printf("K = [%.6g %.6g %.6g %.6g %.6g], spectral radius %.6f, residual %.2g\n", s.K(0), s.K(1), s.K(2), s.K(3),
              s.K(4), radius, s.relative_residual);
  return radius < 1.0 && s.relative_residual < 1e-12 ? 0 : 1;
}
