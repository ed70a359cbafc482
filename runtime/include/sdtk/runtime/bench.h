#pragma once
// sdtk bench runtime: the real-time loop of a full-vehicle controller against the plant (both
// as processes over DDS, like the lab; sdtk::lab designs the demo's, lab/demo.h), with its baselines measured in the same run on the
// same machine: ddsperf ping/pong (same payload size and rate), cyclictest (same interval,
// SCHED_FIFO priority and CPU) and the update's flop count against the scalar flop rate.
#include <nlohmann/json.hpp>
#include <string>

#include "sdtk/model/enum_names.h"
#include "sdtk/model/io.h"
#include "sdtk/runtime/stats.h"

namespace sdtk::runtime {

/// Where the benchmark's processes run. The loop and its ddsperf baseline are placed alike, so
/// that a ratio compares one placement with itself: on a VM a hop between vCPUs costs tens of
/// microseconds (docs/runtime.md, session 11), and left to the scheduler the loop and ddsperf
/// each draw their own placement.
enum class Placement {
  kShared,  ///< every process on the one CPU `cpu` (a vehicle computer's single core)
  kSplit,   ///< vehicle side (controller or attitude node, ddsperf pong, cyclictest) on `cpu`,
            ///< the plant, the position node and ddsperf ping on another CPU (two hosts)
  kFree,    ///< the scheduler places every process; only the nodes' own --cpu pinning
};
inline constexpr EnumNames<Placement, 3> kPlacementNames{
    {{Placement::kShared, "shared"}, {Placement::kSplit, "split"}, {Placement::kFree, "free"}}};

/// ddsperf's latency lines (one per second). ddsperf prints half the round trip; these are
/// the printed values: the round trip is twice them.
struct DdsperfBaseline {
  bool ran = false;
  std::string error;           ///< why it did not run
  long count = 0;              ///< round trips
  double half_rtt_p50_ns = 0;  ///< count-weighted mean of the per-second medians
  double half_rtt_p90_ns = 0;  ///< ... of the per-second 90 % points
  double half_rtt_p99_ns = 0;  ///< the largest per-second 99 % point
  double half_rtt_max_ns = 0;
  /// The round trip's p50 (ddsperf prints half round trips); 0 when it did not run.
  double rtt_p50_ns() const { return ran ? 2 * half_rtt_p50_ns : 0.0; }
};

/// cyclictest's histogram (1 us bins) as a distribution of wake-up latency.
struct CyclictestBaseline {
  bool ran = false;
  std::string error;
  Distribution latency_ns;
};

/// One round: the loop with cyclictest running alongside it, then ddsperf.
struct BenchRound {
  nlohmann::json controller;  ///< the controller node's summary (ControllerSummary::to_json)
  nlohmann::json plant;       ///< the plant node's summary (PlantSummary::to_json)
  DdsperfBaseline ddsperf;
  CyclictestBaseline cyclictest;
  /// With BenchOptions::secure_dir: the same loop with DDS Security, right after (empty otherwise).
  nlohmann::json secure_controller;
  nlohmann::json secure_plant;
  /// With BenchOptions::flight_file: the cascade right after, cyclictest beside its attitude node,
  /// and ddsperf again after it, so that the cascade's baseline brackets it (ddsperf before and
  /// after): on a shared VM the round trip drifts by up to 2x between runs seconds apart.
  nlohmann::json cascade_attitude, cascade_position, cascade_plant;
  CyclictestBaseline cascade_cyclictest;
  DdsperfBaseline ddsperf_after_cascade;
  /// The cascade's baseline: the mean of the round trip p50s before and after it (the one that
  /// ran, if only one did; 0 if neither).
  double cascade_rtt_p50_ns() const;
  double latency_p50_over_rtt() const;  ///< 0 when ddsperf did not run
  /// The cascade's inner loop: IMU sample written to its motor command received (the plant's
  /// latency_ns), p50 over cascade_rtt_p50_ns(); 0 without the cascade or ddsperf.
  double cascade_latency_p50_over_rtt() const;
  /// The attitude node's wake-up p99 over the cyclictest run beside it (0 without either).
  double cascade_wake_p99_over_cyclictest() const;
  double wake_p99_over_cyclictest() const;  ///< 0 when cyclictest did not run
  /// Sensor-to-command p50 of the secure loop over the plain loop's (0 without the secure loop).
  double secure_latency_p50_over_plain() const;
};

struct RuntimeBenchmark {
  double rate_hz = 0;
  double duration_s = 0;
  std::size_t payload_bytes = 0;  ///< sizeof(Measurement)
  Placement placement = Placement::kShared;
  int vehicle_cpu = -1;  ///< where the vehicle side started (-1: placed by the scheduler)
  int ground_cpu = -1;   ///< where the ground side started (-1: placed by the scheduler)
  /// Rounds alternate the loop with its baselines, so that a machine whose load drifts (a
  /// shared one) loads both alike; ratios are reported per round and as their median.
  std::vector<BenchRound> rounds;
  long update_flops = 0;     ///< of the loop controller's update (BenchControllers::loop)
  long h2_update_flops = 0;  ///< of BenchControllers::timed (the lab's: the 6-state H2 X controller)
  double h2_update_ns = 0;   ///< its measured update time (median of repeated batches)
  double scalar_flops_per_s = 0;
};

struct BenchOptions {
  double rate_hz = 500;
  double duration_s = 5;  ///< of the loop and of each baseline, per round
  int rounds = 3;
  int domain = 0;
  int fifo_priority = 80;  ///< the controller's and cyclictest's
  int cpu = -1;            ///< the controller's and cyclictest's (-1: last CPU)
  Placement placement = Placement::kShared;
  std::string work_dir;  ///< logs and summaries
  std::string sdtk;      ///< the sdtk executable that runs the nodes
  /// A DDS Security directory (sdtk security init) with plant and controller identities: each
  /// round then also flies the loop with --secure, after the plain loop and ddsperf.
  std::string secure_dir;
  /// A cascade flight file (sdtk run demo --save-flight) whose inner rate is rate_hz: each round
  /// then also flies the cascade (plant, attitude node with the scheduling above, position node
  /// at outer_rate_hz) with cyclictest beside the attitude node. Empty: the single loop only.
  std::string flight_file;
  double outer_rate_hz = 100;
  /// Throws InputError unless rate_hz and duration_s are positive and rounds >= 1, cpu is an
  /// online CPU, and a split placement has a second one.
  void validate() const;
  /// The CPU of the vehicle side: cpu, or the last online one for -1.
  int vehicle_cpu() const;
  /// The CPU the vehicle side's processes start on; -1 (none) for the free placement.
  int vehicle_placement_cpu() const;
  /// The CPU the ground side's processes (plant, position node, ddsperf ping) start on: the
  /// vehicle's when shared, another online CPU when split, -1 (none) when free.
  int ground_placement_cpu() const;
};

/// The controllers of the benchmark, designed by the caller (sdtk::lab::bench_controllers).
struct BenchControllers {
  /// Flown by the loop: discrete at 1 / rate_hz, the 15 QBall-X4 states in, its 4 commands out.
  ControllerFile loop;
  Eigen::VectorXd loop_trim;  ///< the loop controller's trim command (4)
  StateSpace timed;           ///< discrete; its update alone is counted and timed (h2_update keys)
};

/// Runs the loop of `controllers.loop` and its baselines once. Throws InputError when
/// options.validate() does, Error when a node fails; a missing ddsperf or cyclictest only
/// leaves that baseline empty with its error.
RuntimeBenchmark run_runtime_benchmark(const BenchOptions& options, const BenchControllers& controllers);

/// Keys: rate_hz, duration_s, payload_bytes, flops {update, h2_update, h2_update_ns,
/// scalar_flops_per_s, update_bound_ns, h2_update_bound_ns}, ratios {latency_p50_over_rtt,
/// wake_p99_over_cyclictest} (medians over the rounds), rounds [{ratios {...}, latency_ns
/// (stats.h to_json), rtt_p50_ns, wake_error_ns, cyclictest_p99_ns}], and, from the round with
/// the median latency ratio: compute_ns, latency_ns, wake_error_ns, plant_wake_error_ns,
/// ddsperf {ran, error, count, half_rtt_p50_ns, half_rtt_p90_ns, half_rtt_p99_ns,
/// half_rtt_max_ns, rtt_p50_ns}, cyclictest {ran, error, latency_ns}, controller, plant.
/// With the secure loop also: ratios.secure_latency_p50_over_plain (median over the rounds),
/// rounds[].ratios.secure_latency_p50_over_plain, rounds[].secure_latency_ns, and secure
/// {latency_ns, compute_ns, wake_error_ns, controller, plant} of the round with the median
/// secure ratio. With the cascade also: ratios.cascade_latency_p50_over_rtt and
/// ratios.cascade_wake_p99_over_cyclictest (medians over the rounds), the same per round with
/// rounds[].cascade_latency_ns and rounds[].cascade_cyclictest_p99_ns, and cascade {latency_ns
/// (inner loop: IMU sample to motor command), compute_ns, wake_error_ns (attitude node),
/// cyclictest {ran, error, latency_ns}, extra_latency_p50_ns and extra_compute_p50_ns (cascade
/// minus single loop, same round), attitude, position, plant} of the round with the median
/// cascade latency ratio.
nlohmann::json to_json(const RuntimeBenchmark& b);

/// Scalar (not vectorized) double multiply-add throughput of this machine, flop/s.
double measure_scalar_flop_rate();

/// CPU model, online CPUs, kernel release and version (uname), for reports.
nlohmann::json machine_description();

}  // namespace sdtk::runtime
