#include "sdtk/runtime/bench.h"

#include <fmt/format.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <functional>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>
#include <tuple>
#include <utility>

#include "sdtk/model/error.h"
#include "sdtk/model/io.h"
#include "sdtk/runtime/controller_step.h"
#include "sdtk/runtime/messages.h"
#include "sdtk/runtime/process.h"
#include "sdtk/runtime/realtime.h"

namespace sdtk::runtime {

namespace {

using namespace std::chrono_literals;

// Names the files of one rate's round: "500hz_r0".
std::string round_tag(const BenchOptions& o, int round) { return fmt::format("{}hz_r{}", o.rate_hz, round); }

// "... size 168 mean 108.582us min 37.515us 50% 61.412us 90% 119.141us 99% 1414.211us max 1414.211us cnt 99"
DdsperfBaseline parse_ddsperf(const std::string& text) {
  DdsperfBaseline b;
  static const std::regex line(R"(50% ([0-9.]+)us 90% ([0-9.]+)us 99% ([0-9.]+)us max ([0-9.]+)us cnt ([0-9]+))");
  double w50 = 0, w90 = 0;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), line); it != std::sregex_iterator(); ++it) {
    const auto& m = *it;
    const long cnt = std::stol(m[5]);
    w50 += std::stod(m[1]) * 1e3 * cnt;
    w90 += std::stod(m[2]) * 1e3 * cnt;
    b.half_rtt_p99_ns = std::max(b.half_rtt_p99_ns, std::stod(m[3]) * 1e3);
    b.half_rtt_max_ns = std::max(b.half_rtt_max_ns, std::stod(m[4]) * 1e3);
    b.count += cnt;
  }
  if (b.count > 0) {
    b.ran = true;
    b.half_rtt_p50_ns = w50 / static_cast<double>(b.count);
    b.half_rtt_p90_ns = w90 / static_cast<double>(b.count);
  } else {
    b.error = "ddsperf printed no latency lines";
  }
  return b;
}

DdsperfBaseline run_ddsperf(const BenchOptions& o, std::size_t payload, const std::string& tag) {
  const std::string domain = std::to_string(o.domain), secs = fmt::format("{}", std::ceil(o.duration_s) + 2);
  try {
    ChildProcess pong({"ddsperf", "-i", domain, "-D", fmt::format("{}", std::ceil(o.duration_s) + 4), "pong"},
                      file_in(o.work_dir, "ddsperf_pong_" + tag + ".txt"),
                      file_in(o.work_dir, "ddsperf_pong_" + tag + ".err"), {}, o.vehicle_placement_cpu());
    ChildProcess ping(
        {"ddsperf", "-i", domain, "-D", secs, "ping", fmt::format("{}Hz", o.rate_hz), "size", std::to_string(payload)},
        file_in(o.work_dir, "ddsperf_ping_" + tag + ".txt"), file_in(o.work_dir, "ddsperf_ping_" + tag + ".err"), {},
        o.ground_placement_cpu());
    ping.wait(std::chrono::milliseconds(static_cast<long>((o.duration_s + 30) * 1000)));
    pong.signal(SIGTERM);
    pong.wait(5s);
  } catch (const Error& e) {
    DdsperfBaseline b;
    b.error = e.what();
    return b;
  }
  return parse_ddsperf(read_text_file(file_in(o.work_dir, "ddsperf_ping_" + tag + ".txt")));
}

