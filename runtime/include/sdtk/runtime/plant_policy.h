#pragma once
// The plant node's decisions without DDS (unit-tested without processes):
// - FaultSchedule: what the injected faults (PlantFaults) do to each published sample:
//   corrupted (NaN or Inf outputs), dropped (an outage window or the drop probability) or
//   published later (the delay window, the motion-capture latency). Lockstep never delays
//   (it waits for every answer) and sends a dropped sample empty instead of not at all.
// - CommandIntake: which received command is applied (one with a command per input, all
//   finite), whether it answers the current sample, and the vehicle's watchdog: once commands
//   have come, none for watchdog_s stops the flight.
// - VehicleLeveller: the cascade vehicle's own failsafe between the attitude node's silence
//   (fallback.leveller_s) and the watchdog: the flight's attitude loop flown on board without
//   set-points, which levels the vehicle at the hover collective. The attitude node is the one
//   loop of the cascade that cannot wait for the network: a stalled or dead node would otherwise
//   leave its last differential thrust on the motors, and the attitude (a double integrator
//   behind the rotor lag) keeps accelerating.
#include <cstdint>
#include <optional>
#include <random>

#include "sdtk/model/qball_x4.h"
#include "sdtk/runtime/cascade.h"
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
    return watchdog_ns_ > 0 && silent_s(now_ns) > watchdog_ns_ * 1e-9;
  }
  /// Seconds since the last command at now_ns (0 before the first: nothing to miss yet).
  double silent_s(std::int64_t now_ns) const {
    return last_command_ns_ >= 0 ? static_cast<double>(now_ns - last_command_ns_) * 1e-9 : 0.0;
  }
  /// The vehicle's own command `u` replaces the silent node's (status kVehicleLevel) until the
  /// next command arrives; it does not feed the watchdog.
  void take_over(const qball::Input& u) {
    u_ = u;
    status_ = static_cast<unsigned>(CommandStatus::kVehicleLevel);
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

class VehicleLeveller {
 public:
  /// `flight`: its attitude loop and fallback.leveller_s; p: the vehicle (hover collective).
  VehicleLeveller(const FlightFile& flight, const qball::Parameters& p) : flight_(flight), p_(p) {}
  /// The vehicle's command for state x at plant time t_s when the node has been silent for
  /// silent_s (nullopt: not silent long enough, the node's command stays). The loop starts
  /// afresh at each takeover (`intake_status` not yet kVehicleLevel): its state would be stale.
  std::optional<qball::Input> command(const qball::State& x, double t_s, double silent_s, unsigned intake_status);
  long steps() const { return steps_; }
  long takeovers() const { return takeovers_; }

 private:
  const FlightFile& flight_;
  const qball::Parameters& p_;
  std::optional<AttitudeLoop> loop_;
  long steps_ = 0, takeovers_ = 0;
};

}  // namespace sdtk::runtime
