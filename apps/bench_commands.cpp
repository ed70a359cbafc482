// sdtk bench runtime: per-step latency of the DDS loop and its baselines (runtime/bench.h).
#include <fmt/format.h>
#include <stdlib.h>

#include <filesystem>
#include <memory>

#include "cli_checks.h"
#include "command_registry.h"
#include "sdtk/lab/demo.h"
#include "sdtk/lab/demo_flight.h"
#include "sdtk/model/error.h"
#include "sdtk/runtime/bench.h"
#include "sdtk/runtime/bench_figures.h"
#include "sdtk/runtime/flight.h"
#include "sdtk/runtime/process.h"
#include "sdtk/runtime/security.h"

namespace sdtk::cli {
namespace {

using namespace sdtk::runtime;

struct BenchArgs {
  std::vector<double> rates;
  double duration_s = 5;
  int rounds = 3;
  int domain = 0;
  int priority = 80;
  int cpu = -1;
  std::string placement = "shared";
  std::string out_dir;
  bool json = false;
  std::string secure;
};

std::string row(const char* name, const nlohmann::json& d) {
  return fmt::format("  {:<20} p50 {:>9}  p90 {:>9}  p99 {:>9}  p99.9 {:>9}  max {:>9}", name,
                     format_duration_ns(d["p50_ns"]), format_duration_ns(d["p90_ns"]), format_duration_ns(d["p99_ns"]),
                     format_duration_ns(d["p99_9_ns"]), format_duration_ns(d["max_ns"]));
}

// "shared (CPU 1)", "split (vehicle CPU 1, plant CPU 0)", "free".
std::string placement_text(const nlohmann::json& p) {
  const int vehicle = p["vehicle_cpu"].get<int>(), ground = p["ground_cpu"].get<int>();
  switch (parse_enum(kPlacementNames, p["name"].get<std::string>(), "placement")) {
    case Placement::kShared: return fmt::format("shared (CPU {})", vehicle);
    case Placement::kSplit: return fmt::format("split (vehicle CPU {}, plant CPU {})", vehicle, ground);
    case Placement::kFree: break;
  }
  return "free";
}

void print_histogram(const char* name, const nlohmann::json& d) {
  Distribution dist;
  for (const auto& b : d["histogram"]) dist.histogram.push_back({b["from_ns"], b["to_ns"], b["count"]});
  fmt::print("  {} histogram:\n{}", name, format_histogram(dist, "    "));
}

// The cascade's inner loop (attitude node on the vehicle) beside the single loop's rows.
void print_cascade(const nlohmann::json& j) {
  const auto& c = j["cascade"];
  const auto& r = j["ratios"];
  fmt::print("  cascade (attitude node at this rate, position node at {} Hz):\n",
             c["position"]["rate_hz"].is_number() ? c["position"]["rate_hz"].get<double>() : 0.0);
  fmt::print("{}; ratio p50 over the round trip {:.2f}\n", row("  IMU-to-command", c["latency_ns"]),
             r["cascade_latency_p50_over_rtt"].get<double>());
  fmt::print("{}; ratio p99 over cyclictest {:.2f}\n", row("  wake-up error", c["wake_error_ns"]),
             r["cascade_wake_p99_over_cyclictest"].get<double>());
  fmt::print("{}\n", row("  attitude update", c["compute_ns"]));
  fmt::print("  {:<20} latency p50 {:+.1f} us, update p50 {:+.2f} us (cascade minus single, same round)\n",
             "  extra cost", c["extra_latency_p50_ns"].get<double>() / 1e3,
             c["extra_compute_p50_ns"].get<double>() / 1e3);
}

void run_bench_runtime(const BenchArgs& a) {
  for (const char* node : {"plant", "controller"})  // before anything is written
    if (!a.secure.empty()) security_files(a.secure, node);
  BenchOptions base;
  base.duration_s = a.duration_s;
  base.rounds = a.rounds;
  base.domain = a.domain;
  base.fifo_priority = a.priority;
  base.cpu = a.cpu;
  base.placement = parse_enum(kPlacementNames, a.placement, "--placement");
  base.sdtk = self_executable();
  base.secure_dir = a.secure;
  base.validate();  // before anything is written
  OutputFolder folder(a.out_dir, "sdtk-bench-");
  const std::string dir = folder.path();
  const std::vector<double> rates = a.rates.empty() ? std::vector<double>{100, 200, 500, 1000} : a.rates;
  const auto machine = machine_description();
  nlohmann::json runs = nlohmann::json::array();
  std::vector<RuntimeBenchmark> results;
  if (!a.json)
    fmt::print("machine: {} ({} CPUs), {} {}\n", machine["cpu"].get<std::string>(), machine["online_cpus"].get<long>(),
               machine["kernel"].get<std::string>(), machine["kernel_version"].get<std::string>());
  for (double rate : rates) {
    BenchOptions o = base;
    o.rate_hz = rate;
    o.work_dir = dir;
    // The lab's structure beside the single loop: the demo's cascade at this inner rate.
    o.flight_file = (std::filesystem::path(dir) / fmt::format("flight_{}hz.yaml", rate)).string();
    save_flight(o.flight_file, lab::demo_flight(qball::Parameters{}, rate, o.outer_rate_hz, "lqr"));
    results.push_back(run_runtime_benchmark(o, lab::bench_controllers(qball::Parameters{}, rate)));
    const auto j = to_json(results.back());
    runs.push_back(j);
    if (a.json) continue;
    fmt::print("\n{} Hz, {} round(s) of {} s, payload {} B, placement {}, controller {}\n", rate, a.rounds,
               a.duration_s, j["payload_bytes"].get<long>(), placement_text(j["placement"]),
               j["controller"]["realtime"]["fifo"].get<bool>()
                   ? fmt::format("SCHED_FIFO {}", j["controller"]["realtime"]["priority"].get<int>())
                   : std::string("default scheduling"));
    fmt::print("{}\n", row("controller update", j["compute_ns"]));
    const auto& fl = j["flops"];
    fmt::print(
        "  {:<20} {} flop -> {} at the scalar rate {:.2f} Gflop/s; 6-state H2 update {} flop: {:.1f} ns "
        "measured, {} bound\n",
        "  baseline", fl["update"].get<long>(), format_duration_ns(fl["update_bound_ns"]),
        fl["scalar_flops_per_s"].get<double>() / 1e9, fl["h2_update"].get<long>(), fl["h2_update_ns"].get<double>(),
        format_duration_ns(fl["h2_update_bound_ns"]));
    fmt::print("{}\n", row("sensor-to-command", j["latency_ns"]));
    const auto& dp = j["ddsperf"];
    if (dp["ran"].get<bool>())
      fmt::print("  {:<20} ddsperf round trip p50 {} (printed half {}), p99 half {}, max half {}; ratio p50 {:.2f}\n",
                 "  baseline", format_duration_ns(dp["rtt_p50_ns"]), format_duration_ns(dp["half_rtt_p50_ns"]),
                 format_duration_ns(dp["half_rtt_p99_ns"]), format_duration_ns(dp["half_rtt_max_ns"]),
                 j["ratios"]["latency_p50_over_rtt"].get<double>());
    else fmt::print("  {:<20} ddsperf: {}\n", "  baseline", dp["error"].get<std::string>());
    if (j.contains("secure"))
      fmt::print("{}; over plain p50 {:.2f} (median of the rounds)\n",
                 row("  with DDS Security", j["secure"]["latency_ns"]),
                 j["ratios"]["secure_latency_p50_over_plain"].get<double>());
    fmt::print("{}\n", row("wake-up error", j["wake_error_ns"]));
    const auto& ct = j["cyclictest"];
    if (ct["ran"].get<bool>())
      fmt::print("{}; ratio p99 {:.2f}\n", row("  cyclictest", ct["latency_ns"]),
                 j["ratios"]["wake_p99_over_cyclictest"].get<double>());
    else fmt::print("  {:<20} cyclictest: {}\n", "  baseline", ct["error"].get<std::string>());
    fmt::print("{}\n", row("plant sample wake-up", j["plant_wake_error_ns"]));
    std::string per_round;
    for (const auto& r : j["rounds"])
      per_round += fmt::format(" {:.2f}/{:.2f}", r["ratios"]["latency_p50_over_rtt"].get<double>(),
                               r["ratios"]["wake_p99_over_cyclictest"].get<double>());
    fmt::print("  ratios per round (latency p50 / round trip, wake p99 / cyclictest):{}; median {:.2f} / {:.2f}\n",
               per_round, j["ratios"]["latency_p50_over_rtt"].get<double>(),
               j["ratios"]["wake_p99_over_cyclictest"].get<double>());
    fmt::print("  (detail above: the round with the median latency ratio)\n");
    fmt::print("  steps {}, overruns {}, missed periods {}\n", j["controller"]["steps"].get<long>(),
               j["controller"]["overruns"].get<long>(), j["controller"]["missed_periods"].get<long>());
    print_cascade(j);
    print_histogram("sensor-to-command", j["latency_ns"]);
    print_histogram("wake-up error", j["wake_error_ns"]);
  }
  folder.keep();  // the measurements ran: their logs stay, also when a figure fails
  const std::vector<std::string> figures = write_bench_figures(results, machine, dir);
  if (a.json) print_json({{"machine", machine}, {"runs", runs}, {"out_dir", dir}, {"figures", figures}});
  else
    fmt::print(
        "\nlogs and raw baseline output: {}\nfigures: bench_histograms.png, bench_percentiles.png, "
        "bench_timeseries.png (data: their .csv)\n",
        dir);
}

void register_bench(CLI::App& app) {
  const auto bench = app.get_subcommands([](CLI::App* s) { return s->get_name() == "bench"; });
  CLI::App* group = bench.empty() ? app.add_subcommand("bench", "Benchmarks") : bench.front();
  group->require_subcommand(1);
  auto a = std::make_shared<BenchArgs>();
  auto* r =
      group->add_subcommand("runtime", "Per-step latency of the DDS loop with ddsperf, cyclictest and flop baselines");
  auto* rates = r->add_option("--rates", a->rates, "loop rates, Hz (default 100,200,500,1000)")
                    ->delimiter(',')
                    ->check(positive_number());
  deprecated_alias(r, "--rate", rates, a->rates)->delimiter(',')->check(positive_number());
  r->add_option("--duration", a->duration_s, "seconds of the loop and of each baseline, per round")
      ->capture_default_str()
      ->check(positive_number());
  r->add_option("--rounds", a->rounds, "rounds of loop, ddsperf, cyclictest per rate (ratios: their median)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  r->add_option("--domain", a->domain, "DDS domain id")->capture_default_str()->check(CLI::Range(0, kMaxDomainId));
  r->add_option("--priority", a->priority, "SCHED_FIFO priority of the controller and cyclictest (0: none)")
      ->capture_default_str()
      ->check(CLI::Range(0, 99));
  r->add_option("--cpu", a->cpu, "CPU of the controller and cyclictest (-1: the last)")
      ->capture_default_str()
      ->check(CLI::Range(-1, 4095));
  r->add_option("--placement", a->placement,
                "where the processes run, the loop's and ddsperf's alike: shared (all on --cpu), split (the "
                "plant side on another CPU), free (the scheduler decides)")
      ->capture_default_str()
      ->check(CLI::IsMember(enum_name_strings(kPlacementNames)));
  auto* out =
      r->add_option("--out", a->out_dir, "folder of the logs and raw baseline output (default: a new temporary one)");
  deprecated_alias(r, "--out-dir", out, a->out_dir);
  r->add_flag("--json", a->json, "print one JSON object");
  r->add_option("--secure", a->secure,
                "DDS Security directory (sdtk security init, with plant and controller): each round also flies the "
                "secure loop, reported beside the plain one");
  r->callback([a] { run_bench_runtime(*a); });
}

SDTK_REGISTER_COMMANDS(register_bench);

}  // namespace
}  // namespace sdtk::cli