// Runs cyclictest while `alongside` runs (the loop): on a shared machine the stalls that decide a
// p99 come in bursts, and only a baseline taken at the same time sees the same ones. Both have
// the same interval, priority and CPU, at an arbitrary phase to each other, so they rarely
// wake together.
CyclictestBaseline run_cyclictest(const BenchOptions& o, const std::string& tag,
                                  const std::function<void()>& alongside) {
  CyclictestBaseline b;
  const long interval_us = std::lround(1e6 / o.rate_hz);
  const long loops = std::max(1L, std::lround(o.duration_s * o.rate_hz));
  const int cpu = o.vehicle_cpu();
  std::vector<std::string> cmd{"cyclictest",          "-q", "-m",     "-i", std::to_string(interval_us), "-l",
                               std::to_string(loops), "-h", "100000", "-a", std::to_string(cpu)};
  if (o.fifo_priority > 0) cmd.insert(cmd.end(), {"-p", std::to_string(o.fifo_priority), "--policy=fifo"});
  else cmd.insert(cmd.end(), {"--policy=other"});
  const std::string out = file_in(o.work_dir, "cyclictest_" + tag + ".txt");
  const std::string err = file_in(o.work_dir, "cyclictest_" + tag + ".err");
  std::unique_ptr<ChildProcess> c;
  try {
    c = std::make_unique<ChildProcess>(cmd, out, err, std::vector<std::string>{}, o.vehicle_placement_cpu());
  } catch (const Error& e) {  // not installed: the loop still runs, without this baseline
    b.error = e.what();
    alongside();
    return b;
  }
  alongside();
  if (const int rc = c->wait(std::chrono::milliseconds(static_cast<long>((o.duration_s + 30) * 1000))); rc != 0) {
    b.error = fmt::format("cyclictest exited with {}: {}", rc, read_text_file(err));
    return b;
  }
  // Histogram lines "latency_us count"; expand them into a sample at 1 us resolution.
  std::vector<double> samples;
  std::istringstream in(read_text_file(out));
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    long us, count;
    if (ls >> us >> count)
      for (long i = 0; i < count; ++i) samples.push_back(static_cast<double>(us) * 1e3);
  }
  b.ran = !samples.empty();
  if (!b.ran) b.error = "cyclictest printed no histogram";
  b.latency_ns = summarize(std::move(samples));
  return b;
}

// Median over batches of the per-update time of the controller `k` (the lab's 6-state H2 X
// controller), from a small first measurement.
double time_h2_update(const StateSpace& k) {
  ControllerStep step(k, Eigen::VectorXd::Zero(k.outputs()));
  std::vector<double> y(static_cast<std::size_t>(k.inputs()), 0.0), u(static_cast<std::size_t>(k.outputs()), 0.0);
  if (!y.empty()) y[0] = 0.01;
  if (y.size() > 2) y[2] = 0.002;
  std::vector<double> per_update;
  constexpr int kBatch = 20000;
  for (int b = 0; b < 15; ++b) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < kBatch; ++i) {
      step.update(0.0, y.data(), u.data());
      if (!y.empty() && !u.empty()) y[0] = u[0] * 1e-9;  // a dependency, so that the calls are not hoisted
    }
    per_update.push_back(std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count() /
                         kBatch);
  }
  std::nth_element(per_update.begin(), per_update.begin() + per_update.size() / 2, per_update.end());
  return per_update[per_update.size() / 2];
}

// The vehicle-side node's --priority and --cpu: pinned inside its placement (free: as asked).
NodeScheduling vehicle_scheduling(const BenchOptions& o) {
  return {o.fifo_priority, o.placement == Placement::kFree ? o.cpu : o.vehicle_cpu()};
}

// The loop: both nodes in real time, the controller with the requested scheduling (with
// --secure DIR when `secure` is given); returns their summaries, files named after `tag`.
std::pair<nlohmann::json, nlohmann::json> run_loop(const BenchOptions& o, const std::string& controller,
                                                   const std::string& tag, const std::string& secure) {
  const std::string rate = fmt::format("{}", o.rate_hz);
  std::vector<std::string> ctrl_cmd =
      node_command(o.sdtk, "controller", {"--controller", controller, "--rate", rate}, o.domain,
                   file_in(o.work_dir, "controller_" + tag + ".csv"), vehicle_scheduling(o));
  std::vector<std::string> plant_cmd =
      node_command(o.sdtk, "plant", {"--rate", rate, "--duration", fmt::format("{}", o.duration_s)}, o.domain,
                   file_in(o.work_dir, "plant_" + tag + ".csv"));
  if (!secure.empty())
    for (auto* c : {&ctrl_cmd, &plant_cmd}) c->insert(c->end(), {"--secure", secure});
  ChildProcess ctrl(ctrl_cmd, file_in(o.work_dir, "controller_" + tag + ".json"),
                    file_in(o.work_dir, "controller_" + tag + ".err"), {}, o.vehicle_placement_cpu());
  ChildProcess plant(plant_cmd, file_in(o.work_dir, "plant_" + tag + ".json"),
                     file_in(o.work_dir, "plant_" + tag + ".err"), {}, o.ground_placement_cpu());
  const int prc = plant.wait(std::chrono::milliseconds(static_cast<long>((o.duration_s * 3 + 30) * 1000)));
  ctrl.signal(SIGINT);
  const int crc = ctrl.wait(15s);
  if (prc != 0 || crc != 0)
    throw Error(fmt::format("bench: plant exited with {}, controller with {}: {}{}", prc, crc,
                            read_text_file(file_in(o.work_dir, "plant_" + tag + ".err")),
                            read_text_file(file_in(o.work_dir, "controller_" + tag + ".err"))));
  return {nlohmann::json::parse(read_text_file(file_in(o.work_dir, "controller_" + tag + ".json"))),
          nlohmann::json::parse(read_text_file(file_in(o.work_dir, "plant_" + tag + ".json")))};
}

