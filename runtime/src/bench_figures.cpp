#include "sdtk/runtime/bench_figures.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "sdtk/model/error.h"
#include "sdtk/model/gnuplot.h"
#include "sdtk/runtime/csv_log.h"
#include "sdtk/runtime/process.h"

namespace sdtk::runtime {

namespace {

namespace fs = std::filesystem;

// One colour per series in every bench figure.
struct SeriesStyle {
  const char* key;
  const char* title;
  const char* colour;
};
constexpr SeriesStyle kLatency{"loop_latency", "loop sensor-to-command", "#1f77b4"};
constexpr SeriesStyle kDdsperf{"ddsperf_rtt", "ddsperf round trip", "#ff7f0e"};
constexpr SeriesStyle kWake{"loop_wake", "loop wake-up error", "#2ca02c"};
constexpr SeriesStyle kCompute{"loop_compute", "controller update", "#9467bd"};
constexpr SeriesStyle kCyclictest{"cyclictest", "cyclictest wake-up", "#d62728"};
// The cascade's inner loop (BenchOptions::flight_file): its plant's latency, the attitude node's
// wake-ups and the cyclictest run beside that node.
constexpr SeriesStyle kCascadeLatency{"cascade_latency", "cascade inner loop sensor-to-command", "#17becf"};
constexpr SeriesStyle kCascadeWake{"cascade_wake", "attitude node wake-up error", "#8c564b"};
constexpr SeriesStyle kCascadeCyclictest{"cascade_cyclictest", "cyclictest beside the attitude node", "#e377c2"};
constexpr std::array<const SeriesStyle*, 7> kPercentileSeries{
    &kLatency, &kDdsperf, &kWake, &kCyclictest, &kCascadeLatency, &kCascadeWake, &kCascadeCyclictest};

// Log-spaced bins, 10 per decade from 100 ns to 1 s.
constexpr double kFirstEdgeNs = 100;
constexpr int kBinsPerDecade = 10, kBins = 7 * kBinsPerDecade;
double edge(int i) { return kFirstEdgeNs * std::pow(10.0, static_cast<double>(i) / kBinsPerDecade); }

std::ofstream open(const fs::path& path, std::vector<std::string>& files) {
  std::ofstream f(path);
  if (!f) throw InputError(fmt::format("{}: cannot write file", path.string()));
  files.push_back(path.filename().string());
  return f;
}

// The files of one round, named as bench.cpp names them ("500hz_r0").
std::string tag(double rate_hz, std::size_t round) { return fmt::format("{}hz_r{}", rate_hz, round); }

// The round whose latency ratio is the median (the one to_json details).
std::size_t typical_round(const nlohmann::json& j) {
  const double median = j["ratios"]["latency_p50_over_rtt"].get<double>();
  std::size_t typical = 0;
  for (std::size_t i = 0; i < j["rounds"].size(); ++i)
    if (j["rounds"][i]["ratios"]["latency_p50_over_rtt"].get<double>() == median) typical = i;
  return typical;
}

struct TimedSamples {
  std::vector<double> t_s, ns;
};

// The plant's log repeats the last latency until a new command arrives: each change is a sample
// (of the time series; a second command in one period is not in the log).
TimedSamples loop_latency(const std::string& plant_log) {
  const CsvTable t = read_csv_table(plant_log);
  const int ct = t.column("t"), cl = t.column("latency_ns");
  TimedSamples s;
  double last = std::nan("");
  for (const auto& r : t.rows)
    if (std::isfinite(r[cl]) && r[cl] != last) {
      s.t_s.push_back(r[ct]);
      s.ns.push_back(last = r[cl]);
    }
  return s;
}

// The controller's update time per step (its log; step 0 is the start, before the loop runs).
TimedSamples loop_compute(const std::string& controller_log) {
  const CsvTable t = read_csv_table(controller_log);
  const int ct = t.column("t"), cc = t.column("compute_ns"), cs = t.column("step");
  TimedSamples s;
  for (const auto& r : t.rows)
    if (r[cs] > 0 && std::isfinite(r[cc])) {
      s.t_s.push_back(r[ct]);
      s.ns.push_back(r[cc]);
    }
  return s;
}

// cyclictest -h: "latency_us count" lines (1 us bins).
std::vector<std::pair<double, double>> cyclictest_histogram(const std::string& file) {
  std::vector<std::pair<double, double>> bins;
  std::istringstream in(read_text_file(file));
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    double us, count;
    if (ls >> us >> count && count > 0) bins.emplace_back(us * 1e3, count);
  }
  return bins;
}

// Adds `count` samples at `ns` to the log bins (below the first edge: the first bin).
void bin(std::vector<double>& counts, double ns, double count) {
  const int i = ns <= kFirstEdgeNs ? 0 : static_cast<int>(std::floor(std::log10(ns / kFirstEdgeNs) * kBinsPerDecade));
  counts[static_cast<std::size_t>(std::clamp(i, 0, kBins - 1))] += count;
}

// One histogram as rows of bins: count, fraction of the samples and fraction per decade of
// latency (bins of different widths, the summary's and cyclictest's, compare on the last).
void write_histogram_rows(std::ofstream& out, double rate, const SeriesStyle& s,
                          const std::vector<std::tuple<double, double, double>>& bins) {
  double total = 0;
  for (const auto& [from, to, count] : bins) total += count;
  for (const auto& [from, to, count] : bins) {
    const double fraction = total > 0 ? count / total : 0.0;
    out << fmt::format("{:g},{},{:.6g},{:.6g},{:g},{:.6g},{:.6g}\n", rate, s.key, from, to, count, fraction,
                       fraction / std::log10(to / from));
  }
}

std::vector<std::tuple<double, double, double>> log_bins(const std::vector<double>& counts) {
  std::vector<std::tuple<double, double, double>> bins;
  for (int i = 0; i < kBins; ++i) bins.emplace_back(edge(i), edge(i + 1), counts[static_cast<std::size_t>(i)]);
  return bins;
}

// A summary's histogram (stats.h: log-spaced from min to max); a bin of zero width (all samples
// equal) is widened to 1 % so that its density is finite.
std::vector<std::tuple<double, double, double>> summary_bins(const nlohmann::json& d) {
  std::vector<std::tuple<double, double, double>> bins;
  for (const auto& b : d["histogram"]) {
    const double from = std::max(b["from_ns"].get<double>(), 1.0), to = std::max(b["to_ns"].get<double>(), from * 1.01);
    bins.emplace_back(from, to, b["count"].get<double>());
  }
  return bins;
}

// The percentile columns of one series: p50, p90, p99, p99.9, max (ns; nan where there is none).
constexpr int kPercentiles = 5;
std::string percentile_cells(const nlohmann::json& d) {
  return fmt::format("{:.6g},{:.6g},{:.6g},{:.6g},{:.6g}", d["p50_ns"].get<double>(), d["p90_ns"].get<double>(),
                     d["p99_ns"].get<double>(), d["p99_9_ns"].get<double>(), d["max_ns"].get<double>());
}
constexpr const char* kNoPercentiles = "nan,nan,nan,nan,nan";

struct BenchData {
  double duration_s = 0;
  bool cascade = false;  // every run has the cascade's rows
  std::vector<double> rates;
  std::vector<nlohmann::json> json;  // to_json of each run
};

void write_data(const std::vector<RuntimeBenchmark>& runs, const BenchData& b, const fs::path& dir,
                std::vector<std::string>& files) {
  auto hist = open(dir / "bench_histograms.csv", files);
  hist << "rate_hz,series,from_ns,to_ns,count,fraction,fraction_per_decade\n";
  auto pct = open(dir / "bench_percentiles.csv", files);
  pct << "rate_hz";  // per series (kPercentileSeries order): p50, p90, p99, p99.9, max
  for (const SeriesStyle* st : kPercentileSeries)
    for (const char* p : {"p50", "p90", "p99", "p99_9", "max"}) pct << fmt::format(",{}_{}_ns", st->key, p);
  pct << "\n";
  auto ts = open(dir / "bench_timeseries.csv", files);
  ts << "rate_hz,round,series,t_s,value_ns\n";
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const auto& j = b.json[r];
    const double rate = b.rates[r];
    const std::size_t round = typical_round(j);
    const std::string name = tag(rate, round);
    const TimedSamples lat = loop_latency((dir / ("plant_" + name + ".csv")).string());
    const TimedSamples compute = loop_compute((dir / ("controller_" + name + ".csv")).string());
    std::vector<double> c_cyc(kBins);
    if (runs[r].rounds[round].cyclictest.ran)
      for (const auto& [ns, count] : cyclictest_histogram((dir / ("cyclictest_" + name + ".txt")).string()))
        bin(c_cyc, ns, count);
    // The loop's histograms are its summaries' (every sample): the plant log keeps one latency
    // per sample (a second command in the same period overwrites the first), and the wake-ups
    // are not in the controller's log (with --wake arrival the logged steps run on arrival).
    write_histogram_rows(hist, rate, kLatency, summary_bins(runs[r].rounds[round].plant["latency_ns"]));
    write_histogram_rows(hist, rate, kWake, summary_bins(runs[r].rounds[round].controller["wake_error_ns"]));
    write_histogram_rows(hist, rate, kCyclictest, log_bins(c_cyc));
    const BenchRound& t = runs[r].rounds[round];
    if (b.cascade) {
      std::vector<double> c_casc(kBins);
      if (t.cascade_cyclictest.ran)
        for (const auto& [ns, count] : cyclictest_histogram((dir / ("cyclictest_cascade_" + name + ".txt")).string()))
          bin(c_casc, ns, count);
      write_histogram_rows(hist, rate, kCascadeLatency, summary_bins(t.cascade_plant["latency_ns"]));
      write_histogram_rows(hist, rate, kCascadeWake, summary_bins(t.cascade_attitude["wake_error_ns"]));
      write_histogram_rows(hist, rate, kCascadeCyclictest, log_bins(c_casc));
    }
    const auto& dp = j["ddsperf"];
    // ddsperf: the printed half round trips, doubled; it prints no p99.9.
    const std::string ddsperf =
        dp["ran"].get<bool>()
            ? fmt::format("{:.6g},{:.6g},{:.6g},nan,{:.6g}", 2 * dp["half_rtt_p50_ns"].get<double>(),
                          2 * dp["half_rtt_p90_ns"].get<double>(), 2 * dp["half_rtt_p99_ns"].get<double>(),
                          2 * dp["half_rtt_max_ns"].get<double>())
            : kNoPercentiles;
    const bool cascade = j.contains("cascade");
    pct << fmt::format(
        "{:g},{},{},{},{},{},{},{}\n", rate, percentile_cells(j["latency_ns"]), ddsperf,
        percentile_cells(j["wake_error_ns"]),
        j["cyclictest"]["ran"].get<bool>() ? percentile_cells(j["cyclictest"]["latency_ns"]) : kNoPercentiles,
        cascade ? percentile_cells(j["cascade"]["latency_ns"]) : kNoPercentiles,
        cascade ? percentile_cells(j["cascade"]["wake_error_ns"]) : kNoPercentiles,
        cascade && j["cascade"]["cyclictest"]["ran"].get<bool>()
            ? percentile_cells(j["cascade"]["cyclictest"]["latency_ns"])
            : kNoPercentiles);
    for (std::size_t i = 0; i < lat.ns.size(); ++i)
      ts << fmt::format("{:g},{},{},{:.9g},{:.6g}\n", rate, round, kLatency.key, lat.t_s[i], lat.ns[i]);
    for (std::size_t i = 0; i < compute.ns.size(); ++i)
      ts << fmt::format("{:g},{},{},{:.9g},{:.6g}\n", rate, round, kCompute.key, compute.t_s[i], compute.ns[i]);
  }
}

