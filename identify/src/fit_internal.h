#pragma once
// Small helpers the fit stages share (fit_*.cpp).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "sdtk/identify/fit.h"

namespace sdtk::identify::detail {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kZ95 = 1.959963984540054;

inline double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

/// 1.4826 median |r - median r|: the noise scale, insensitive to spikes.
inline double robust_scale(const Eigen::VectorXd& r) {
  const double m = median(std::vector<double>(r.data(), r.data() + r.size()));
  std::vector<double> dev(r.size());
  for (Eigen::Index i = 0; i < r.size(); ++i) dev[i] = std::abs(r[i] - m);
  return 1.4826 * median(dev);
}

inline double mean_step(const MotorLog& log) {
  return (log.t[log.size() - 1] - log.t[0]) / static_cast<double>(log.size() - 1);
}

inline Estimate named(std::string name, std::string unit, double value = kNaN) {
  Estimate e;
  e.name = std::move(name);
  e.unit = std::move(unit);
  e.value = value;
  return e;
}

}  // namespace sdtk::identify::detail