// The cascade of the flight file: the plant (IMU at the inner rate, motion capture at the
// outer), the attitude node with the requested scheduling (the loop on the vehicle, the one
// cyclictest runs beside) and the position node; returns {attitude, position, plant}.
std::tuple<nlohmann::json, nlohmann::json, nlohmann::json> run_cascade_loop(const BenchOptions& o,
                                                                            const std::string& tag) {
  const auto named = [&](const std::string& node, const char* ext) {
    return file_in(o.work_dir, node + "_" + tag + ext);
  };
  // The position node runs on the ground station: default scheduling, not pinned itself.
  const std::vector<std::string> attitude_cmd = node_command(o.sdtk, "attitude", {"--flight", o.flight_file}, o.domain,
                                                             named("attitude", ".csv"), vehicle_scheduling(o));
  const std::vector<std::string> position_cmd = node_command(o.sdtk, "position", {"--flight", o.flight_file}, o.domain,
                                                             named("position", ".csv"), NodeScheduling{0, -2});
  const std::vector<std::string> plant_cmd =
      node_command(o.sdtk, "plant",
                   {"--structure", "cascade", "--rate", fmt::format("{}", o.rate_hz), "--outer-rate",
                    fmt::format("{}", o.outer_rate_hz), "--duration", fmt::format("{}", o.duration_s)},
                   o.domain, named("plant", ".csv"));
  ChildProcess attitude(attitude_cmd, named("attitude", ".json"), named("attitude", ".err"), {},
                        o.vehicle_placement_cpu());
  ChildProcess position(position_cmd, named("position", ".json"), named("position", ".err"), {},
                        o.ground_placement_cpu());
  ChildProcess plant(plant_cmd, named("plant", ".json"), named("plant", ".err"), {}, o.ground_placement_cpu());
  const int prc = plant.wait(std::chrono::milliseconds(static_cast<long>((o.duration_s * 3 + 30) * 1000)));
  for (ChildProcess* c : {&attitude, &position}) c->signal(SIGINT);
  const int arc = attitude.wait(15s), qrc = position.wait(15s);
  if (prc != 0 || arc != 0 || qrc != 0)
    throw Error(fmt::format("bench: cascade plant exited with {}, attitude with {}, position with {}: {}{}{}", prc, arc,
                            qrc, read_text_file(named("plant", ".err")), read_text_file(named("attitude", ".err")),
                            read_text_file(named("position", ".err"))));
  return {nlohmann::json::parse(read_text_file(named("attitude", ".json"))),
          nlohmann::json::parse(read_text_file(named("position", ".json"))),
          nlohmann::json::parse(read_text_file(named("plant", ".json")))};
}

}  // namespace

nlohmann::json machine_description() {
  std::string cpu = "unknown";
  std::ifstream info("/proc/cpuinfo");
  for (std::string line; std::getline(info, line);) {
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  }
  utsname u{};
  uname(&u);
  return {{"cpu", cpu},
          {"online_cpus", sysconf(_SC_NPROCESSORS_ONLN)},
          {"kernel", std::string(u.sysname) + " " + u.release},
          {"kernel_version", u.version},
          {"machine", u.machine}};
}

