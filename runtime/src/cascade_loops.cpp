#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "sdtk/model/simulate.h"
#include "sdtk/runtime/cascade.h"
#include "sdtk/model/waypoints.h"

namespace sdtk::runtime {
namespace {

std::optional<DelayCompensator> make_compensator(const std::optional<CompensationSpec>& spec, double max_age_s,
                                                 double rate_hz) {
  if (!spec) return std::nullopt;
  return DelayCompensator(spec->model, spec->L, static_cast<int>(std::floor(max_age_s * rate_hz + 1e-9)));
}

// The worse of two statuses: the attitude node's own failures first, then the set-point's.
CommandStatus worse(CommandStatus own, CommandStatus setpoint) {
  if (own == CommandStatus::kImuLost) return own;
  if (setpoint != CommandStatus::kOk) return setpoint;
  return own;
}

}  // namespace

AttitudeLoop::AttitudeLoop(const FlightFile& f, const qball::Parameters& p)
    : step_(f.attitude_controller(), Eigen::VectorXd::Zero(3)),
      compensator_(make_compensator(f.attitude_compensation, f.fallback.max_age_s, f.inner_rate_hz)),
      fallback_(f.fallback),
      hover_(p.hover_command()),
      Ts_(1.0 / f.inner_rate_hz),
      tilt_limit_(f.tilt_limit_rad),
      vehicle_(p),
      collective_lag_(std::exp(-p.delta / f.inner_rate_hz)),
      collective_(p.hover_command()) {
  setpoint_ << 0.0, 0.0, hover_;
  applied_setpoint_ = setpoint_;
}

void AttitudeLoop::set_setpoint(const double* sp, int n, CommandStatus status, double now_s) {
  setpoint_ = Eigen::Map<const Eigen::Vector3d>(sp);
  setpoint_status_ = status;
  if (n == kSetpointChannels) {
    // The on-board integral of the attitude carries the fast part of the velocity, the position
    // node's estimate (from motion capture) the slow part: a complementary filter.
    const Eigen::Vector3d measured(sp[3], sp[4], sp[5]);
    const double w = velocity_known_ ? std::min(1.0, (now_s - setpoint_time_s_) / kVelocityBlend_s) : 1.0;
    velocity_ += w * (measured - velocity_);
    velocity_known_ = true;
  } else {
    velocity_known_ = false;
  }
  setpoint_time_s_ = now_s;
}

// The position node is gone: brake the dead-reckoned horizontal velocity (X'' = g theta,
// Y'' = -g phi), then hover level as the velocity estimate reaches zero; the vertical in
// braked_collective. Returns whether it brakes (false: no velocity estimate, level at the hover command).
bool AttitudeLoop::brake() {
  applied_setpoint_ << 0.0, 0.0, hover_;
  if (!velocity_known_) return false;
  const double k = fallback_.brake_gain_1_s / vehicle_.g;
  applied_setpoint_(0) = std::clamp(-k * velocity_(0), -tilt_limit_, tilt_limit_);
  applied_setpoint_(1) = std::clamp(k * velocity_(1), -tilt_limit_, tilt_limit_);
  return true;
}

// The collective that brakes the dead-reckoned Z' at the brake gain: Z'' = g (c_theta c_phi u_z /
// hover - 1) [Thesis, (3.16)] on the attitude `y` the loop acts on, so u_z = hover (1 - k Z' / g) /
// (c_theta c_phi), within the position loop's range [0, 2 hover]. The hover command alone kept
// the vertical velocity the vehicle had when the position node fell silent (a descent went on
// into the floor), and lost lift at the braking tilt.
double AttitudeLoop::braked_collective(const double* y) const {
  const double lift = std::max(std::cos(y[0]) * std::cos(y[3]), 0.5);  // the tilt limit keeps it near 1
  const double u = hover_ * (1.0 - fallback_.brake_gain_1_s * velocity_(2) / vehicle_.g) / lift;
  return std::clamp(u, 0.0, 2.0 * hover_);
}

// The velocity from the last set-point's by the vehicle's own equations [Thesis, (3.16)] on the
// attitude the loop acts on (measured or predicted) and the collective thrust it commanded through
// the rotor lag [Thesis, (3.26)] (thrust / m = g v_z / hover): X'' = (c_psi s_theta c_phi + s_psi
// s_phi) F / m, Y'' = (s_psi s_theta c_phi - c_psi s_phi) F / m, Z'' = c_theta c_phi F / m - g.
// The linear X'' = g theta underestimated the demo's moves by 6 % (the altitude loop adds thrust
// as the vehicle tilts).
void AttitudeLoop::dead_reckon(const double* y) {
  const double theta = y[0], phi = y[3], psi = y[6];
  const double f = vehicle_.g * collective_ / hover_;
  const double sth = std::sin(theta), cth = std::cos(theta), cph = std::cos(phi), sph = std::sin(phi);
  const double cps = std::cos(psi), sps = std::sin(psi);
  velocity_ += Ts_ * Eigen::Vector3d(f * (cps * sth * cph + sps * sph), f * (sps * sth * cph - cps * sph),
                                     f * cth * cph - vehicle_.g);
}

// What the vehicle applies of the command `u` (its motors saturate, qball::saturate): the
// collective rotor state it drives (exact ZOH of the first-order lag) and, into `c`, the attitude
// channels [u_theta, u_phi, u_psi] the delay compensator propagates. Propagating the commanded
// channels instead, a step that saturated the motors (a large tilt rate) put the prediction off
// by what the motors could not give.
void AttitudeLoop::track_applied(const double* u, double* c) {
  const qball::Input applied = qball::saturate(vehicle_, Eigen::Map<const qball::Input>(u));
  collective_ = applied(2) + collective_lag_ * (collective_ - applied(2));
  c[0] = applied(0);
  c[1] = applied(1);
  c[2] = applied(3);
}

CommandStatus AttitudeLoop::step(const double* imu, int age, double now_s, double* u) {
  CommandStatus sp_status = setpoint_status_;
  applied_setpoint_ = setpoint_;
  bool braking = false;
  if (now_s - setpoint_time_s_ > fallback_.hold_s) {
    braking = brake();
    sp_status = CommandStatus::kNoSetpoint;
  }
  double y[kImuChannels];
  CommandStatus own = CommandStatus::kOk;
  missing_ = imu ? 0 : missing_ + 1;
  if (!imu && missing_ <= kImuHoldSteps && held_) {
    // A short gap (a late sample) holds the last command: the controller stays at its own period.
    std::copy(last_u_, last_u_ + 4, u);
    if (!braking) u[2] = applied_setpoint_(2);  // braking, the last braked collective
    double applied[3];
    track_applied(u, applied);
    if (compensator_) compensator_->advance(applied);
    return worse(CommandStatus::kImuLost, sp_status);
  }
  if (imu && compensator_) {
    if (!compensator_->compensate(imu, age, y)) return step(nullptr, 0, now_s, u);
    if (age > 0) own = CommandStatus::kCompensated;
  } else if (imu) {
    std::copy(imu, imu + kImuChannels, y);
  } else if (!compensator_ || !compensator_->predict(y)) {
    std::fill(y, y + kImuChannels, 0.0);  // nothing ever measured: the controller sees level
    own = CommandStatus::kImuLost;
  } else {
    own = CommandStatus::kImuLost;
  }
  if (velocity_known_) dead_reckon(y);
  const double r[kImuChannels] = {applied_setpoint_(0), 0, 0, applied_setpoint_(1), 0, 0, 0, 0};
  double c[3];
  step_.update_with(y, r, c);
  u[0] = c[0];
  u[1] = c[1];
  u[2] = braking ? braked_collective(y) : applied_setpoint_(2);
  u[3] = c[2];
  double applied[3];
  track_applied(u, applied);
  if (compensator_) compensator_->advance(applied);
  std::copy(u, u + 4, last_u_);
  held_ = true;
  return worse(own, sp_status);
}

PositionLoop::PositionLoop(const FlightFile& f, const qball::Parameters& p, std::vector<Setpoint> schedule)
    : step_(f.position_controller(), Eigen::VectorXd::Zero(3), std::move(schedule)),
      compensator_(make_compensator(f.position_compensation, f.fallback.max_age_s, f.outer_rate_hz)),
      fallback_(f.fallback),
      hover_(p.hover_command()),
      tilt_limit_(f.tilt_limit_rad),
      velocity_(1.0 / f.outer_rate_hz, kVelocityTimeConstant_s) {}

void PositionLoop::recover(const Eigen::Vector3d& y, const Eigen::Vector3d& r) {
  const Eigen::Vector3d e = y - r;
  step_.align_output(e.data(), output_.data());
}

// The position the loop acted on (measured, compensated or dead-reckoned) into the velocity
// tracker; none (never measured, or no model to dead-reckon with): it coasts.
void PositionLoop::track_velocity(const Eigen::Vector3d* y) {
  if (y) velocity_.update(*y);
  else velocity_.coast();
}

// The reference of a (re)started node: from the first position it measured to the schedule
// (before any, and after rejoin_s, the schedule itself).
void PositionLoop::rejoin(double now_s) {
  const double s = std::min(1.0, (now_s - rejoin_start_s_) / fallback_.rejoin_s);
  reference_ = rejoin_from_ + s * (reference_ - rejoin_from_);
}

CommandStatus PositionLoop::step(double t_s, const double* xyz, int age, double now_s, double* sp) {
  reference_ = step_.setpoint_at(t_s);
  Eigen::Vector3d y;
  CommandStatus status = CommandStatus::kOk;
  bool fresh = xyz != nullptr;
  if (fresh && compensator_) fresh = compensator_->compensate(xyz, age, y.data());
  else if (fresh) y = Eigen::Map<const Eigen::Vector3d>(xyz);
  bool located = fresh;                                 // y is a position: measured, compensated or dead-reckoned
  const bool first = fresh && last_fresh_s_ == kNever;  // a (re)started node takes over from level hover
  if (first) {
    rejoin_from_ = y;
    rejoin_start_s_ = now_s;
  }
  rejoin(now_s);
  if (fresh) {
    if (age > 0 && compensator_) status = CommandStatus::kCompensated;
    if (first) recover(y, reference_);
    last_fresh_s_ = now_s;
    step_.update_with(y.data(), reference_.data(), output_.data());
  } else if (last_fresh_s_ == kNever) {
    output_.setZero();  // nothing measured yet: level at the hover command
    status = CommandStatus::kLevel;
  } else {
    // The controller keeps running on the dead-reckoned position, so that its state is current
    // when the data returns: holding, it only keeps its state; levelled, it hovers at the
    // estimated position where the stage began (braking on the model instead of coasting).
    const double lost = now_s - last_fresh_s_;
    status = flight_stage(std::max(lost, 1e-12), fallback_);
    located = compensator_ && compensator_->predict(y.data());
    if (!located) y = reference_;
    if (previous_ == CommandStatus::kOk || previous_ == CommandStatus::kCompensated) loss_z_ref_ = reference_(2);
    if (status == CommandStatus::kHoldSetpoint) {
      Eigen::Vector3d ignored;
      step_.update_with(y.data(), reference_.data(), ignored.data());
    } else {
      if (previous_ != CommandStatus::kLevel && previous_ != CommandStatus::kDescend) hover_at_ = y;
      reference_ << hover_at_(0), hover_at_(1), loss_z_ref_ + descent_offset_m(lost, fallback_);
      step_.update_with(y.data(), reference_.data(), output_.data());
    }
  }
  previous_ = status;
  output_(0) = std::clamp(output_(0), -tilt_limit_, tilt_limit_);
  output_(1) = std::clamp(output_(1), -tilt_limit_, tilt_limit_);
  output_(2) = std::clamp(output_(2), -hover_, hover_);  // total thrust between 0 and twice the hover thrust
  if (compensator_) compensator_->advance(output_.data());
  track_velocity(located ? &y : nullptr);
  sp[0] = output_(0);
  sp[1] = output_(1);
  sp[2] = hover_ + output_(2);
  for (int i = 0; i < 3; ++i) sp[3 + i] = velocity_.velocity()(i);
  return status;
}

std::vector<Setpoint> position_schedule(const qball::Parameters& p, const std::vector<std::pair<double, double>>& xy,
                                        double hold_s, double ramp_s) {
  std::vector<Setpoint> out;
  for (const Setpoint& s : waypoint_schedule(p, xy, hold_s, ramp_s)) {
    Eigen::VectorXd r(kMocapChannels);
    for (int i = 0; i < kMocapChannels; ++i) r(i) = s.setpoint(kMocapStates[i]);
    out.push_back({s.from_s, r});
  }
  return out;
}

std::vector<HybridSample> simulate_cascade(const qball::Parameters& p, const FlightFile& flight,
                                           const std::vector<Setpoint>& schedule, const qball::State& x0, int samples) {
  AttitudeLoop attitude(flight, p);
  PositionLoop position(flight, p, schedule);
  const double Ts = 1.0 / flight.inner_rate_hz;
  const int ratio = static_cast<int>(std::lround(flight.inner_rate_hz / flight.outer_rate_hz));
  std::vector<HybridSample> out;
  out.reserve(samples + 1);
  qball::State x = x0;
  for (int k = 0; k <= samples; ++k) {
    const double t = k * Ts;
    HybridSample h{t, x, qball::Input::Zero()};
    if (k % ratio == 0) {
      double xyz[kMocapChannels], sp[kSetpointChannels];
      for (int i = 0; i < kMocapChannels; ++i) xyz[i] = x(kMocapStates[i]);
      const CommandStatus s = position.step(t, xyz, 0, t, sp);
      attitude.set_setpoint(sp, kSetpointChannels, s, t);
    }
    double imu[kImuChannels];
    for (int i = 0; i < kImuChannels; ++i) imu[i] = x(kImuStates[i]);
    attitude.step(imu, 0, t, h.u.data());
    out.push_back(h);
    if (k < samples) x = qball::advance(p, x, h.u, Ts);
  }
  return out;
}

std::vector<std::string> attitude_log_header() {
  return {"t",    "step",      "seq",     "theta",   "dtheta", "v_theta", "phi",   "dphi",   "v_phi",      "psi",
          "dpsi", "theta_ref", "phi_ref", "u_theta", "u_phi",  "u_z",     "u_psi", "status", "compute_ns", "age_ns"};
}

std::vector<std::string> position_log_header() {
  return {"t",     "step",      "seq",     "X",   "Y",      "Z",          "X_ref", "Y_ref",
          "Z_ref", "theta_ref", "phi_ref", "u_z", "status", "compute_ns", "age_ns"};
}

}  // namespace sdtk::runtime
