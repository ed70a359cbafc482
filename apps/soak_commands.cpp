// sdtk bench soak: the DDS loop flown for a long time, its resources and log watched
// (runtime/soak.h, docs/testing.md "Soak").
#include <fmt/format.h>

#include <filesystem>
#include <memory>

#include "cli_checks.h"
#include "command_registry.h"
#include "sdtk/model/io.h"
#include "sdtk/lab/demo.h"
#include "sdtk/runtime/process.h"
#include "sdtk/runtime/soak.h"

namespace sdtk::cli {
namespace {

using namespace sdtk::runtime;

struct SoakArgs {
  SoakOptions options;
  std::string out_dir;
  bool json = false;
};

std::string mib(long kib) { return fmt::format("{:.1f} MiB", static_cast<double>(kib) / 1024.0); }

void print_node(const char* name, const nlohmann::json& n) {
  const auto& rss = n["rss_kib"];
  if (rss.empty()) return;
  fmt::print(
      "  {:<10} RSS {} -> {} after the warm-up -> {} at the end (growth {}, max {}); descriptors {} -> {} -> "
      "{}; threads {} -> {}\n",
      name, mib(rss["first"]), mib(rss["after_warmup"]), mib(rss["last"]), mib(rss["growth_after_warmup"]),
      mib(rss["max"]), n["fds"]["first"].get<long>(), n["fds"]["after_warmup"].get<long>(),
      n["fds"]["last"].get<long>(), n["threads"]["after_warmup"].get<long>(), n["threads"]["last"].get<long>());
}

void print_log(const char* name, const nlohmann::json& l) {
  fmt::print("  {:<10} {} rows of {} made: lost {}, counter gaps {}, incomplete {}, queue dropped {} ({})\n", name,
             l["rows"].get<long>(), l["expected"].get<long>(), l["lost"].get<long>(), l["gaps"].get<long>(),
             l["incomplete"].get<long>(), l["queue_dropped"].get<long>(), l["path"].get<std::string>());
}

void print_report(const nlohmann::json& j, const std::string& dir) {
  fmt::print("\nresources (sampled from /proc):\n");
  print_node("plant", j["nodes"]["plant"]);
  print_node("controller", j["nodes"]["controller"]);
  fmt::print("step logs:\n");
  print_log("plant", j["logs"]["plant"]);
  print_log("controller", j["logs"]["controller"]);
  fmt::print(
      "windows of {} s (sensor-to-command latency of the plant log; wake-up error and update of the "
      "controller log):\n",
      j["window_s"].get<double>());
  for (const auto& w : j["windows"])
    fmt::print("  {:>6.0f}-{:<6.0f} s  latency p50 {:>9} p99 {:>9} max {:>9}  wake p99 {:>9}  update p50 {:>9}\n",
               w["from_s"].get<double>(), w["to_s"].get<double>(), format_duration_ns(w["latency_ns"]["p50_ns"]),
               format_duration_ns(w["latency_ns"]["p99_ns"]), format_duration_ns(w["latency_ns"]["max_ns"]),
               format_duration_ns(w["wake_error_ns"]["p99_ns"]), format_duration_ns(w["compute_ns"]["p50_ns"]));
  const auto& d = j["drift"];
  fmt::print(
      "drift (last window minus the first after the warm-up): latency p50 {:+.1f} us, p99 {:+.1f} us; wake p99 "
      "{:+.1f} us; update p50 {:+.2f} us; latency p50 slope {:+.2f} us/h\n",
      d["latency_p50_ns"].get<double>() / 1e3, d["latency_p99_ns"].get<double>() / 1e3,
      d["wake_error_p99_ns"].get<double>() / 1e3, d["compute_p50_ns"].get<double>() / 1e3,
      d["latency_p50_ns_per_h"].get<double>() / 1e3);
  fmt::print("logs, summaries and series (soak_resources.csv, soak_windows.csv): {}\n", dir);
}

void run_bench_soak(SoakArgs& a) {
  SoakOptions& o = a.options;
  o.sdtk = self_executable();
  o.work_dir = "-";  // validated below with the real folder; checked before anything is written
  o.controller = "-";
  o.validate();
  OutputFolder folder(a.out_dir, "sdtk-soak-");
  o.work_dir = folder.path();
  // The demo's H2 controller at the loop's rate, as bench runtime flies it.
  o.controller = (std::filesystem::path(o.work_dir) / fmt::format("controller_{}hz.yaml", o.rate_hz)).string();
  save_controller(o.controller, lab::demo_controller(qball::Parameters{}, lab::DemoDesign::kH2, 1.0 / o.rate_hz));
  if (!a.json) {
    fmt::print("soak: {} s at {} Hz, /proc samples every {} s, windows of {} s, in {}\n", o.duration_s, o.rate_hz,
               o.sample_every_s, o.window_s, o.work_dir);
    const double every = std::max(o.window_s, o.sample_every_s);
    o.on_sample = [every, next = 0.0](double t, const ResourceSample& p, const ResourceSample& c, double load) mutable {
      if (t < next) return;
      next += every;
      fmt::print("  t {:>6.0f} s  plant RSS {} fds {}  controller RSS {} fds {}  load {:.2f}\n", t, mib(p.rss_kib),
                 p.fds, mib(c.rss_kib), c.fds, load);
      std::fflush(stdout);
    };
  }
  const SoakResult result = run_soak(o);
  folder.keep();
  const nlohmann::json j = to_json(result);
  if (a.json) print_json(j);
  else print_report(j, o.work_dir);
}

void register_soak(CLI::App& app) {
  const auto bench = app.get_subcommands([](CLI::App* s) { return s->get_name() == "bench"; });
  CLI::App* group = bench.empty() ? app.add_subcommand("bench", "Benchmarks") : bench.front();
  group->require_subcommand(1);
  auto a = std::make_shared<SoakArgs>();
  SoakOptions& o = a->options;
  auto* s = group->add_subcommand("soak",
                                  "The DDS loop flown for a long time: memory, descriptors, lost log rows, "
                                  "latency drift");
  s->add_option("--duration", o.duration_s, "seconds of flight")->capture_default_str()->check(positive_number());
  s->add_option("--rate", o.rate_hz, "loop rate, Hz")->capture_default_str()->check(positive_number());
  s->add_option("--sample-every", o.sample_every_s, "seconds between the /proc samples of both nodes")
      ->capture_default_str()
      ->check(positive_number());
  s->add_option("--window", o.window_s, "seconds per latency window (the first is the warm-up)")
      ->capture_default_str()
      ->check(positive_number());
  s->add_option("--domain", o.domain, "DDS domain id")->capture_default_str()->check(CLI::Range(0, kMaxDomainId));
  s->add_option("--partition", o.partition, "DDS partition (default: the nodes' default)");
  s->add_option("--priority", o.fifo_priority, "SCHED_FIFO priority of the controller (0: none)")
      ->capture_default_str()
      ->check(CLI::Range(0, 99));
  s->add_option("--cpu", o.cpu, "CPU of the controller (-1: the last, -2: none)")
      ->capture_default_str()
      ->check(CLI::Range(-2, 1023));
  s->add_option("--out", a->out_dir, "folder of the logs, summaries and series (default: a new temporary one)");
  s->add_flag("--json", a->json, "print one JSON object");
  s->callback([a] { run_bench_soak(*a); });
}

SDTK_REGISTER_COMMANDS(register_soak);

}  // namespace
}  // namespace sdtk::cli
