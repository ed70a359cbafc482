#include "sdtk/runtime/stats.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace sdtk::runtime {

namespace {
double nearest_rank(const std::vector<double>& sorted, double q) {
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(sorted.size())));
  return sorted[std::clamp<std::size_t>(rank, 1, sorted.size()) - 1];
}
}  // namespace

Distribution summarize(std::vector<double> s, int bins) {
  Distribution d;
  if (s.empty()) return d;
  std::sort(s.begin(), s.end());
  d.count = s.size();
  d.min_ns = s.front();
  d.max_ns = s.back();
  d.mean_ns = std::accumulate(s.begin(), s.end(), 0.0) / static_cast<double>(s.size());
  d.p50_ns = nearest_rank(s, 0.5);
  d.p90_ns = nearest_rank(s, 0.9);
  d.p99_ns = nearest_rank(s, 0.99);
  d.p999_ns = nearest_rank(s, 0.999);
  // Log-spaced edges: latencies span decades, and a linear histogram puts everything in
  // its first bin because of one outlier.
  const double lo = std::max(d.min_ns, 1.0), hi = std::max(d.max_ns, lo * 1.0001);
  const double ratio = std::pow(hi / lo, 1.0 / bins);
  auto it = s.begin();
  for (int b = 0; b < bins; ++b) {
    const double from = b == 0 ? d.min_ns : lo * std::pow(ratio, b);
    const double to = b + 1 == bins ? d.max_ns : lo * std::pow(ratio, b + 1);
    const auto end = b + 1 == bins ? s.end() : std::lower_bound(it, s.end(), to);
    d.histogram.push_back({from, to, static_cast<std::size_t>(end - it)});
    it = end;
  }
  return d;
}

nlohmann::json to_json(const Distribution& d) {
  nlohmann::json h = nlohmann::json::array();
  for (const auto& b : d.histogram) h.push_back({{"from_ns", b.from_ns}, {"to_ns", b.to_ns}, {"count", b.count}});
  return {{"count", d.count},      {"min_ns", d.min_ns}, {"mean_ns", d.mean_ns},
          {"p50_ns", d.p50_ns},    {"p90_ns", d.p90_ns}, {"p99_ns", d.p99_ns},
          {"p99_9_ns", d.p999_ns}, {"max_ns", d.max_ns}, {"histogram", h}};
}

std::string format_duration_ns(double ns) {
  if (std::abs(ns) < 1e3) return fmt::format("{:.0f} ns", ns);
  if (std::abs(ns) < 1e6) return fmt::format("{:.1f} us", ns / 1e3);
  return fmt::format("{:.2f} ms", ns / 1e6);
}

std::string format_percentiles(const Distribution& d) {
  if (d.count == 0) return "no samples";
  return fmt::format("p50 {}  p90 {}  p99 {}  p99.9 {}  max {}  (n = {})", format_duration_ns(d.p50_ns),
                     format_duration_ns(d.p90_ns), format_duration_ns(d.p99_ns), format_duration_ns(d.p999_ns),
                     format_duration_ns(d.max_ns), d.count);
}

std::string format_histogram(const Distribution& d, const std::string& indent) {
  std::size_t most = 1;
  for (const auto& b : d.histogram) most = std::max(most, b.count);
  std::string out;
  for (const auto& b : d.histogram) {
    const auto bar =
        static_cast<std::size_t>(std::round(40.0 * static_cast<double>(b.count) / static_cast<double>(most)));
    out += fmt::format("{}{:>9} - {:<9} {:>8} {}\n", indent, format_duration_ns(b.from_ns), format_duration_ns(b.to_ns),
                       b.count, std::string(bar, '#'));
  }
  return out;
}

}  // namespace sdtk::runtime
