#pragma once
// The files of `sdtk compare --out DIR`: CSV data, gnuplot figures (PNG) and report.md.
#include <string>

#include "sdtk/discretize/compare.h"
#include "sdtk/model/qball_x4.h"

namespace sdtk::cli {

/// Writes into `dir` (created if missing): rates.csv, ts_max.csv, poles.csv, responses.csv,
/// the figures response_<design>.png, task_<design>.png, flight_<design>.png,
/// cost_ratio.png, spectral_radius.png, h2_norm.png, ts_max.png, poles_<design>.png, and
/// report.md, which names the model (`model_line`); the response figures of the designs flown
/// on the vehicle draw the motor limits of `vehicle` about hover. Throws InputError when the
/// directory cannot be written and std::runtime_error when gnuplot fails.
void write_compare_report(const Comparison& c, const std::string& dir, const std::string& model_line,
                          const qball::Parameters& vehicle);

}  // namespace sdtk::cli
