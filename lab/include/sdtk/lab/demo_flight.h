#pragma once
// The demo's cascade flight file, composed from design_flight_cascade (cascade_analysis.h) for the given
// parameters and rates: what `sdtk run demo` flies and `sdtk bench runtime` times.
#include <string>

#include "sdtk/model/qball_x4.h"
#include "sdtk/runtime/flight.h"

namespace sdtk::lab {

/// The six loops of design_flight_cascade (inner_design "lqr" or "h2" for pitch and roll) with
/// their provenance, the attitude and position compensation models; loop files named after
/// runtime::kFlightLoops (save_flight writes them beside the flight file).
runtime::FlightFile demo_flight(const qball::Parameters& p, double inner_rate_hz, double outer_rate_hz,
                                const std::string& inner_design);

}  // namespace sdtk::lab
