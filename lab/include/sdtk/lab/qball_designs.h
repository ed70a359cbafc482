#pragma once
// The QBall-X4 designs `sdtk compare` compares by default (the thesis' X-axis loop): the
// general designs of discretize/compare.h made on the model's plants, flown on the nonlinear
// QBall-X4's X axis (CompareDesign::vehicle = qball_axis_vehicle, lab/axis_hybrid.h, with the
// design's parameters) and rebuilt for the parameter draws from the QBall-X4's parameter
// model: delta and Kf scaled (CompareDesign::parameter_names, plant_of; margins.h).
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "sdtk/discretize/compare.h"
#include "sdtk/model/qball_x4.h"

namespace sdtk::lab {

/// The uncertain parameters of the QBall-X4 designs, in the order of their scales: {"delta",
/// "Kf"} (the rotor bandwidth and thrust gain `sdtk identify` fits; the names of fit.json's
/// covariance and of `compare --vary`).
const std::vector<std::string>& qball_parameter_names();

/// `nominal` with delta and Kf multiplied by scale(0) and scale(1) (the other parameters
/// nominal; the result is not validated again: a drawn Kf may move the hover command out of
/// the motor range). Throws InputError as nominal.validate, and unless scale has 2 entries,
/// both positive and finite.
qball::Parameters scaled_parameters(const qball::Parameters& nominal, const Eigen::VectorXd& scale);

/// Chapter 4 LQR of the X subsystem [Thesis, (3.32)]: lqr_design(x_position(p), rho) (Q = I5, R = rho,
/// x0 = [0.5 0 0 0 0]), flown on the nonlinear QBall-X4 of p with the parameter draws.
CompareDesign qball_lqr_design(const qball::Parameters& p, double rho = 1.0);
/// Chapter 5 H2 controller on h2_seed_plant [Thesis, (5.81)-(5.83)]; cost z'z (Q = C1'C1,
/// R = D12'D12, N = C1'D12), x0 = [0.5 0 0 0 0 0] (wind state 0); X and theta measured.
CompareDesign qball_h2_design(const qball::Parameters& p);

}  // namespace sdtk::lab
