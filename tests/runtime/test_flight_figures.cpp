// The pictures of a flight (run demo --out, plot-flight) and of the runtime benchmark (issue 15):
// the files are written with the data they claim (CSV columns and row counts as the logs, PNGs
// that are images), a partial set of logs draws what it holds and says what is missing, and a
// bad log or option writes nothing.
#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "cli_support.h"
#include "sdtk/runtime/bench_figures.h"
#include "sdtk/runtime/csv_log.h"
#include "sdtk/runtime/flight_figures.h"
#include "sdtk/runtime/nodes.h"
#include "sdtk/runtime/stats.h"

namespace fs = std::filesystem;
using Catch::Contains;
using sdtk::runtime::CsvTable;
using sdtk::runtime::read_csv_table;

namespace {

const sdtk::test::Scratch& scratch() {
  static const sdtk::test::Scratch s("sdtk_flight_figures_");
  return s;
}

// A PNG of a drawn figure: the signature and more than an empty canvas.
void require_png(const fs::path& p) {
  INFO(p.string());
  REQUIRE(fs::is_regular_file(p));
  CHECK(fs::file_size(p) > 10000);
  std::ifstream f(p, std::ios::binary);
  char sig[8] = {};
  f.read(sig, 8);
  CHECK(std::string(sig + 1, 3) == "PNG");
}

std::size_t finite_rows(const CsvTable& t, const std::string& column) {
  const int c = t.column(column);
  return static_cast<std::size_t>(
      std::count_if(t.rows.begin(), t.rows.end(), [&](const std::vector<double>& r) { return std::isfinite(r[c]); }));
}

// One short lockstep cascade flight with --out (flown once for every case of this file).
const fs::path& cascade_flight() {
  static const fs::path dir = [] {
    const fs::path d = scratch().path("cascade");
    const auto j = sdtk::test::run_json("run demo --lockstep --duration 2 --json --domain " +
                                        std::to_string(60 + getpid() % 50) + " --out " + d.string());
    REQUIRE(j.contains("figures"));
    return d;
  }();
  return dir;
}

}  // namespace

TEST_CASE("run demo --out writes the flight figures with the data of its logs") {
  const fs::path& d = cascade_flight();
  for (const char* png : {"flight_path.png", "flight_position.png", "flight_attitude.png", "flight_motors.png"})
    require_png(d / png);
  const CsvTable plant = read_csv_table((d / "plant.csv").string());
  const CsvTable position = read_csv_table((d / "flight_position.csv").string());
  CHECK(position.header == std::vector<std::string>{"t_s", "X_m", "Y_m", "Z_m", "psi_rad", "X_ref_m", "Y_ref_m",
                                                    "Z_ref_m", "psi_ref_rad"});
  REQUIRE(position.rows.size() == plant.rows.size());  // one row per plant sample
  for (std::size_t i = 0; i < plant.rows.size(); i += 97) {
    CHECK(position.rows[i][1] == Approx(plant.rows[i][plant.column("X")]).margin(1e-8));
    CHECK(position.rows[i][3] == Approx(plant.rows[i][plant.column("Z")]).margin(1e-8));
  }
  const CsvTable motors = read_csv_table((d / "flight_motors.csv").string());
  CHECK(motors.header.size() == 5);
  CHECK(motors.rows.size() == plant.rows.size());
  // The measurement ages are every finite age of the two nodes' logs.
  std::ifstream age_file(d / "flight_age.csv");
  std::size_t age_rows = 0;
  for (std::string line; std::getline(age_file, line);) ++age_rows;
  CHECK(age_rows - 1 == finite_rows(read_csv_table((d / "attitude.csv").string()), "age_ns") +
                            finite_rows(read_csv_table((d / "position.csv").string()), "age_ns"));
  // The status bands of each node cover the flight once, without overlap.
  std::ifstream status(d / "flight_status.csv");
  std::string line;
  std::getline(status, line);
  CHECK(line == "node,row,from_s,to_s,status,colour");
  std::map<std::string, double> covered;
  while (std::getline(status, line)) {
    std::stringstream ss(line);
    std::string node, row, from, to;
    std::getline(ss, node, ',');
    std::getline(ss, row, ',');
    std::getline(ss, from, ',');
    std::getline(ss, to, ',');
    CHECK(std::stod(to) >= std::stod(from));
    covered[node] += std::stod(to) - std::stod(from);
  }
  for (const char* node : {"plant", "attitude", "position"}) {
    INFO(node);
    CHECK(covered[node] == Approx(2.0).margin(0.02));
  }
  std::ifstream report(d / "report.md");
  const std::string text((std::istreambuf_iterator<char>(report)), {});
  CHECK_THAT(text, Contains("| waypoint |") && Contains("stopped by **duration**") && Contains("Largest tilt"));
}

