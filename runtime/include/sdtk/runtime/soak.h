#pragma once
// sdtk bench soak: the real-time loop (controller and plant as processes over DDS, as in the
// lab and in bench runtime) flown for a long time, watched from outside: each node's resident
// memory, open file descriptors and threads sampled from /proc while it flies, then its step
// log read back (streamed) for lost or incomplete rows and cut into time windows whose
// latency percentiles show a drift. Nothing here asserts a time; it reports (docs/testing.md).
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sdtk/runtime/stats.h"

namespace sdtk::runtime {

/// One /proc sample of one node.
struct ResourceSample {
  double t_s = 0;      ///< since the plant started
  long rss_kib = 0;    ///< VmRSS
  long fds = 0;        ///< entries of /proc/PID/fd
  long threads = 0;    ///< Threads
  long log_bytes = 0;  ///< size of its step log so far
};

struct SoakOptions {
  double rate_hz = 1000;
  double duration_s = 3600;    ///< of the plant's flight
  double sample_every_s = 10;  ///< /proc samples of both nodes
  double window_s = 60;        ///< latency windows of the logs; the first one is the warm-up
  int domain = 0;
  std::string partition;   ///< empty: the nodes' default
  int fifo_priority = 80;  ///< the controller's SCHED_FIFO priority (0: none)
  int cpu = -1;            ///< the controller's CPU (-1: the last)
  std::string work_dir;    ///< logs, summaries, soak_resources.csv, soak_windows.csv
  std::string sdtk;        ///< the sdtk executable that runs the nodes
  std::string controller;  ///< controller file at 1 / rate_hz
  /// Called after each sample (time, plant, controller, 1-minute load average): progress.
  std::function<void(double, const ResourceSample&, const ResourceSample&, double)> on_sample;
  /// Throws InputError naming the first option out of range: rate, duration, sample_every_s
  /// and window_s finite and positive, sample_every_s and window_s at most the duration,
  /// at least two windows, work_dir, sdtk and controller given.
  void validate() const;
};

/// A step log read back: rows, rows the node made (its summary) and what is missing.
struct LogCheck {
  std::string path;
  long rows = 0;           ///< complete data rows in the file
  long expected = 0;       ///< rows the node made: plant samples, controller steps
  long gaps = 0;           ///< counter values (plant seq, controller step) missing between rows
  long incomplete = 0;     ///< rows not as wide as the header, or with a cell that is not a number
  long queue_dropped = 0;  ///< rows the node's log queue dropped (controller summary log_dropped)
  /// expected - rows: rows made but not in the file, by any cause.
  long lost() const { return expected - rows; }
};

/// One window of the flight, rows placed by their counter: the plant's sensor-to-command
/// latency (log column latency_ns: per sample, that of the command in force), the
/// controller's wake-up error of its timed wake-ups and update time of its updates (its log
/// columns without their zeros, which mark a step started by an arrival, resp. without a
/// fresh measurement).
struct SoakWindow {
  double from_s = 0, to_s = 0;
  Distribution latency_ns, wake_error_ns, compute_ns;  ///< without histograms
};

struct NodeResources {
  std::string node;  ///< "plant" or "controller"
  std::vector<ResourceSample> samples;
};

struct SoakResult {
  double rate_hz = 0, duration_s = 0, window_s = 0;
  std::vector<NodeResources> nodes;  ///< plant, controller
  LogCheck plant_log, controller_log;
  std::vector<SoakWindow> windows;
  nlohmann::json plant, controller;  ///< the nodes' summaries (--json)
  std::vector<double> load_average;  ///< /proc/loadavg at the start and every sample
};

/// Flies the loop for options.duration_s and reports. Throws Error when a node fails.
SoakResult run_soak(const SoakOptions& options);

/// Reads a node's step log (plant or controller, by its header) into `check` and, for the
/// plant, the latency and for the controller the wake-up error and update time of each
/// window of `window_s` at `rate_hz` (rows placed by their counter) into `windows`.
/// Throws InputError naming the file when it is not a plant or controller log.
void check_step_log(const std::string& path, double rate_hz, double window_s, LogCheck& check,
                    std::vector<SoakWindow>& windows);

/// Keys: rate_hz, duration_s, window_s, load_average [start, ...], nodes {plant, controller}
/// each {rss_kib {first, after_warmup, last, max, growth_after_warmup}, fds {...}, threads
/// {...}, samples [{t_s, rss_kib, fds, threads, log_bytes}]} (after_warmup: the first sample
/// at or past one window; growth: last minus it), logs {plant, controller} each {path, rows,
/// expected, lost, gaps, incomplete, queue_dropped}, windows [{from_s, to_s, latency_ns,
/// wake_error_ns, compute_ns}] (stats.h to_json without histogram), drift {latency_p50_ns,
/// latency_p99_ns, wake_error_p99_ns, compute_p50_ns: last window minus the first after the
/// warm-up; latency_p50_ns_per_h: least-squares slope of the windows after the warm-up},
/// plant, controller (the nodes' summaries).
nlohmann::json to_json(const SoakResult& r);

}  // namespace sdtk::runtime