void BenchOptions::validate() const {
  if (!(rate_hz > 0) || !(duration_s > 0)) throw InputError("bench: rate and duration must be positive");
  if (rounds < 1) throw InputError("bench: at least one round");
  const long online = sysconf(_SC_NPROCESSORS_ONLN);
  if (cpu < -1 || cpu >= online)
    throw InputError(fmt::format("bench: --cpu {} is not an online CPU (this machine has 0 to {})", cpu, online - 1));
  if (placement == Placement::kSplit && online < 2)
    throw InputError("bench: --placement split needs two online CPUs; this machine has one");
}

int BenchOptions::vehicle_cpu() const { return resolve_cpu(cpu); }

int BenchOptions::vehicle_placement_cpu() const { return placement == Placement::kFree ? -1 : vehicle_cpu(); }

int BenchOptions::ground_placement_cpu() const {
  switch (placement) {
    case Placement::kShared: return vehicle_cpu();
    case Placement::kSplit: return vehicle_cpu() == 0 ? 1 : 0;
    case Placement::kFree: break;
  }
  return -1;
}

RuntimeBenchmark run_runtime_benchmark(const BenchOptions& o, const BenchControllers& controllers) {
  o.validate();
  std::filesystem::create_directories(o.work_dir);
  RuntimeBenchmark b;
  b.rate_hz = o.rate_hz;
  b.duration_s = o.duration_s;
  b.payload_bytes = sizeof(Measurement);
  b.placement = o.placement;
  b.vehicle_cpu = o.vehicle_placement_cpu();
  b.ground_cpu = o.ground_placement_cpu();
  const std::string controller = file_in(o.work_dir, fmt::format("controller_{}hz.yaml", o.rate_hz));
  save_controller(controller, controllers.loop);
  b.update_flops = ControllerStep(controllers.loop.controller, controllers.loop_trim).flops();
  b.h2_update_flops = ControllerStep(controllers.timed, Eigen::VectorXd::Zero(controllers.timed.outputs())).flops();
  b.h2_update_ns = time_h2_update(controllers.timed);
  b.scalar_flops_per_s = measure_scalar_flop_rate();

  for (int round = 0; round < o.rounds; ++round) {
    BenchRound r;
    const std::string tag = round_tag(o, round);
    r.cyclictest = run_cyclictest(o, tag, [&] { std::tie(r.controller, r.plant) = run_loop(o, controller, tag, ""); });
    r.ddsperf = run_ddsperf(o, b.payload_bytes, tag);
    if (!o.flight_file.empty()) {
      r.cascade_cyclictest = run_cyclictest(o, "cascade_" + tag, [&] {
        std::tie(r.cascade_attitude, r.cascade_position, r.cascade_plant) = run_cascade_loop(o, "cascade_" + tag);
      });
      r.ddsperf_after_cascade = run_ddsperf(o, b.payload_bytes, "after_cascade_" + tag);
    }
    if (!o.secure_dir.empty())
      std::tie(r.secure_controller, r.secure_plant) = run_loop(o, controller, "secure_" + tag, o.secure_dir);
    b.rounds.push_back(std::move(r));
  }
  return b;
}

double BenchRound::latency_p50_over_rtt() const {
  const double rtt50 = ddsperf.rtt_p50_ns();
  return rtt50 > 0 ? plant["latency_ns"]["p50_ns"].get<double>() / rtt50 : 0.0;
}

double BenchRound::secure_latency_p50_over_plain() const {
  if (secure_plant.is_null()) return 0.0;
  const double plain = plant["latency_ns"]["p50_ns"].get<double>();
  return plain > 0 ? secure_plant["latency_ns"]["p50_ns"].get<double>() / plain : 0.0;
}

double BenchRound::cascade_rtt_p50_ns() const {
  double sum = 0;
  int n = 0;
  for (const DdsperfBaseline* d : {&ddsperf, &ddsperf_after_cascade})
    if (d->rtt_p50_ns() > 0) sum += d->rtt_p50_ns(), ++n;
  return n > 0 ? sum / n : 0.0;
}

