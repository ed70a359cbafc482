// sdtk bench soak: CI's short soak (the hour at 1 kHz is in docs/testing.md), the log check
// it rests on, and its refusals. No time is asserted: the soak reports drift, it does not judge it.
#include <catch2/catch.hpp>

#include <fstream>
#include <nlohmann/json.hpp>

#include "node_fixture.h"
#include "sdtk/model/error.h"
#include "sdtk/runtime/nodes.h"
#include "sdtk/runtime/soak.h"

using namespace sdtk;

namespace {

// A plant step log with rows `seqs` (latency 1000 ns + seq), and `tail` appended as is.
void write_plant_log(const std::string& path, const std::vector<long>& seqs, const std::string& tail = "") {
  std::ofstream out(path);
  const auto header = runtime::plant_log_header();
  for (std::size_t i = 0; i < header.size(); ++i) out << (i ? "," : "") << header[i];
  out << "\n";
  for (long s : seqs) {
    out << s * 0.01 << "," << s;
    for (std::size_t i = 2; i + 1 < header.size(); ++i) out << ",0";
    out << "," << 1000 + s << "\n";
  }
  out << tail;
}

}  // namespace

TEST_CASE("soak log check: gaps in the counter and a row cut by SIGKILL are counted") {
  test::NodeFixture f(9);
  const std::string path = f.path("plant.csv");
  std::vector<long> seqs;
  for (long s = 0; s < 400; ++s)
    if (s < 150 || s > 152) seqs.push_back(s);  // seq 150, 151, 152 missing
  write_plant_log(path, seqs, "4.00,400,0,0");  // the last line ends mid-row
  std::vector<runtime::SoakWindow> windows(2);
  runtime::LogCheck check;
  check.expected = 401;
  runtime::check_step_log(path, 100, 2, check, windows);
  CHECK(check.rows == 397);
  CHECK(check.gaps == 3);
  CHECK(check.incomplete == 1);
  CHECK(check.lost() == 4);
  // Rows go to windows by their counter: 200 per window of 2 s at 100 Hz, minus the 3 missing.
  CHECK(windows[0].latency_ns.count == 197);
  CHECK(windows[1].latency_ns.count == 200);
  CHECK(windows[0].latency_ns.min_ns == 1000);
  CHECK(windows[1].latency_ns.max_ns == 1399);
  CHECK(windows[1].latency_ns.histogram.empty());

  std::ofstream(f.path("other.csv")) << "a,b\n1,2\n";
  runtime::LogCheck other;
  CHECK_THROWS_AS(runtime::check_step_log(f.path("other.csv"), 100, 2, other, windows), InputError);
}

TEST_CASE("bench soak: a short flight keeps every log row and its descriptors and threads") {
  test::NodeFixture f(8);
  setenv("CYCLONEDDS_URI", test::loopback_cyclone_config().c_str(), 1);
  const auto r = test::run_cli(
      "bench soak --duration 6 --rate 200 --sample-every 0.5 --window 2 --priority 0 --json "
      "--domain " +
      std::to_string(f.domain()) + " --partition " + f.partition() + " --out " + f.path("soak"));
  unsetenv("CYCLONEDDS_URI");
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"rate_hz", "duration_s", "window_s", "load_average", "nodes", "logs", "windows", "drift",
                        "plant", "controller"})
    CHECK(j.contains(k));
  for (const char* node : {"plant", "controller"}) {
    INFO(node);
    const auto& n = j["nodes"][node];
    REQUIRE(n["samples"].size() >= 4);
    CHECK(n["rss_kib"]["after_warmup"].get<long>() > 0);
    // Nothing is opened or started per step: the counts after the warm-up do not grow (the
    // last sample may catch the node closing down, with fewer).
    CHECK(n["fds"]["growth_after_warmup"].get<long>() <= 0);
    CHECK(n["threads"]["growth_after_warmup"].get<long>() <= 0);
    const auto& log = j["logs"][node];
    CHECK(log["expected"].get<long>() > 0);
    CHECK(log["lost"].get<long>() == 0);
    CHECK(log["gaps"].get<long>() == 0);
    CHECK(log["incomplete"].get<long>() == 0);
    CHECK(log["queue_dropped"].get<long>() == 0);
  }
  CHECK(j["logs"]["plant"]["rows"].get<long>() == 1201);  // samples 0 to 6 s at 200 Hz
  REQUIRE(j["windows"].size() == 3);
  for (const auto& w : j["windows"]) {
    // Of 400 samples per window most are answered and updated on (87 % in the loaded hour).
    CHECK(w["latency_ns"]["count"].get<long>() > 200);
    CHECK(w["compute_ns"]["count"].get<long>() > 200);
    // Only the timer's wake-ups have a wake-up error (phase-lock: most steps start on arrival).
    CHECK(w["wake_error_ns"]["count"].get<long>() < w["compute_ns"]["count"].get<long>() + 100);
  }
  for (const char* k :
       {"latency_p50_ns", "latency_p99_ns", "wake_error_p99_ns", "compute_p50_ns", "latency_p50_ns_per_h"})
    CHECK(j["drift"].contains(k));
  CHECK(j["drift"]["latency_p50_ns"].get<double>() == Approx(j["windows"][2]["latency_ns"]["p50_ns"].get<double>() -
                                                             j["windows"][1]["latency_ns"]["p50_ns"].get<double>()));
}

TEST_CASE("bench soak refuses windows and intervals that do not fit the flight") {
  test::NodeFixture f(7);
  const auto window = test::run_cli("bench soak --duration 6 --window 4 --sample-every 1 --out " + f.path("w"), true);
  CHECK(window.exit_code == 2);
  CHECK_THAT(window.out, Catch::Contains("--window 4"));
  const auto every = test::run_cli("bench soak --duration 6 --window 2 --sample-every 7 --out " + f.path("s"), true);
  CHECK(every.exit_code == 2);
  CHECK_THAT(every.out, Catch::Contains("--sample-every 7"));
  CHECK(test::run_cli("bench soak --rate nan").exit_code == 1);
  CHECK(test::run_cli("bench soak --duration -1").exit_code == 1);
  // Refused before anything is written.
  CHECK_FALSE(std::filesystem::exists(f.path("w")));
  CHECK_FALSE(std::filesystem::exists(f.path("s")));
}
