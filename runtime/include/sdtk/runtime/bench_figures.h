#pragma once
// Pictures of `sdtk bench runtime --out DIR` (runtime/bench.h), gnuplot PNGs with the CSV data
// behind each, from the results and the logs the benchmark left in its folder:
//
//   bench_histograms.png   per rate, the loop's sensor-to-command latency beside ddsperf's
//                          round trip (its percentiles: ddsperf prints no samples), and the
//                          loop's wake-up error beside cyclictest's, log-scaled bins
//   bench_percentiles.png  p50, p99 and max of all four against the rate
//   bench_timeseries.png   per rate, latency and wake-up error of the typical round over time
//                          (stalls show as spikes)
// The machine (CPU, kernel) is in every caption.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sdtk/runtime/bench.h"

namespace sdtk::runtime {

/// Writes the figures of `runs` (one per rate, measured with work_dir = `dir`) into `dir`.
/// `machine` is machine_description(). Returns the files written (names relative to `dir`).
/// Throws InputError when a log of the runs cannot be read or a file written, Error when gnuplot fails.
std::vector<std::string> write_bench_figures(const std::vector<RuntimeBenchmark>& runs, const nlohmann::json& machine,
                                             const std::string& dir);

}  // namespace sdtk::runtime