double BenchRound::cascade_latency_p50_over_rtt() const {
  const double rtt50 = cascade_rtt_p50_ns();
  return !cascade_plant.is_null() && rtt50 > 0 ? cascade_plant["latency_ns"]["p50_ns"].get<double>() / rtt50 : 0.0;
}

double BenchRound::cascade_wake_p99_over_cyclictest() const {
  const double cyc99 = cascade_cyclictest.latency_ns.p99_ns;
  return !cascade_attitude.is_null() && cascade_cyclictest.ran && cyc99 > 0
             ? cascade_attitude["wake_error_ns"]["p99_ns"].get<double>() / cyc99
             : 0.0;
}

double BenchRound::wake_p99_over_cyclictest() const {
  const double cyc99 = cyclictest.latency_ns.p99_ns;
  return cyclictest.ran && cyc99 > 0 ? controller["wake_error_ns"]["p99_ns"].get<double>() / cyc99 : 0.0;
}

namespace {

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// The round whose ratio is the median: it stands for the rate in the detailed keys.
std::size_t median_round(const std::vector<double>& ratios) {
  const double median = median_of(ratios);
  std::size_t typical = 0;
  for (std::size_t i = 0; i < ratios.size(); ++i)
    if (ratios[i] == median) typical = i;
  return typical;
}

}  // namespace

namespace {

// The secure loop's keys (see bench.h) beside the plain loop's in `j`.
void add_secure_loop(nlohmann::json& j, const RuntimeBenchmark& b) {
  std::vector<double> ratios;
  for (std::size_t i = 0; i < b.rounds.size(); ++i) {
    const BenchRound& r = b.rounds[i];
    ratios.push_back(r.secure_latency_p50_over_plain());
    j["rounds"][i]["ratios"]["secure_latency_p50_over_plain"] = ratios.back();
    j["rounds"][i]["secure_latency_ns"] = r.secure_plant["latency_ns"];
  }
  const BenchRound& t = b.rounds[median_round(ratios)];
  j["ratios"]["secure_latency_p50_over_plain"] = median_of(ratios);
  j["secure"] = {{"latency_ns", t.secure_plant["latency_ns"]},
                 {"compute_ns", t.secure_controller["compute_ns"]},
                 {"wake_error_ns", t.secure_controller["wake_error_ns"]},
                 {"controller", t.secure_controller},
                 {"plant", t.secure_plant}};
}

// The cascade's keys (see bench.h) beside the single loop's in `j`.
void add_cascade_loop(nlohmann::json& j, const RuntimeBenchmark& b) {
  std::vector<double> latency_ratios, wake_ratios;
  for (std::size_t i = 0; i < b.rounds.size(); ++i) {
    const BenchRound& r = b.rounds[i];
    latency_ratios.push_back(r.cascade_latency_p50_over_rtt());
    wake_ratios.push_back(r.cascade_wake_p99_over_cyclictest());
    j["rounds"][i]["ratios"]["cascade_latency_p50_over_rtt"] = latency_ratios.back();
    j["rounds"][i]["ratios"]["cascade_wake_p99_over_cyclictest"] = wake_ratios.back();
    j["rounds"][i]["cascade_latency_ns"] = r.cascade_plant["latency_ns"];
    j["rounds"][i]["cascade_rtt_p50_ns"] = r.cascade_rtt_p50_ns();
    j["rounds"][i]["rtt_after_cascade_p50_ns"] = r.ddsperf_after_cascade.rtt_p50_ns();
    j["rounds"][i]["cascade_cyclictest_p99_ns"] = r.cascade_cyclictest.latency_ns.p99_ns;
  }
  const BenchRound& t = b.rounds[median_round(latency_ratios)];
  j["ratios"]["cascade_latency_p50_over_rtt"] = median_of(latency_ratios);
  j["ratios"]["cascade_wake_p99_over_cyclictest"] = median_of(wake_ratios);
  const auto p50 = [](const nlohmann::json& d) { return d["p50_ns"].get<double>(); };
  j["cascade"] = {{"latency_ns", t.cascade_plant["latency_ns"]},
                  {"compute_ns", t.cascade_attitude["compute_ns"]},
                  {"wake_error_ns", t.cascade_attitude["wake_error_ns"]},
                  {"cyclictest",
                   {{"ran", t.cascade_cyclictest.ran},
                    {"error", t.cascade_cyclictest.error},
                    {"latency_ns", to_json(t.cascade_cyclictest.latency_ns)}}},
                  {"extra_latency_p50_ns", p50(t.cascade_plant["latency_ns"]) - p50(t.plant["latency_ns"])},
                  {"extra_compute_p50_ns", p50(t.cascade_attitude["compute_ns"]) - p50(t.controller["compute_ns"])},
                  {"attitude", t.cascade_attitude},
                  {"position", t.cascade_position},
                  {"plant", t.cascade_plant}};
}

}  // namespace

