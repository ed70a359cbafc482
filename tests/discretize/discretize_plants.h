#pragma once
// Test plants of the discretize tests: a singular A, a pure integrator chain, a stiff one
// (eigenvalues -1 and -1e4), a biproper resonant one, and the QBall-X4 X subsystem (X out).
#include <Eigen/Dense>
#include <cmath>
#include <complex>
#include <initializer_list>
#include <limits>
#include <string>
#include <vector>

#include "sdtk/model/qball_x4.h"
#include "sdtk/model/state_space.h"

namespace sdtk::test {

struct NamedPlant {
  std::string name;
  StateSpace sys;
  bool simple_poles;             ///< no repeated eigenvalue, so computed poles are well conditioned
  Eigen::VectorXcd exact_poles;  ///< eigenvalues of A, known in closed form
};

inline Eigen::VectorXcd complex_vector(std::initializer_list<std::complex<double>> v) {
  Eigen::VectorXcd out(v.size());
  int i = 0;
  for (const auto& x : v) out(i++) = x;
  return out;
}

inline std::vector<NamedPlant> discretize_plants() {
  using M = Eigen::MatrixXd;
  StateSpace qx = qball::x_position(qball::Parameters{});
  qx.C = M::Zero(1, 5);
  qx.C(0, 0) = 1.0;
  qx.D = M::Zero(1, 1);
  return {
      {"qball_x", qx, false, complex_vector({0, 0, 0, 0, -15})},
      {"singular",
       {(M(3, 3) << -1, 1, 0, 0, 0, 1, 0, 0, -4).finished(), (M(3, 1) << 0, 0, 1).finished(),
        (M(1, 3) << 1, 0.5, 0).finished(), M::Zero(1, 1)},
       true,
       complex_vector({-1, 0, -4})},
      {"triple_integrator",
       {(M(3, 3) << 0, 1, 0, 0, 0, 1, 0, 0, 0).finished(), (M(3, 1) << 0, 0, 1).finished(),
        (M(1, 3) << 1, 0, 0).finished(), M::Zero(1, 1)},
       false,
       complex_vector({0, 0, 0})},
      {"stiff",
       {(M(2, 2) << -1, 1, 0, -1e4).finished(), (M(2, 1) << 0, 1e4).finished(), (M(1, 2) << 1, 1e-3).finished(),
        M::Zero(1, 1)},
       true,
       complex_vector({-1, -1e4})},
      {"resonant_biproper",
       {(M(2, 2) << 0, 1, -100, -2).finished(), (M(2, 1) << 0, 1).finished(), (M(1, 2) << 50, 1).finished(),
        M::Constant(1, 1, 0.5)},
       true,
       complex_vector({{-1, std::sqrt(99.0)}, {-1, -std::sqrt(99.0)}})},
  };
}

inline const std::vector<double>& test_periods() {
  static const std::vector<double> periods{0.001, 0.005, 0.02, 0.05};
  return periods;
}

/// Frequencies (rad/s) log-spaced from 1% to 95% of the Nyquist frequency pi/Ts (the grid
/// of data/c2d_octave.m).
inline std::vector<double> nyquist_grid(double Ts, int points = 12) {
  std::vector<double> w;
  const double lo = std::log10(0.01 * M_PI / Ts), hi = std::log10(0.95 * M_PI / Ts);
  for (int i = 0; i < points; ++i) w.push_back(std::pow(10.0, lo + (hi - lo) * i / (points - 1)));
  return w;
}

/// max_i min_j |a_i - b_j| / max(1, |b_j|): how far the multiset a is from b (same size).
inline double pole_set_distance(const Eigen::VectorXcd& a, const Eigen::VectorXcd& b) {
  if (a.size() != b.size()) return std::numeric_limits<double>::infinity();
  std::vector<bool> used(b.size(), false);
  double worst = 0.0;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    Eigen::Index best = -1;
    double d = std::numeric_limits<double>::infinity();
    for (Eigen::Index j = 0; j < b.size(); ++j)
      if (!used[j] && std::abs(a(i) - b(j)) / std::max(1.0, std::abs(b(j))) < d)
        d = std::abs(a(i) - b(j)) / std::max(1.0, std::abs(b(j))), best = j;
    used[best] = true;
    worst = std::max(worst, d);
  }
  return worst;
}

}  // namespace sdtk::test
