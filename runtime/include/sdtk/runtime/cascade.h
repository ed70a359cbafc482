#pragma once
// The cascade of section 5.6 [Thesis] as the runtime flies it (flight.h composes it from files):
//
//   plant --IMU [theta, theta', v_theta, phi, phi', v_phi, psi, psi'] at the inner rate--> attitude node
//   plant --motion capture [X, Y, Z] at the outer rate (latency, drops, faults)---------> position node
//   position node --set-point [theta_ref, phi_ref, u_z, X', Y', Z'] (Command on sdtk_setpoint)--> attitude node
//   attitude node --command [u_theta, u_phi, u_z, u_psi]------------------------------> plant
//
// AttitudeLoop and PositionLoop are one period of each node without DDS (the nodes and
// simulate_cascade run the same code), with the degradation of degradation.h:
// - a late sample is propagated by its age up to fallback.max_age_s (kCompensated), then stale;
// - position data lost: the last set-point held (kHoldSetpoint), then level: the loops on the
//   dead-reckoned estimate with the set-point at the estimated position where the stage began, so
//   the vehicle brakes and hovers instead of coasting on (kLevel), then the altitude set-point
//   descending (kDescend); the controller runs on the estimate throughout, so its state is current
//   when data returns; a (re)started position node aligns its state to level hover (bumpless) and
//   ramps its reference from the position it first measures to the schedule over fallback.rejoin_s;
// - no set-point at the attitude node for fallback.hold_s: it brakes the velocity it dead-reckons
//   on board (from the position node's last estimate X', Y', Z', the set-point's entries 3 to 5,
//   by [Thesis, (3.16)] on its attitude and modelled collective thrust) at fallback.brake_gain_1_s, the
//   horizontal by tilting, the vertical by the collective, then hovers level (kNoSetpoint); no
//   IMU sample: the last command for up to 3 periods (a late sample then finds the controller at
//   its own period), then the attitude model's prediction (kImuLost).
// The attitude node's status is the worse of its own and the set-point's.
#include <Eigen/Dense>
#include <atomic>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "sdtk/model/qball_x4.h"
#include "sdtk/runtime/controller_step.h"
#include "sdtk/runtime/degradation.h"
#include "sdtk/runtime/flight.h"
#include "sdtk/runtime/nodes.h"

namespace sdtk::runtime {

inline constexpr int kImuChannels = 8;    ///< theta, theta', v_theta, phi, phi', v_phi, psi, psi'
inline constexpr int kMocapChannels = 3;  ///< X, Y, Z
/// The position node's set-point: [theta_ref (rad), phi_ref (rad), u_z (PWM), X', Y', Z' (m/s,
/// its velocity estimate, for the attitude node's brake)]; a 3-entry set-point has no velocity.
inline constexpr int kSetpointChannels = 6;
/// qball_x4.h state indices of the IMU channels and of the motion-capture channels.
inline constexpr std::array<int, kImuChannels> kImuStates{2, 3, 4, 7, 8, 9, 13, 14};
inline constexpr std::array<int, kMocapChannels> kMocapStates{0, 5, 10};

class AttitudeLoop {
 public:
  AttitudeLoop(const FlightFile& flight, const qball::Parameters& p);
  /// A set-point from the position node (`n` = 3 or kSetpointChannels entries, finite), with its
  /// status, at node time now_s.
  void set_setpoint(const double* setpoint, int n, CommandStatus status, double now_s);
  /// One period at node time now_s: `imu` (kImuChannels, finite) sampled age_steps periods ago,
  /// or nullptr when none came; writes the 4 plant commands to u. Returns the status.
  CommandStatus step(const double* imu, int age_steps, double now_s, double* u);
  /// The set-point in force at the last step [theta_ref, phi_ref, u_z].
  const Eigen::Vector3d& setpoint() const { return applied_setpoint_; }
  /// The on-board velocity estimate [X', Y', Z'] (m/s), if a set-point brought one.
  std::optional<Eigen::Vector3d> velocity() const { return velocity_known_ ? std::optional(velocity_) : std::nullopt; }

 private:
  bool brake();
  double braked_collective(const double* y) const;
  void dead_reckon(const double* y);
  void track_applied(const double* u, double* c);

  ControllerStep step_;
  std::optional<DelayCompensator> compensator_;
  FallbackSettings fallback_;
  double hover_, Ts_, tilt_limit_;
  qball::Parameters vehicle_;
  double collective_lag_, collective_;  // exp(-delta Ts) and the modelled collective rotor state v_z (PWM)
  Eigen::Vector3d setpoint_, applied_setpoint_;
  Eigen::Vector3d velocity_ = Eigen::Vector3d::Zero();
  bool velocity_known_ = false;
  // The complementary filter's time constant between the dead-reckoned velocity and the position
  // node's: the tracker's transients (0.1 s) are averaged, the attitude's bias corrected.
  static constexpr double kVelocityBlend_s = 0.5;
  CommandStatus setpoint_status_ = CommandStatus::kNoSetpoint;
  double setpoint_time_s_ = -1e300;
  static constexpr int kImuHoldSteps = 3;  // missing samples that hold the last command before dead reckoning
  int missing_ = 0;
  bool held_ = false;
  double last_u_[4] = {0, 0, 0, 0};
};

class PositionLoop {
 public:
  /// `schedule`: set-points [X, Y, Z] (m) by plant time.
  PositionLoop(const FlightFile& flight, const qball::Parameters& p, std::vector<Setpoint> schedule);
  /// One period at node time now_s with the plant time t_s of the sample (or, without one,
  /// the estimated plant time): `xyz` (finite) sampled age_steps periods ago, or nullptr.
  /// Writes the set-point (kSetpointChannels: theta_ref, phi_ref tilt limited, u_z within
  /// [0, 2 hover], the velocity estimate X', Y').
  /// Returns the stage (kLevel at the hover command before the first sample).
  CommandStatus step(double t_s, const double* xyz, int age_steps, double now_s, double* setpoint);
  /// The reference [X, Y, Z] used at the last step.
  const Eigen::Vector3d& reference() const { return reference_; }