std::string caption(const nlohmann::json& machine, const RuntimeBenchmark& first) {
  return fmt::format("{} ({} CPUs), {} {}; {} round(s) of {:g} s per rate", machine["cpu"].get<std::string>(),
                     machine["online_cpus"].get<long>(), machine["kernel"].get<std::string>(),
                     machine["kernel_version"].get<std::string>(), first.rounds.size(), first.duration_s);
}

// A series of a CSV in long form (rate in column 1, the series' name in `name_column`),
// filtered by rate and series (gnuplot ternary).
std::string filtered(const std::string& column, double rate, const SeriesStyle& s, int name_column = 2) {
  return fmt::format("(($1 == {:g} && strcol({}) eq '{}') ? {} : NaN)", rate, name_column, s.key, column);
}

std::string histogram_panel(double rate, const std::vector<const SeriesStyle*>& series, bool latency,
                            const nlohmann::json& j) {
  std::vector<std::string> plots;
  for (const SeriesStyle* s : series)
    plots.push_back(
        fmt::format("'bench_histograms.csv' using (sqrt($3*$4)/1e3):{} with histeps lw 2 lc rgb '{}' title '{}'",
                    filtered("($7 > 0 ? $7 : 1e-9)", rate, *s), s->colour, s->title));
  std::string arrows;
  if (latency && j["ddsperf"]["ran"].get<bool>()) {
    const double p50 = 2 * j["ddsperf"]["half_rtt_p50_ns"].get<double>(),
                 p99 = 2 * j["ddsperf"]["half_rtt_p99_ns"].get<double>();
    arrows = fmt::format(
        "set arrow 1 from {0:g},graph 0 to {0:g},graph 1 nohead lw 2 dt 2 lc rgb '{2}'\n"
        "set arrow 2 from {1:g},graph 0 to {1:g},graph 1 nohead lw 2 dt 3 lc rgb '{2}'\n",
        p50 / 1e3, p99 / 1e3, kDdsperf.colour);
    plots.push_back(fmt::format("NaN with lines lw 2 dt 2 lc rgb '{}' title 'ddsperf round trip p50 (dotted: p99)'",
                                kDdsperf.colour));
  }
  return fmt::format("set title '{:g} Hz: {}' noenhanced\n{}plot {}\nunset arrow\n", rate,
                     latency ? "sensor-to-command latency" : "wake-up error", arrows, fmt::join(plots, ", \\\n  "));
}

