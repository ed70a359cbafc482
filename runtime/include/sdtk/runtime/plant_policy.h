#pragma once
// The plant node's decisions without DDS (unit-tested without processes):
// - FaultSchedule: what the injected faults (PlantFaults) do to each published sample:
//   corrupted (NaN or Inf outputs), dropped (an outage window or the drop probability) or
//   published later (the delay window, the motion-capture latency). Lockstep never delays
//   (it waits for every answer) and sends a dropped sample empty instead of not at all.
// - CommandIntake: which received command is applied (one with a command per input, all
//   finite), whether it answers the current sample, and the vehicle's watchdog: once commands
//   have come, none for watchdog_s stops the flight.
#include <cstdint>
#include <random>

#include "sdtk/model/qball_x4.h"
#include "sdtk/runtime/messages.h"
#include "sdtk/runtime/nodes.h"

namespace sdtk::runtime {

/// The fate of one sample.
struct SampleFate {
  double corrupt_with = 0;  ///< NaN or +Inf for every output; 0: not corrupted
  bool dropped = false;     ///< not published (lockstep: published empty, n_outputs 0)
  double delay_s = 0;       ///< published this much after sampling (0: at once)
  bool delayed = false;     ///< by the delay window (counted), not only by the latency
  bool corrupted() const { return corrupt_with != 0; }
};

class FaultSchedule {
 public:
  /// `latency_s`: added to every sample (the cascade's motion-capture latency; 0 otherwise).
  FaultSchedule(const PlantFaults& faults, bool lockstep, double latency_s)
      : f_(faults), lockstep_(lockstep), latency_s_(latency_s) {}
  /// The fate of sample `seq` sampled at plant time t_s. Draws one uniform number from `rng`
  /// for the drop probability (when it is > 0 and the sample is outside an outage).
  SampleFate fate(unsigned long long seq, double t_s, std::mt19937_64& rng);

 private:
  const PlantFaults& f_;
  const bool lockstep_;
  const double latency_s_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
};

class CommandIntake {
 public:
  /// Starts from `initial` with status kSafe (nothing received); `source` is this plant's
  /// measurement source; watchdog_s <= 0: no watchdog.
  CommandIntake(const qball::Input& initial, unsigned long long source, double watchdog_s)
      : u_(initial), source_(source), watchdog_ns_(watchdog_s * 1e9) {}

  /// A command that arrived at at_ns (CLOCK_MONOTONIC), latency_ns (NaN: it answers none of
  /// ours). A malformed or non-finite command is not applied but feeds the watchdog. Returns
  /// true when it answers measurement `seq` of this plant.
  bool apply(const Command& c, std::int64_t at_ns, double latency_ns, unsigned long long seq);
  /// True when commands came and the last one is more than watchdog_s before now_ns.
  bool watchdog_expired(std::int64_t now_ns) const {
    return watchdog_ns_ > 0 && last_command_ns_ >= 0 && static_cast<double>(now_ns - last_command_ns_) > watchdog_ns_;
  }
  const qball::Input& input() const { return u_; }
  unsigned status() const { return status_; }
  double last_latency_ns() const { return latency_last_; }

 private:
  qball::Input u_;
  const unsigned long long source_;
  const double watchdog_ns_;
  unsigned status_ = static_cast<unsigned>(CommandStatus::kSafe);
  double latency_last_ = std::numeric_limits<double>::quiet_NaN();
  std::int64_t last_command_ns_ = -1;
};

}  // namespace sdtk::runtime