nlohmann::json to_json(const RuntimeBenchmark& b) {
  std::vector<double> latency_ratios, wake_ratios;
  nlohmann::json rounds = nlohmann::json::array();
  for (const auto& r : b.rounds) {
    latency_ratios.push_back(r.latency_p50_over_rtt());
    wake_ratios.push_back(r.wake_p99_over_cyclictest());
    rounds.push_back({{"ratios",
                       {{"latency_p50_over_rtt", r.latency_p50_over_rtt()},
                        {"wake_p99_over_cyclictest", r.wake_p99_over_cyclictest()}}},
                      {"latency_ns", r.plant["latency_ns"]},
                      {"rtt_p50_ns", r.ddsperf.rtt_p50_ns()},
                      {"wake_error_ns", r.controller["wake_error_ns"]},
                      {"cyclictest_p99_ns", r.cyclictest.latency_ns.p99_ns}});
  }
  const double median_latency_ratio = median_of(latency_ratios);
  const BenchRound& t = b.rounds.at(median_round(latency_ratios));
  nlohmann::json j = {
      {"rate_hz", b.rate_hz},
      {"duration_s", b.duration_s},
      {"payload_bytes", b.payload_bytes},
      {"placement",
       {{"name", enum_name(kPlacementNames, b.placement)},
        {"vehicle_cpu", b.vehicle_cpu},
        {"ground_cpu", b.ground_cpu}}},
      {"compute_ns", t.controller["compute_ns"]},
      {"latency_ns", t.plant["latency_ns"]},
      {"wake_error_ns", t.controller["wake_error_ns"]},
      {"plant_wake_error_ns", t.plant["wake_error_ns"]},
      {"ddsperf",
       {{"ran", t.ddsperf.ran},
        {"error", t.ddsperf.error},
        {"count", t.ddsperf.count},
        {"half_rtt_p50_ns", t.ddsperf.half_rtt_p50_ns},
        {"half_rtt_p90_ns", t.ddsperf.half_rtt_p90_ns},
        {"half_rtt_p99_ns", t.ddsperf.half_rtt_p99_ns},
        {"half_rtt_max_ns", t.ddsperf.half_rtt_max_ns},
        {"rtt_p50_ns", t.ddsperf.rtt_p50_ns()}}},
      {"cyclictest",
       {{"ran", t.cyclictest.ran}, {"error", t.cyclictest.error}, {"latency_ns", to_json(t.cyclictest.latency_ns)}}},
      {"flops",
       {{"update", b.update_flops},
        {"h2_update", b.h2_update_flops},
        {"h2_update_ns", b.h2_update_ns},
        {"scalar_flops_per_s", b.scalar_flops_per_s},
        {"update_bound_ns", 1e9 * static_cast<double>(b.update_flops) / b.scalar_flops_per_s},
        {"h2_update_bound_ns", 1e9 * static_cast<double>(b.h2_update_flops) / b.scalar_flops_per_s}}},
      {"ratios",
       {{"latency_p50_over_rtt", median_latency_ratio}, {"wake_p99_over_cyclictest", median_of(wake_ratios)}}},
      {"rounds", rounds},
      {"controller", t.controller},
      {"plant", t.plant}};
  if (!b.rounds.front().secure_plant.is_null()) add_secure_loop(j, b);
  if (!b.rounds.front().cascade_plant.is_null()) add_cascade_loop(j, b);
  return j;
}

}  // namespace sdtk::runtime