// The start of a figure: the PNG `file`, width x height px, one multiplot of rows x cols panels.
std::string multiplot(const char* file, int width, std::size_t height, std::size_t rows, int cols,
                      const std::string& title) {
  return fmt::format(
      "set terminal pngcairo size {},{} font 'Sans,11'\nset output '{}'\n"
      "set multiplot layout {},{} title {} noenhanced\n",
      width, height, file, rows, cols, gnuplot_text(title));
}

std::string histogram_figure(const BenchData& b, const std::string& cap) {
  const std::size_t n = b.rates.size();
  std::string s =
      multiplot(
          "bench_histograms.png", 1600, 300 * n + 80, n, 2,
          fmt::format("Latency and wake-up of the loop beside its baselines (same run; the loop: its summaries' 12 "
                      "log bins, cyclictest: 10 bins per decade)\n{}",
                      cap)) +
      "set logscale xy\nset xrange [0.1:1e5]\nset yrange [1e-4:100]\n"
      "set format x '%g'\nset format y '10^{%T}'\nset xlabel 'latency [us] (log scale)'\n"
      "set ylabel 'fraction of samples per decade'\nset key top left Left reverse\n";
  for (std::size_t r = 0; r < n; ++r) {
    std::vector<const SeriesStyle*> latency{&kLatency}, wake{&kWake, &kCyclictest};
    if (b.cascade) {
      latency.push_back(&kCascadeLatency);
      wake.insert(wake.end(), {&kCascadeWake, &kCascadeCyclictest});
    }
    s += histogram_panel(b.rates[r], latency, true, b.json[r]);
    s += histogram_panel(b.rates[r], wake, false, b.json[r]);
  }
  return s +
         "unset multiplot\nunset logscale\nset format x '%g'\nset format y '%g'\nset xrange [*:*]\nset yrange [*:*]\n";
}

