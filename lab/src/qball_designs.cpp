#include "sdtk/lab/qball_designs.h"

#include "sdtk/lab/axis_hybrid.h"

namespace sdtk::lab {

CompareDesign qball_lqr_design(const qball::Parameters& p, double rho) {
  CompareDesign d = lqr_design(qball::x_position(p), rho);
  d.plant_of = [rho](const qball::Parameters& q) { return lqr_plant(qball::x_position(q), rho); };
  d.vehicle = qball_axis_vehicle(Eigen::MatrixXd::Identity(5, 5));
  return d;
}

CompareDesign qball_h2_design(const qball::Parameters& p) {
  CompareDesign d = h2_design(qball::h2_seed_plant(p));
  d.plant_of = [](const qball::Parameters& q) { return qball::h2_seed_plant(q); };
  d.vehicle = qball_axis_vehicle(d.plant.C2.leftCols(5));
  return d;
}

}  // namespace sdtk::lab
