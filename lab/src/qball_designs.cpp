#include "sdtk/lab/qball_designs.h"

#include <fmt/format.h>

#include "sdtk/lab/axis_hybrid.h"
#include "sdtk/model/error.h"

namespace sdtk::lab {

const std::vector<std::string>& qball_parameter_names() {
  static const std::vector<std::string> names = {"delta", "Kf"};
  return names;
}

qball::Parameters scaled_parameters(const qball::Parameters& nominal, const Eigen::VectorXd& scale) {
  nominal.validate("robustness: nominal parameters");
  if (scale.size() != 2)
    throw InputError(fmt::format("QBall-X4 parameter scales: {} entries; delta and Kf take 2", scale.size()));
  if (!(scale.array() > 0.0).all() || !scale.allFinite())
    throw InputError(
        fmt::format("QBall-X4 parameter scales: delta {} and Kf {} must be positive and finite", scale(0), scale(1)));
  // Not validated after scaling: a drawn Kf may move the hover command out of a motor range
  // the file gave, and the linear plants the draws are for do not see the motors.
  qball::Parameters p = nominal;
  p.delta = nominal.delta * scale(0);
  p.Kf = nominal.Kf * scale(1);
  return p;
}

CompareDesign qball_lqr_design(const qball::Parameters& p, double rho) {
  CompareDesign d = lqr_design(qball::x_position(p), rho);
  d.parameter_names = qball_parameter_names();
  d.plant_of = [p, rho](const Eigen::VectorXd& s) {
    return lqr_plant(qball::x_position(scaled_parameters(p, s)), rho);
  };
  d.vehicle = qball_axis_vehicle(Eigen::MatrixXd::Identity(5, 5), p);
  return d;
}

CompareDesign qball_h2_design(const qball::Parameters& p) {
  CompareDesign d = h2_design(qball::h2_seed_plant(p));
  d.parameter_names = qball_parameter_names();
  d.plant_of = [p](const Eigen::VectorXd& s) { return qball::h2_seed_plant(scaled_parameters(p, s)); };
  d.vehicle = qball_axis_vehicle(d.plant.C2.leftCols(5), p);
  return d;
}

}  // namespace sdtk::lab