// p50 (solid), p99 (dashed) and max (dotted) of each series against the rate, log-log.
std::string percentile_figure(const BenchData& b, const std::string& cap) {
  std::vector<std::string> tics;
  for (double r : b.rates) tics.push_back(fmt::format("{:g}", r));
  std::string s = multiplot("bench_percentiles.png", 1400, b.cascade ? 800 : 700, 1, 2,
                            fmt::format("Percentiles against the rate (solid p50, dashed p99, dotted max)\n{}", cap)) +
                  fmt::format(
                      "set logscale xy\nset xlabel 'loop (inner) rate [Hz]'\n"
                      "set format y '%g'\nset key outside bottom center horizontal maxcols 3\n"
                      "set xtics ({})\nset offsets graph 0.05, graph 0.05, graph 0.05, graph 0.05\n",
                      fmt::join(tics, ", "));
  using Panel = std::pair<const char*, std::vector<const SeriesStyle*>>;
  std::vector<Panel> panels{{"sensor-to-command latency", {&kLatency, &kDdsperf}},
                            {"wake-up error", {&kWake, &kCyclictest}}};
  if (b.cascade) {
    panels[0].second.push_back(&kCascadeLatency);
    panels[1].second.insert(panels[1].second.end(), {&kCascadeWake, &kCascadeCyclictest});
  }
  for (const auto& [title, series] : panels) {
    std::vector<std::string> plots;
    for (const SeriesStyle* st : series) {
      const auto first = 2 + kPercentiles * (std::find(kPercentileSeries.begin(), kPercentileSeries.end(), st) -
                                             kPercentileSeries.begin());
      for (const auto& [offset, dash, what] : {std::tuple{0, 1, "p50"}, {2, 2, "p99"}, {4, 3, "max"}})
        plots.push_back(
            fmt::format("'bench_percentiles.csv' using 1:(${}/1e3) with linespoints lw 2 pt 7 dt {} lc rgb "
                        "'{}' title '{} {}'",  // ns in the CSV, us on the axis
                        first + offset, dash, st->colour, st->title, what));
    }
    s += fmt::format("set title '{0}'\nset ylabel '{0} [us]'\nplot {1}\n", title, fmt::join(plots, ", \\\n  "));
  }
  return s +
         "unset multiplot\nunset logscale\nset offsets 0,0,0,0\nset format y '%g'\nset key default\nset xtics autofreq\n";
}

