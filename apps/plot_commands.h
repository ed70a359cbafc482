#pragma once
// The flight pictures of `sdtk plot-flight`, `run demo --out` and `run plant|controller --out`
// (runtime/flight_figures.h): the CLI side (printing, --json keys).
#include <nlohmann/json.hpp>
#include <string>

#include "sdtk/runtime/flight_figures.h"

namespace sdtk::cli {

/// Writes the pictures of `logs` into `dir` (existing) and returns the `figures` JSON object:
/// {dir, files [...], missing [...], waypoints [{waypoint [X, Y], t_s, error_m}], max_tilt_rad}.
nlohmann::json write_flight_figures(const runtime::FlightLogs& logs, const runtime::FlightPictureOptions& options,
                                    const std::string& dir);

/// "  figures: flight_path.png, ... in DIR" and a line per missing item.
void print_flight_figures(const nlohmann::json& figures);

}  // namespace sdtk::cli