TEST_CASE("plot-flight draws a partial set of logs and names what is missing") {
  const fs::path& d = cascade_flight();
  SECTION("the attitude node's log alone") {
    const auto out = scratch().path("attitude_only");
    const auto j = sdtk::test::run_json("plot-flight " + (d / "attitude.csv").string() + " --out " + out + " --json");
    require_png(fs::path(out) / "flight_attitude.png");
    require_png(fs::path(out) / "flight_motors.png");
    CHECK_FALSE(fs::exists(fs::path(out) / "flight_path.png"));  // no position in this log
    CHECK(j["waypoints"].empty());
    CHECK_THAT(j["missing"].dump(), Contains("X, Y, Z") && Contains("no plant log"));
    // One row per attitude-log row at a plant time >= 0.
    const CsvTable att = read_csv_table((d / "attitude.csv").string());
    CHECK(read_csv_table(out + "/flight_attitude.csv").rows.size() <= att.rows.size());
    CHECK(read_csv_table(out + "/flight_attitude.csv").rows.size() >= att.rows.size() - 2);
  }
  SECTION("the plant's log and summary") {
    const auto out = scratch().path("plant_only");
    const auto j = sdtk::test::run_json("plot-flight " + (d / "plant.csv").string() + " " +
                                        (d / "plant.json").string() + " --out " + out + " --json");
    for (const char* png : {"flight_path.png", "flight_position.png", "flight_attitude.png", "flight_motors.png"})
      require_png(fs::path(out) / png);
    CHECK(j["waypoints"].size() == 5);  // 2 s of flight: each waypoint held 0.4 s
    CHECK_THAT(j["missing"].dump(), Contains("set-points"));
    std::ifstream age(out + "/flight_age.csv");
    std::string header, row;
    CHECK(std::getline(age, header));
    CHECK_FALSE(std::getline(age, row));  // only nodes measure an age
  }
}

TEST_CASE("plot-flight writes nothing for a bad log or option") {
  const fs::path& d = cascade_flight();
  const auto not_a_log = scratch().file("not_a_log.csv", "a,b\n1,2\n");
  std::ifstream plant(d / "plant.csv");
  std::string header;
  std::getline(plant, header);
  const auto no_rows = scratch().file("no_rows.csv", header + "\n");
  const auto truncated = scratch().file("truncated.csv", header + "\n0,1,2\n");
  const std::string log = (d / "plant.csv").string();
  sdtk::test::check_refusals(
      scratch(),
      {{"missing log", "plot-flight " + scratch().path("none.csv"), 2, {"none.csv", "no such file"}},
       {"not a node log", "plot-flight " + not_a_log, 2, {"not_a_log.csv", "not a node's step log"}},
       {"no rows", "plot-flight " + no_rows, 2, {"no_rows.csv", "no rows"}},
       {"short row", "plot-flight " + truncated, 2, {"truncated.csv:2:", "cells"}},
       {"given twice", "plot-flight " + log + " " + log, 2, {"given twice"}},
       {"not a plant summary", "plot-flight " + log + " " + (d / "attitude.json").string(), 2, {"not a plant summary"}},
       {"tilt limit out of range", "plot-flight " + log + " --tilt-limit 3", 1, {"--tilt-limit"}},
       {"tilt limit with a flight file",
        "plot-flight " + log + " --tilt-limit 0.3 --flight " + (d / "flight.yaml").string(),
        1,
        {"--tilt-limit"}},
       {"bad waypoints", "plot-flight " + log + " --waypoints 1,x", 2, {"--waypoints"}},
       {"negative hold", "plot-flight " + log + " --waypoint-hold -1", 1, {"--waypoint-hold"}},
       {"a node's --out without --log", "run plant --duration 1", 1, {"--out", "needs --log"}}},
      "--out");
}

