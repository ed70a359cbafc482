#pragma once
// Percentiles and a histogram of a latency sample (ns), for summaries and --json.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace sdtk::runtime {

struct HistogramBin {
  double from_ns, to_ns;
  std::size_t count;
};

/// Order statistics (nearest rank) of a sample; all zero when it is empty.
struct Distribution {
  std::size_t count = 0;
  double min_ns = 0, mean_ns = 0, p50_ns = 0, p90_ns = 0, p99_ns = 0, p999_ns = 0, max_ns = 0;
  std::vector<HistogramBin> histogram;  ///< logarithmically spaced from min to max
};

/// Summarizes `samples_ns` (taken by value: it is sorted) with `bins` histogram bins.
Distribution summarize(std::vector<double> samples_ns, int bins = 12);

/// {"count", "min_ns", "mean_ns", "p50_ns", "p90_ns", "p99_ns", "p99_9_ns", "max_ns",
///  "histogram": [{"from_ns", "to_ns", "count"}, ...]}
nlohmann::json to_json(const Distribution& d);
/// One line: "p50 12.3 us  p90 ...  max ..." (units chosen per value).
std::string format_percentiles(const Distribution& d);
/// The histogram as text bars, one line per bin, each line starting with `indent`.
std::string format_histogram(const Distribution& d, const std::string& indent = "    ");
/// "850 ns", "12.3 us", "4.56 ms".
std::string format_duration_ns(double ns);

}  // namespace sdtk::runtime