// Per rate: the typical round's latency and controller update time over the run, log y.
std::string timeseries_figure(const BenchData& b, const std::string& cap) {
  const std::size_t n = b.rates.size();
  std::string s =
      multiplot(
          "bench_timeseries.png", 1600, 260 * n + 100, n, 1,
          fmt::format("Each step of one run (the round with the median latency ratio): a stall is a spike\n{}", cap)) +
      fmt::format(
          "set logscale y\nset xlabel 'plant time in the run [s]'\nset ylabel 'per step [us]'\n"
          "set key outside right top\nset yrange [0.1:*]\nset format y '%g'\nset xrange [0:{:g}]\n"
          "set offsets 0, 0, graph 0.08, 0\n",
          b.duration_s);
  for (std::size_t r = 0; r < n; ++r) {
    const double rate = b.rates[r];
    const auto& j = b.json[r];
    std::vector<std::string> plots;
    for (const SeriesStyle& st : {kLatency, kCompute})
      plots.push_back(fmt::format("'bench_timeseries.csv' using 4:{} with points pt 7 ps 0.3 lc rgb '{}' title '{}'",
                                  filtered("($5/1e3)", rate, st, 3), st.colour, st.title));
    plots.push_back(fmt::format("{:g} with lines dt 2 lw 2 lc rgb '#000000' title 'period'", 1e6 / rate));
    s += fmt::format("set title '{:g} Hz, round {}'\nplot {}\n", rate, typical_round(j), fmt::join(plots, ", \\\n  "));
  }
  return s +
         "unset multiplot\nunset logscale\nset format y '%g'\nset yrange [*:*]\nset xrange [*:*]\nset offsets 0,0,0,0\n";
}

}  // namespace

std::vector<std::string> write_bench_figures(const std::vector<RuntimeBenchmark>& runs, const nlohmann::json& machine,
                                             const std::string& folder) {
  if (runs.empty()) throw InputError("bench figures: no run");
  const fs::path dir(folder);
  BenchData b;
  b.duration_s = runs.front().duration_s;
  b.cascade = std::all_of(runs.begin(), runs.end(), [](const RuntimeBenchmark& r) {
    return std::all_of(r.rounds.begin(), r.rounds.end(),
                       [](const BenchRound& x) { return !x.cascade_plant.is_null(); });
  });
  for (const auto& r : runs) {
    b.rates.push_back(r.rate_hz);
    b.json.push_back(to_json(r));
  }
  std::vector<std::string> files;
  write_data(runs, b, dir, files);
  const std::string cap = caption(machine, runs.front());
  {
    auto out = open(dir / "bench_figures.gp", files);
    out << "set grid\nset datafile separator ','\nset datafile columnheaders\n"
        << histogram_figure(b, cap) << percentile_figure(b, cap) << timeseries_figure(b, cap);
  }
  run_gnuplot(folder, "bench_figures.gp", "bench_gnuplot.log");
  for (const char* png : {"bench_histograms.png", "bench_percentiles.png", "bench_timeseries.png"})
    files.push_back(png);
  return files;
}

}  // namespace sdtk::runtime
