// sdtk bench runtime end to end, briefly: its JSON keys (a documented interface) and that the
// loop and both baselines really ran. No time is asserted: that is the benchmark's business.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <sched.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "node_fixture.h"
#include "sdtk/runtime/bench.h"
#include "sdtk/runtime/process.h"

using namespace sdtk;

TEST_CASE("bench runtime: one short round per rate, every documented key, baselines that ran") {
  test::NodeFixture f(10);
  setenv("CYCLONEDDS_URI", test::loopback_cyclone_config().c_str(), 1);
  const std::string domain = std::to_string(200 + getpid() % 30);
  const auto r = test::run_cli("bench runtime --rates 200 --duration 1 --rounds 1 --priority 0 --json --domain " +
                               domain + " --out " + f.path("bench"));
  unsetenv("CYCLONEDDS_URI");
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"machine", "runs", "out_dir"}) CHECK(j.contains(k));
  REQUIRE(j["runs"].size() == 1);
  const auto& run = j["runs"][0];
  for (const char* k :
       {"rate_hz", "duration_s", "payload_bytes", "compute_ns", "latency_ns", "wake_error_ns", "plant_wake_error_ns",
        "ddsperf", "cyclictest", "flops", "ratios", "rounds", "controller", "plant", "cascade", "placement"})
    CHECK(run.contains(k));
  CHECK(run["rate_hz"] == 200.0);
  // The default placement: every process on the last CPU, the controller pinned there too.
  const int last = static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN)) - 1;
  CHECK(run["placement"]["name"] == "shared");
  CHECK(run["placement"]["vehicle_cpu"] == last);
  CHECK(run["placement"]["ground_cpu"] == last);
  CHECK(run["controller"]["realtime"]["cpu"] == last);
  REQUIRE(run["rounds"].size() == 1);
  // About 200 samples in the second; every one answered but a few around start and end.
  CHECK(run["latency_ns"]["count"].get<long>() > 150);
  CHECK(run["compute_ns"]["p50_ns"].get<double>() > 0);
  INFO(run["ddsperf"]["error"].get<std::string>() << run["cyclictest"]["error"].get<std::string>());
  CHECK(run["ddsperf"]["ran"] == true);
  CHECK(run["ddsperf"]["count"].get<long>() > 0);
  CHECK(run["ratios"]["latency_p50_over_rtt"].get<double>() > 0);
  // cyclictest changes its scheduling policy even for SCHED_OTHER and refuses without the
  // privilege; then the baseline is missing with its reason, and no ratio is made up.
  if (run["cyclictest"]["ran"].get<bool>()) {
    CHECK(run["ratios"]["wake_p99_over_cyclictest"].get<double>() > 0);
  } else {
    WARN("cyclictest did not run: " << run["cyclictest"]["error"].get<std::string>());
    CHECK_FALSE(run["cyclictest"]["error"].get<std::string>().empty());
    CHECK(run["ratios"]["wake_p99_over_cyclictest"].get<double>() == 0.0);
  }
  CHECK(run["flops"]["h2_update"].get<long>() > 0);
  // The cascade beside it: the attitude node answered the IMU samples at the inner rate, the
  // position node ran at the outer rate, and the extra cost is the difference of the two loops.
  const auto& c = run["cascade"];
  for (const char* k : {"latency_ns", "compute_ns", "wake_error_ns", "cyclictest", "extra_latency_p50_ns",
                        "extra_compute_p50_ns", "attitude", "position", "plant"})
    CHECK(c.contains(k));
  CHECK(c["latency_ns"]["count"].get<long>() > 150);
  CHECK(c["position"]["steps"].get<long>() > 50);
  CHECK(run["ratios"]["cascade_latency_p50_over_rtt"].get<double>() > 0);
  CHECK(run["rounds"][0]["ratios"].contains("cascade_wake_p99_over_cyclictest"));
  // The cascade's baseline brackets it: ddsperf ran before and after, and the ratio is over their mean.
  const auto& round = run["rounds"][0];
  CHECK(round["rtt_after_cascade_p50_ns"].get<double>() > 0);
  CHECK(round["cascade_rtt_p50_ns"].get<double>() ==
        Approx((round["rtt_p50_ns"].get<double>() + round["rtt_after_cascade_p50_ns"].get<double>()) / 2));
  CHECK(round["ratios"]["cascade_latency_p50_over_rtt"].get<double>() ==
        Approx(round["cascade_latency_ns"]["p50_ns"].get<double>() / round["cascade_rtt_p50_ns"].get<double>()));
  CHECK(c["extra_latency_p50_ns"].get<double>() ==
        Approx(c["latency_ns"]["p50_ns"].get<double>() - run["latency_ns"]["p50_ns"].get<double>()));
}

TEST_CASE("bench runtime: the cascade's baseline is the mean of the round trips before and after it") {
  runtime::BenchRound r;
  r.cascade_plant = {{"latency_ns", {{"p50_ns", 9e4}}}};
  CHECK(r.cascade_rtt_p50_ns() == 0.0);  // no baseline: no ratio is made up
  CHECK(r.cascade_latency_p50_over_rtt() == 0.0);
  r.ddsperf.ran = true;
  r.ddsperf.half_rtt_p50_ns = 2e4;
  CHECK(r.cascade_rtt_p50_ns() == 4e4);  // only the one before ran
  r.ddsperf_after_cascade.ran = true;
  r.ddsperf_after_cascade.half_rtt_p50_ns = 5e4;
  CHECK(r.cascade_rtt_p50_ns() == 7e4);
  CHECK(r.cascade_latency_p50_over_rtt() == Approx(9.0 / 7.0));
  r.ddsperf.ran = false;  // only the one after
  CHECK(r.cascade_rtt_p50_ns() == 1e5);
}

TEST_CASE("bench runtime: a child starts on the CPU it is given and the parent keeps its own") {
  const int last = static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN)) - 1;
  cpu_set_t before;
  REQUIRE(sched_getaffinity(0, sizeof(before), &before) == 0);
  test::NodeFixture f(2);
  const std::string out = f.path("status.txt");
  {
    runtime::ChildProcess child({"cat", "/proc/self/status"}, out, "", {}, last);
    REQUIRE(child.wait(std::chrono::seconds(10)) == 0);
  }
  CHECK_THAT(runtime::read_text_file(out), Catch::Contains("Cpus_allowed_list:\t" + std::to_string(last) + "\n"));
  cpu_set_t after;
  REQUIRE(sched_getaffinity(0, sizeof(after), &after) == 0);
  CHECK(CPU_EQUAL(&before, &after));
}

TEST_CASE("bench runtime: the placements put the plant side where they say") {
  runtime::BenchOptions o;
  o.cpu = 0;
  CHECK(o.vehicle_placement_cpu() == 0);
  CHECK(o.ground_placement_cpu() == 0);  // shared, the default
  o.placement = runtime::Placement::kFree;
  CHECK(o.vehicle_placement_cpu() == -1);
  CHECK(o.ground_placement_cpu() == -1);
  o.placement = runtime::Placement::kSplit;
  if (sysconf(_SC_NPROCESSORS_ONLN) < 2) {
    CHECK_THROWS_AS(o.validate(), InputError);
    return;
  }
  CHECK_NOTHROW(o.validate());
  CHECK(o.vehicle_placement_cpu() == 0);
  CHECK(o.ground_placement_cpu() == 1);
  o.cpu = 1;
  CHECK(o.ground_placement_cpu() == 0);
  o.cpu = static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN));
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("not an online CPU"));
}
