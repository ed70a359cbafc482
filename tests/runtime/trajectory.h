#pragma once
// The real-time flight judged against the in-process hybrid simulation of the same controller
// and schedule (simulate_hybrid): the runtime tests' measure of "the flight was unaffected".
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "sdtk/model/io.h"
#include "sdtk/runtime/csv_log.h"
#include "sdtk/runtime/nodes.h"

namespace sdtk::test {

/// The largest distance in X or Y (m) between the plant's logged trajectory and the hybrid
/// simulation of `controller` with `schedule` from hover at the origin, over the logged samples
/// up to plant time `until_s`.
inline double worst_deviation(const std::string& controller, const std::vector<Setpoint>& schedule,
                              const runtime::CsvTable& plant, double until_s) {
  const qball::Parameters p;
  runtime::ControllerStep step(load_controller(controller).controller, qball::hover(p).second, schedule);
  const int t = plant.column("t"), x = plant.column("X"), y = plant.column("Y");
  int samples = 0;
  while (samples + 1 < static_cast<int>(plant.rows.size()) && plant.rows[samples + 1][t] <= until_s) ++samples;
  const auto hybrid = runtime::simulate_hybrid(p, step, qball::hover(p).first, samples);
  double worst = 0;
  for (int k = 0; k <= samples; ++k)
    worst = std::max({worst, std::abs(plant.rows[k][x] - hybrid[k].y(0)), std::abs(plant.rows[k][y] - hybrid[k].y(5))});
  return worst;
}

}  // namespace sdtk::test
