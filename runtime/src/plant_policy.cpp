#include "sdtk/runtime/plant_policy.h"

#include <algorithm>
#include <cmath>

namespace sdtk::runtime {
namespace {

bool in_window(double t, double from, double length) { return from >= 0 && t >= from && t < from + length; }
bool listed(const std::vector<long>& seqs, unsigned long long seq) {
  return std::find(seqs.begin(), seqs.end(), static_cast<long>(seq)) != seqs.end();
}

}  // namespace

SampleFate FaultSchedule::fate(unsigned long long seq, double t_s, std::mt19937_64& rng) {
  SampleFate fate;
  if (listed(f_.nan_at, seq)) fate.corrupt_with = std::nan("");
  else if (listed(f_.inf_at, seq)) fate.corrupt_with = INFINITY;
  fate.dropped = in_window(t_s, f_.outage_from_s, f_.outage_for_s) ||
                 (f_.drop_probability > 0 && uniform_(rng) < f_.drop_probability);
  if (lockstep_) return fate;
  fate.delay_s = latency_s_;
  if (!fate.dropped && in_window(t_s, f_.delay_from_s, f_.delay_for_s) && f_.delay_s > 0) {
    fate.delay_s += f_.delay_s;
    fate.delayed = true;
  }
  return fate;
}

bool CommandIntake::apply(const Command& c, std::int64_t at_ns, double latency_ns, unsigned long long seq) {
  last_command_ns_ = at_ns;
  if (c.n_inputs != qball::kInputs) return false;
  qball::Input next;
  for (int i = 0; i < qball::kInputs; ++i) next(i) = c.u[i];
  if (!next.allFinite()) return false;
  u_ = next;
  status_ = c.status;
  if (!std::isnan(latency_ns)) latency_last_ = latency_ns;
  return c.measurement_source == source_ && c.measurement_seq == seq;
}

std::optional<qball::Input> VehicleLeveller::command(const qball::State& x, double t_s, double silent_s,
                                                     unsigned intake_status) {
  if (silent_s <= flight_.fallback.leveller_s) return std::nullopt;
  if (intake_status != static_cast<unsigned>(CommandStatus::kVehicleLevel)) {
    loop_.emplace(flight_, p_);
    ++takeovers_;
  }
  double imu[kImuChannels];
  for (int i = 0; i < kImuChannels; ++i) imu[i] = x(kImuStates[static_cast<std::size_t>(i)]);
  qball::Input u;
  loop_->step(imu, 0, t_s, u.data());
  ++steps_;
  return u;
}

}  // namespace sdtk::runtime
