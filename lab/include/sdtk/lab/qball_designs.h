#pragma once
// The QBall-X4 designs `sdtk compare` compares by default (the thesis' X-axis loop): the
// general designs of discretize/compare.h made on the model's plants, flown on the nonlinear
// QBall-X4's X axis (CompareDesign::vehicle = qball_axis_vehicle, lab/axis_hybrid.h) and
// rebuilt for the parameter draws (CompareDesign::plant_of).
#include "sdtk/discretize/compare.h"
#include "sdtk/model/qball_x4.h"

namespace sdtk::lab {

/// Chapter 4 LQR of the X subsystem [Thesis, (3.32)]: lqr_design(x_position(p), rho) (Q = I5, R = rho,
/// x0 = [0.5 0 0 0 0]), flown on the nonlinear QBall-X4 with the parameter draws.
CompareDesign qball_lqr_design(const qball::Parameters& p, double rho = 1.0);
/// Chapter 5 H2 controller on h2_seed_plant [Thesis, (5.81)-(5.83)]; cost z'z (Q = C1'C1,
/// R = D12'D12, N = C1'D12), x0 = [0.5 0 0 0 0 0] (wind state 0); X and theta measured.
CompareDesign qball_h2_design(const qball::Parameters& p);

}  // namespace sdtk::lab