namespace {

// A benchmark of one rate and round with the logs bench.cpp would leave: plant and controller
// step logs and cyclictest's histogram, with known samples.
sdtk::runtime::RuntimeBenchmark synthetic_bench(const fs::path& dir, double rate, int steps, bool cascade) {
  using nlohmann::json;
  const std::string tag = fmt::format("{}hz_r0", rate);
  {
    std::ofstream plant(dir / ("plant_" + tag + ".csv"));
    plant << fmt::format("{}\n", fmt::join(sdtk::runtime::plant_log_header(), ","));
    for (int k = 0; k < steps; ++k) {  // a new latency every sample: 100 us, one 20 ms stall
      std::vector<std::string> row(sdtk::runtime::plant_log_header().size(), "0");
      row[0] = fmt::format("{}", k / rate);
      row.back() = fmt::format("{}", k == steps / 2 ? 2e7 : 1e5 + k);
      plant << fmt::format("{}\n", fmt::join(row, ","));
    }
    std::ofstream ctrl(dir / ("controller_" + tag + ".csv"));
    const auto h = sdtk::runtime::controller_log_header();
    ctrl << fmt::format("{}\n", fmt::join(h, ","));
    for (int k = 0; k <= steps; ++k) {
      std::vector<std::string> row(h.size(), "0");
      row[0] = fmt::format("{}", k / rate);
      row[1] = fmt::format("{}", k);
      row[h.size() - 3] = "2000";  // compute_ns
      ctrl << fmt::format("{}\n", fmt::join(row, ","));
    }
    std::ofstream cyc(dir / ("cyclictest_" + tag + ".txt"));
    cyc << "# Histogram\n000040 000090\n000300 000010\n# Histogram Overflow at cycle number:\n";
  }
  const json dist = {{"count", steps},
                     {"min_ns", 1e5},
                     {"mean_ns", 1e5},
                     {"p50_ns", 1e5},
                     {"p90_ns", 1e5},
                     {"p99_ns", 1e5},
                     {"p99_9_ns", 2e7},
                     {"max_ns", 2e7},
                     {"histogram", json::array({{{"from_ns", 4e4}, {"to_ns", 6e4}, {"count", steps}}})}};
  sdtk::runtime::RuntimeBenchmark b;
  b.rate_hz = rate;
  b.duration_s = steps / rate;
  b.scalar_flops_per_s = 1e9;
  sdtk::runtime::BenchRound r;
  r.controller = {{"compute_ns", dist}, {"wake_error_ns", dist}};
  r.plant = {{"latency_ns", dist}, {"wake_error_ns", dist}};
  r.ddsperf.ran = true;
  r.ddsperf.count = 100;
  r.ddsperf.half_rtt_p50_ns = 4e4;
  r.ddsperf.half_rtt_p90_ns = 5e4;
  r.ddsperf.half_rtt_p99_ns = 9e4;
  r.ddsperf.half_rtt_max_ns = 2e5;
  r.cyclictest.ran = true;
  r.cyclictest.latency_ns = sdtk::runtime::summarize(std::vector<double>(100, 4e4));
  if (cascade) {  // the cascade's rows (BenchOptions::flight_file)
    r.cascade_plant = r.plant;
    r.cascade_attitude = r.controller;
    r.cascade_position = r.controller;
    r.cascade_cyclictest = r.cyclictest;
    std::ofstream cyc(dir / ("cyclictest_cascade_" + tag + ".txt"));
    cyc << "# Histogram\n000050 000070\n";
  }
  b.rounds.push_back(r);
  return b;
}

}  // namespace

TEST_CASE("bench runtime figures hold the samples of its logs and baselines") {
  const fs::path dir = scratch().path("bench");
  fs::create_directories(dir);
  const bool cascade = GENERATE(false, true);
  const std::vector<sdtk::runtime::RuntimeBenchmark> runs{synthetic_bench(dir, 200, 400, cascade),
                                                          synthetic_bench(dir, 500, 1000, cascade)};
  const nlohmann::json machine = {
      {"cpu", "test CPU"}, {"online_cpus", 2}, {"kernel", "Linux"}, {"kernel_version", "#1"}};
  const auto files = sdtk::runtime::write_bench_figures(runs, machine, dir.string());
  for (const char* png : {"bench_histograms.png", "bench_percentiles.png", "bench_timeseries.png"}) {
    CHECK(std::find(files.begin(), files.end(), png) != files.end());
    require_png(dir / png);
  }
  const CsvTable pct = read_csv_table((dir / "bench_percentiles.csv").string());
  REQUIRE(pct.rows.size() == 2);
  CHECK(pct.header.size() == 1 + 7 * 5);
  CHECK(std::isfinite(pct.rows[0][pct.column("cascade_latency_p50_ns")]) == cascade);
  CHECK(pct.rows[0][pct.column("ddsperf_rtt_p50_ns")] == Approx(8e4));  // the printed half, doubled
  CHECK(pct.rows[1][pct.column("rate_hz")] == 500);
  // Histograms: every sample of the loop's summaries and of cyclictest's histogram.
  std::ifstream hist(dir / "bench_histograms.csv");
  std::string line;
  std::getline(hist, line);
  CHECK(line == "rate_hz,series,from_ns,to_ns,count,fraction,fraction_per_decade");
  std::map<std::string, double> counts;
  while (std::getline(hist, line)) {
    std::stringstream ss(line);
    std::string rate, series, from, to, count;
    for (auto* cell : {&rate, &series, &from, &to, &count}) std::getline(ss, *cell, ',');
    counts[rate + " " + series] += std::stod(count);
  }
  CHECK(counts["200 loop_latency"] == 400);
  CHECK(counts["500 loop_latency"] == 1000);
  CHECK(counts["200 cyclictest"] == 100);
  CHECK(counts["500 loop_wake"] == 1000);
  CHECK(counts["500 cascade_latency"] == (cascade ? 1000 : 0));
  CHECK(counts["500 cascade_cyclictest"] == (cascade ? 70 : 0));
  // The time series: every latency sample and every controller step after the start.
  std::ifstream ts(dir / "bench_timeseries.csv");
  std::size_t rows = 0;
  for (std::getline(ts, line); std::getline(ts, line);) ++rows;
  CHECK(rows == 400 + 400 + 1000 + 1000);
}
