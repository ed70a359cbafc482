#include "sdtk/lab/demo_flight.h"

#include <fmt/format.h>

#include "sdtk/lab/cascade_analysis.h"

namespace sdtk::lab {

runtime::FlightFile demo_flight(const qball::Parameters& p, double inner_rate_hz, double outer_rate_hz,
                                const std::string& inner_design) {
  CascadeOptions co;
  co.inner_rate_hz = inner_rate_hz;
  co.outer_rate_hz = outer_rate_hz;
  co.inner_design = parse_inner_design(inner_design);
  const CascadeDesign d = design_flight_cascade(p, co);
  runtime::FlightFile f;
  f.inner_rate_hz = inner_rate_hz;
  f.outer_rate_hz = outer_rate_hz;
  for (std::size_t i = 0; i < runtime::kFlightLoops.size(); ++i) {
    const LoopDesign& l = d.loops[i];
    f.loop_files[i] = fmt::format("{}.yaml", runtime::kFlightLoops[i]);
    f.loops[i].controller = l.discrete;
    f.loops[i].provenance = {{"loop", runtime::kFlightLoops[i]},
                             {"method", to_string(l.method)},
                             {"Ts", fmt::format("{}", l.Ts_s)},
                             {"command", l.command},
                             {"reason", l.reason},
                             {"design", is_inner(l.loop) ? fmt::format("{} (sdtk::lab)", inner_design)
                                                         : "lqr output feedback, inner loop closed (sdtk::lab)"}};
  }
  const CompensationModel am = attitude_compensation_model(d), pm = position_compensation_model(d);
  f.attitude_compensation = runtime::CompensationSpec{am.model, am.L};
  f.position_compensation = runtime::CompensationSpec{pm.model, pm.L};
  return f;
}

}  // namespace sdtk::lab
