// The general designs compare() takes (compare.h): LQR state feedback and the H2 controller
// of a generalized plant, and the gain crossover prewarp uses.
#include <fmt/format.h>

#include <cmath>
#include <complex>

#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/compare.h"
#include "sdtk/discretize/compare_stages.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/lqr.h"

namespace sdtk {

using Eigen::MatrixXd;

GeneralizedPlant lqr_plant(const StateSpace& x, double rho) {
  const int n = x.states(), m = x.inputs();
  GeneralizedPlant g;
  g.A = x.A;
  g.B1 = MatrixXd::Zero(n, 0);
  g.B2 = x.B;
  g.C1 = MatrixXd::Zero(n + m, n);
  g.C1.topRows(n) = x.C;
  g.D12 = MatrixXd::Zero(n + m, m);
  g.D12.bottomRows(m) = std::sqrt(rho) * MatrixXd::Identity(m, m);
  g.D11 = MatrixXd::Zero(n + m, 0);
  g.C2 = MatrixXd::Identity(n, n);
  g.D21 = MatrixXd::Zero(n, 0);
  g.D22 = MatrixXd::Zero(n, m);
  return g;
}

CompareDesign lqr_design(const StateSpace& plant, double rho) {
  if (plant.is_discrete()) throw InputError("lqr_design: the plant must be continuous (Ts = 0)");
  const LqrWeights w = output_weights(plant.C, plant.inputs(), rho);
  const int n = plant.states(), m = plant.inputs();
  CompareDesign d;
  d.name = "lqr";
  d.plant = lqr_plant(plant, rho);
  d.controller = compare_stages::static_gain(-lqr(plant.A, plant.B, w).K, 0.0);
  d.cost = {w.Q, w.R, MatrixXd::Zero(n, m)};
  d.x0 = Eigen::VectorXd::Zero(n);
  d.x0(0) = 0.5;
  d.methods = {CompareMethod::kContinuous, CompareMethod::kZoh, CompareMethod::kDlqr, CompareMethod::kLqrd};
  return d;
}

CompareDesign h2_design(const GeneralizedPlant& plant) {
  if (plant.is_discrete()) throw InputError("h2_design: the generalized plant must be continuous (Ts = 0)");
  CompareDesign d;
  d.name = "h2";
  d.plant = plant;
  d.controller = h2_synthesis(plant).controller;
  d.cost = {plant.C1.transpose() * plant.C1, plant.D12.transpose() * plant.D12, plant.C1.transpose() * plant.D12};
  d.x0 = Eigen::VectorXd::Zero(plant.states());
  d.x0(0) = 0.5;
  d.methods = {CompareMethod::kContinuous, CompareMethod::kZoh, CompareMethod::kTustin,
               CompareMethod::kPrewarp,    CompareMethod::kDh2, CompareMethod::kDh2Current};
  d.report_h2 = true;
  return d;
}

std::optional<double> crossover_frequency(const GeneralizedPlant& plant, const StateSpace& k) {
  const StateSpace p22{plant.A, plant.B2, plant.C2, MatrixXd::Zero(plant.measurements(), plant.controls()), 0.0};
  const auto gain = [&](double w) {
    const std::complex<double> s(0.0, w);
    const Eigen::MatrixXcd L = -transfer_at(k, s) * transfer_at(p22, s);
    return Eigen::JacobiSVD<Eigen::MatrixXcd>(L).singularValues()(0);
  };
  const int points = 601;
  const double lo = -1.0, hi = 5.0;
  std::optional<double> crossing;
  double prev_w = std::pow(10.0, lo), prev_g = gain(prev_w);
  for (int i = 1; i < points; ++i) {
    const double w = std::pow(10.0, lo + (hi - lo) * i / (points - 1)), g = gain(w);
    if (prev_g >= 1.0 && g < 1.0) {
      double a = std::log(prev_w), b = std::log(w);
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (a + b);
        (gain(std::exp(mid)) >= 1.0 ? a : b) = mid;
      }
      crossing = std::exp(0.5 * (a + b));
    }
    prev_w = w;
    prev_g = g;
  }
  return crossing;
}

}  // namespace sdtk