 private:
  void recover(const Eigen::Vector3d& y, const Eigen::Vector3d& r);
  void track_velocity(const Eigen::Vector3d* y);
  void rejoin(double now_s);
  // The velocity estimate's time constant: at 0.1 s the filter's transients during the demo's
  // moves (jerks of the tilt set-point) were 0.2 m/s, which the attitude node's complementary
  // filter carried into its estimate (0.07 m/s at the silence); at 0.05 s, 0.005 m/s. 1 mm of
  // motion-capture noise still moves the estimate by well under 0.05 m/s (test_cascade.cpp).
  static constexpr double kVelocityTimeConstant_s = 0.05;

  ControllerStep step_;
  std::optional<DelayCompensator> compensator_;
  FallbackSettings fallback_;
  double hover_, tilt_limit_;
  VelocityTracker velocity_;
  Eigen::Vector3d output_ = Eigen::Vector3d::Zero();  // [theta_ref, phi_ref, u_z - hover] applied
  Eigen::Vector3d reference_ = Eigen::Vector3d::Zero();
  static constexpr double kNever = -1e300;
  double last_fresh_s_ = kNever;
  double loss_z_ref_ = 0;
  Eigen::Vector3d hover_at_ = Eigen::Vector3d::Zero();     // levelled: the estimated position it hovers at
  Eigen::Vector3d rejoin_from_ = Eigen::Vector3d::Zero();  // (re)started: the first position measured
  double rejoin_start_s_ = kNever;
  CommandStatus previous_ = CommandStatus::kLevel;
};

/// Node options of `sdtk run attitude` and `sdtk run position`.
struct CascadeNodeOptions {
  NodeConfig dds;
  qball::Parameters parameters;
  double duration_s = 0;  ///< stop after this long (0: at a signal; lockstep: the plant's last sample)
  bool lockstep = false;
  double wait_s = 10;
  RealtimeOptions realtime;
  std::string log_path;
  std::vector<Setpoint> schedule;  ///< position node: [X, Y, Z] by plant time
};

struct CascadeNodeSummary {
  std::string node;  ///< "attitude" or "position"
  long steps = 0;
  long fresh = 0;           ///< steps on a sample of its own period
  long compensated = 0;     ///< steps on a late sample propagated by its age
  long without_sample = 0;  ///< steps without a usable sample (watchdog)
  long rejected_nonfinite = 0, rejected_stale = 0, rejected_dimension = 0;
  long skipped_backlog = 0;  ///< arrivals left for a newer one (a backlog after a stall)
  /// Samples of another writer while the pinned one is alive (PeerPin: the plant's IMU or
  /// motion capture, the position node's set-points), dropped; peer_switches: writers taken
  /// after the pinned one fell silent (restarts).
  long rejected_foreign = 0, peer_switches = 0;
  long recoveries = 0;
  std::array<long, kCommandStatuses> status_steps{};  ///< steps per status
  StopReason stop_reason = StopReason::kDuration;     ///< duration, signal, plant finished
  double rate_hz = 0;
  RealtimeState realtime;
  Distribution compute_ns, age_ns, wake_error_ns;

  /// Keys as the fields; status_steps as {"ok": n, ...}; distributions as stats.h.
  nlohmann::json to_json() const;
};

CascadeNodeSummary run_attitude_node(const FlightFile& flight, const CascadeNodeOptions& options,
                                     const std::atomic<bool>& stop);
CascadeNodeSummary run_position_node(const FlightFile& flight, const CascadeNodeOptions& options,
                                     const std::atomic<bool>& stop);

/// The lockstep cascade in one process, without DDS: at inner sample k, y = x_k; when k is a
/// multiple of inner/outer rate the position loop steps on [X, Y, Z] first, then the attitude
/// loop on the IMU channels with the set-point in force; x_{k+1} = qball::advance(p, x_k, u_k, Ts).
std::vector<HybridSample> simulate_cascade(const qball::Parameters& p, const FlightFile& flight,
                                           const std::vector<Setpoint>& schedule, const qball::State& x0, int samples);

/// Set-points [X, Y, Z] of the waypoints (waypoint_schedule, demo.h) for the position node.
std::vector<Setpoint> position_schedule(const qball::Parameters& p, const std::vector<std::pair<double, double>>& xy,
                                        double hold_s, double ramp_s);

/// Column names of the node logs.
std::vector<std::string> attitude_log_header();
std::vector<std::string> position_log_header();

}  // namespace sdtk::runtime
