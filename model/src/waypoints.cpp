#include "sdtk/model/waypoints.h"

#include <fmt/format.h>

#include <algorithm>

#include "sdtk/model/error.h"

namespace sdtk {

std::vector<std::pair<double, double>> waypoint_square() {
  return {{0.3, 0.3}, {-0.3, 0.3}, {-0.3, -0.3}, {0.3, -0.3}, {0.0, 0.0}};
}

std::vector<Setpoint> waypoint_schedule(const qball::Parameters& p, const std::vector<std::pair<double, double>>& xy,
                                        double hold_s, double ramp_s) {
  if (!(hold_s > 0) || !(ramp_s >= 0) || !(ramp_s < hold_s))
    throw InputError(fmt::format("waypoint hold {} s must be positive and the ramp {} s shorter", hold_s, ramp_s));
  std::vector<Setpoint> s;
  std::pair<double, double> from{0.0, 0.0};
  for (std::size_t i = 0; i < xy.size(); ++i) {
    const double start = static_cast<double>(i) * hold_s;
    const int steps = ramp_s > 0 ? kRampSteps : 1;
    for (int j = 1; j <= steps; ++j) {
      const double f = static_cast<double>(j) / steps;
      s.push_back({start + ramp_s * (j - 1) / steps, qball::hover(p, from.first + f * (xy[i].first - from.first),
                                                                  from.second + f * (xy[i].second - from.second))
                                                         .first});
    }
    from = xy[i];
  }
  return s;
}

const Setpoint* setpoint_at(const std::vector<Setpoint>& schedule, double t_s) {
  const auto after =
      std::upper_bound(schedule.begin(), schedule.end(), t_s, [](double t, const Setpoint& s) { return t < s.from_s; });
  return after == schedule.begin() ? nullptr : &*(after - 1);
}

}  // namespace sdtk
