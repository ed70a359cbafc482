#pragma once
// What the nodes do when the network misbehaves, without DDS (unit-tested without processes):
//
// - DelayCompensator: a late measurement is not thrown away. The node keeps a discrete model of
//   the plant its loop sees (x_m[k+1] = Ad x_m[k] + Bd u[k], y = C x_m, driven by the commands
//   the node issued) and its recent history. A measurement y sampled `age` steps ago is
//   propagated to now as y + C (x_m[now] - x_m[now - age]) (a Smith predictor), after the model
//   history has been corrected by the measurement (x_m[now - age] += L (y - C x_m[now - age]),
//   the correction carried forward through Ad), so the model's drift does not enter the
//   difference. With C = I and L = I (the inner loops, the single controller: every state
//   measured) this is exact on the linear model; with position only (the outer loops) L is the
//   model's Kalman gain. Without new data, predict() dead-reckons from the last measurement.
// - flight_stage(): the stages of lost position data (hold the set-point, level and hover,
//   descend) by the time since the last usable sample.
// - VelocityTracker: the position node's horizontal velocity estimate, sent with each set-point
//   so that the attitude node can brake on board when the position node falls silent.
#include <Eigen/Dense>
#include <vector>

#include "sdtk/model/state_space.h"
#include "sdtk/runtime/messages.h"

namespace sdtk::runtime {

/// The fallback settings of a flight (flight file `fallback:`), SI units.
struct FallbackSettings {
  double hold_s = 0.1;            ///< position data lost: hold the last attitude set-point this long
  double level_s = 2.0;           ///< then level and hover this long (attitude node: without set-points, for ever)
  double descent_rate_m_s = 0.2;  ///< then descend at this rate on the altitude estimate
  double max_age_s = 0.15;        ///< a late measurement is compensated up to this age, then stale
  double watchdog_s = 0.3;        ///< plant: no command for this long stops applying the last one
  /// Plant (cascade, real time): no command from the attitude node for this long, and the
  /// vehicle's own leveller (the flight's attitude loop at a level set-point) flies until commands
  /// return or the watchdog stops the flight. Holding the last motor command through a 0.2 s stall
  /// tilted the vehicle 0.44-0.84 rad; 20 ms of it (10 periods at 500 Hz) moves it by about 1 %
  /// of that (the tilt grows with the square of the time), above the scheduling jitter seen here.
  double leveller_s = 0.02;
  /// Attitude node without set-points (the position node silent for hold_s): the horizontal
  /// velocity it dead-reckons on board (the position node's last estimate, then X'' = g theta,
  /// Y'' = -g phi on the measured attitude) is braked at this rate, 1/s (tilt set-point
  /// -brake_gain v / g, tilt limited), then it hovers level. With the level set-point alone the
  /// vehicle kept the velocity it had: the demo's killed position node let it coast 1.05 m in
  /// 1.2 s. 1.5/s brakes 1 m/s in about 2 s at 0.15 rad, a loop five or more times slower than
  /// the attitude loop it commands; 0 levels without braking.
  double brake_gain_1_s = 1.5;
  /// A (re)started position node's reference moves from the position it first measures to the
  /// schedule over this time (s): it took over level and aligned, but then, facing the 0.4 m the
  /// vehicle had drifted in the demo's kill, commanded 0.32 rad of tilt at its second step.
  double rejoin_s = 1.0;
  /// Throws InputError naming the field unless all are finite and hold_s, level_s, max_age_s,
  /// watchdog_s, leveller_s, rejoin_s > 0, leveller_s < watchdog_s, descent_rate_m_s >= 0 and
  /// 0 <= brake_gain_1_s <= kMaxBrakeGain.
  void validate() const;
  /// The braking loop must stay well below the attitude loop's bandwidth (a few rad/s at the
  /// lab's rates) for the cascade to hold.
  static constexpr double kMaxBrakeGain = 5.0;
};

/// A critically damped g-h-k (alpha-beta-gamma) filter per axis on positions sampled every
/// `period_s` [Brookner1998, sec. 1.3]: with the prediction x- = x + T v + T^2 a / 2, v- = v + T a,
/// and r = y - x-: x = x- + g r, v = v- + (h / T) r, a = a + (2 k / T^2) r, where
/// g = 1 - theta^3, h = 1.5 (1 - theta^2)(1 - theta), k = (1 - theta)^3 / 4 place the three poles
/// of its error dynamics at theta = exp(-T / time_constant_s). It follows a constant
/// acceleration without lag in steady state (a g-h filter's velocity lagged the demo's moves by
/// 0.2 m/s, which the attitude node then braked to as if it were zero).
class VelocityTracker {
 public:
  /// period_s > 0, time_constant_s > 0 (finite); throws InputError otherwise.
  VelocityTracker(double period_s, double time_constant_s);
  /// A position [X, Y, Z] (m), measured or dead-reckoned; the first one starts the filter at rest.
  void update(const Eigen::Vector3d& y);
  /// One period without a position: the estimate moves on at its velocity and acceleration.
  void coast();
  /// m/s; zero before the first position.
  const Eigen::Vector3d& velocity() const { return v_; }

 private:
  void predict();

  double T_, g_, h_, k_;
  bool started_ = false;
  Eigen::Vector3d x_ = Eigen::Vector3d::Zero(), v_ = Eigen::Vector3d::Zero(), a_ = Eigen::Vector3d::Zero();
};

/// The stage of the position node after `lost_s` seconds without usable position data:
/// kOk (lost_s <= 0), kHoldSetpoint (< hold_s), kLevel (< hold_s + level_s), else kDescend.
CommandStatus flight_stage(double lost_s, const FallbackSettings& f);

/// Altitude set-point offset (m, negative: down) of the descent stage after `lost_s` seconds.
double descent_offset_m(double lost_s, const FallbackSettings& f);

class DelayCompensator {
 public:
  /// `model`: discrete (Ts > 0), inputs = the node's commands (deviations from trim), outputs =
  /// its measurements; `L`: states x outputs (empty: identity, which needs C = I);
  /// `max_age_steps` >= 0: the history kept. Throws InputError for sizes that do not fit.
  DelayCompensator(const StateSpace& model, Eigen::MatrixXd L, int max_age_steps);

  int outputs() const { return static_cast<int>(C_.rows()); }
  int inputs() const { return static_cast<int>(Bd_.cols()); }
  int max_age_steps() const { return max_age_; }
  bool has_anchor() const { return anchored_; }

  /// The command applied from now for one period; advances the model one step.
  void advance(const double* u);
  /// A measurement sampled age_steps (0..max_age_steps()) steps ago (before the last advance
  /// calls): corrects the model history and returns the measurement propagated to now in `out`.
  /// Returns false (out untouched) when age_steps is outside that range.
  bool compensate(const double* y, int age_steps, double* out);
  /// Dead reckoning: the last compensated measurement carried to now by the model since.
  /// Returns false when there has been none.
  bool predict(double* out) const;
  /// Forgets the history and the anchor (a restarted plant).
  void reset();

 private:
  Eigen::VectorXd& at(int age) { return history_[(head_ + history_.size() - age) % history_.size()]; }

  Eigen::MatrixXd Ad_, Bd_, C_, L_;
  int max_age_;
  std::vector<Eigen::VectorXd> history_;  // x_m, newest at head_
  std::size_t head_ = 0;
  int filled_ = 0;  // valid entries behind head_
  Eigen::VectorXd anchor_y_, anchor_x_, scratch_;
  bool anchored_ = false;
};

}  // namespace sdtk::runtime
