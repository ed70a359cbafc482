#pragma once
// The cascaded flight controller [Thesis, section 5.6, Fig. 5.6] for the QBall-X4, each
// loop designed with the toolkit's synthesis and discretized at its own rate by the method
// `compare` recommends for it:
//
//   inner loops (on board, inner_rate_hz, default 500 Hz, on-board measurements):
//     pitch:  measures [theta, theta', v_theta] (states 2, 3, 4), input e = y - [theta_ref, 0, 0],
//             writes u_theta (deviation from 0, PWM).
//     roll:   measures [phi, phi', v_phi] (states 7, 8, 9), e = y - [phi_ref, 0, 0], writes u_phi.
//     yaw:    measures [psi, psi'] (states 13, 14), e = y - [psi_ref, 0] (psi_ref = 0), writes u_psi.
//     Pitch and roll by LQR (the default) or by the H2 design of [Thesis, ch. 5] on an attitude generalized plant with the thesis
//     weights' structure (a wind-like torque disturbance through the first-order filter of [Thesis, (5.80)]
//     on the rate row, white process noise on the chain, measurement noise W2 on each measured
//     state, z = [q theta; U2 u]) (InnerDesign); yaw by its own LQR (a static gain).
//   outer loops (ground station, outer_rate_hz, default 100 Hz, motion-capture position only):
//     X:        measures X (state 0), e = X - X_ref, writes theta_ref (rad).
//     Y:        measures Y (state 5), e = Y - Y_ref, writes phi_ref (rad).
//     altitude: measures Z (state 10), e = Z - Z_ref, writes u_z about the hover command (PWM).
//     LQR-based output feedback: the LQR of the loop plant's state (weights on position, velocity
//     and the set-point) with a Kalman estimator from the position measurement, i.e. the H2
//     (LQG) controller of a generalized plant with an acceleration disturbance and position
//     noise. X and Y are designed on the plant with the (continuous) inner loop closed:
//     states [X, X', theta, theta', v_theta, inner controller states], input theta_ref, so
//     the estimator knows the inner loop's lag; at inner rates well above the outer rate
//     the discrete inner loop is close to it (the multi-rate analysis checks that).
//
// Set-point coupling (the linearization of [Thesis, (3.16)] about hover, qball_x4.h): X'' = g theta and
// Y'' = -g phi, so a positive theta_ref moves the vehicle towards +X and a positive phi_ref
// towards -Y; the designs carry the sign, no node flips it.
//
// The node controllers are the block diagonals of the discrete loops:
//   attitude_controller(): 8 inputs [theta, theta', v_theta, phi, phi', v_phi, psi, psi'] (errors
//     as above), 3 outputs [u_theta, u_phi, u_psi], Ts = 1 / inner_rate_hz;
//   position_controller(): 3 inputs [X, Y, Z] errors, 3 outputs [theta_ref, phi_ref, u_z - hover],
//     Ts = 1 / outer_rate_hz.
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "sdtk/discretize/compare.h"
#include "sdtk/model/enum_names.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/model/state_space.h"

namespace sdtk::lab {

/// The six loops of the cascade, inner first.
enum class CascadeLoop { kPitch, kRoll, kYaw, kX, kY, kAltitude };
/// The flight-file keys (runtime::kFlightLoops, in the same order) and JSON names.
inline constexpr EnumNames<CascadeLoop, 6> kCascadeLoopNames{{{CascadeLoop::kPitch, "pitch"},
                                                              {CascadeLoop::kRoll, "roll"},
                                                              {CascadeLoop::kYaw, "yaw"},
                                                              {CascadeLoop::kX, "x"},
                                                              {CascadeLoop::kY, "y"},
                                                              {CascadeLoop::kAltitude, "altitude"}}};
inline const char* to_string(CascadeLoop loop) { return enum_name(kCascadeLoopNames, loop); }
/// The inner loops run on board at the inner rate; the others at the outer rate.
bool is_inner(CascadeLoop loop);

/// How pitch and roll are designed.
enum class InnerDesign { kH2, kLqr };
inline constexpr EnumNames<InnerDesign, 2> kInnerDesignNames{{{InnerDesign::kH2, "h2"}, {InnerDesign::kLqr, "lqr"}}};
inline const char* to_string(InnerDesign d) { return enum_name(kInnerDesignNames, d); }
/// Throws InputError ("inner design '<text>' is not one of h2, lqr") for other text.
inline InnerDesign parse_inner_design(const std::string& text) {
  return parse_enum(kInnerDesignNames, text, "inner design");
}

struct CascadeOptions {
  double inner_rate_hz = 500.0;  ///< on-board rate (the lab rate)
  double outer_rate_hz = 100.0;  ///< motion-capture rate (OptiTrack)
  InnerDesign inner_design =
      InnerDesign::kLqr;  ///< LQR: a static gain has no clock to run ahead when a late sample adds a step
  /// Inner H2: weight of the angle in z (1/rad) and of the command, U2 (1/PWM), and the torque
  /// disturbance weight on the rate row (the thesis' W1 entry for theta' is 0.011: with the
  /// measurement noise W2 = 0.01 its estimator poles are at 0.5-0.8 rad/s, which a set-point
  /// change excites; larger values give the estimator the inner loop's speed).
  double attitude_weight = 1.0;
  double attitude_control_weight = 1.0;
  double attitude_disturbance_weight = 2.0;
  /// Inner H2: white process noise on each state of the attitude chain (the estimator's speed).
  double attitude_state_noise = 1.0;
  /// Inner LQR: Q = diag(attitude_weight^2, rate_weight^2, 0), R = attitude_control_weight^2.
  double rate_weight = 0.1;
  /// Outer loops: z = [position_weight * p; velocity_weight * p'; set-point weight * command]
  /// (X, Y: the command is the attitude set-point in rad; altitude: u_z in PWM).
  double position_weight = 1.0;
  double velocity_weight = 0.5;
  double tilt_command_weight = 1.0;
  double thrust_command_weight = 1.0;
  /// Estimator: acceleration disturbance (m/s^2 per unit white noise) and position noise (m).
  double acceleration_noise = 1.0;
  double position_noise = 0.01;
  /// Throws InputError naming the field unless every value is finite and positive and the
  /// outer rate does not exceed the inner rate.
  void validate() const;
};

/// One loop: what it was designed on, the continuous and discrete controllers, and why.
struct LoopDesign {
  CascadeLoop loop = CascadeLoop::kPitch;
  /// Continuous loop plant with its weights: states as in the file comment (inner: the
  /// attitude chain, H2 with the disturbance filter state; outer: with the inner loop closed),
  /// u the loop's command, y what the loop measures (before the set-point is subtracted).
  GeneralizedPlant plant;
  StateSpace controller;                       ///< continuous: e -> command
  CompareMethod method = CompareMethod::kZoh;  ///< compare's recommendation at Ts
  double Ts_s = 0;
  StateSpace discrete;               ///< the controller flown, period Ts_s
  std::string reason;                ///< compare's sentence behind the choice
  std::vector<int> measured_states;  ///< QBall-X4 state indices (qball_x4.h order) it reads
  std::string command;               ///< "u_theta", "u_phi", "u_psi", "theta_ref", "phi_ref", "u_z"
  double spectral_radius = 0;        ///< of the sampled loop (plant with its continuous neighbours) at Ts
};

struct CascadeDesign {
  CascadeOptions options;
  qball::Parameters parameters;
  std::vector<LoopDesign> loops;  ///< in CascadeLoop order

  const LoopDesign& loop(CascadeLoop l) const { return loops[static_cast<int>(l)]; }
  /// The block diagonals of the file comment.
  StateSpace attitude_controller() const;
  StateSpace position_controller() const;
};

/// A node's model for delay compensation (runtime/degradation.h): discrete at the node's rate,
/// inputs the node's commands (deviations), outputs its measurements, and the observer gain L
/// (empty: every state measured, C = I).
struct CompensationModel {
  StateSpace model;
  Eigen::MatrixXd L;
};
/// Attitude node: the pitch and roll chains and yaw (ZOH at the inner rate), states and outputs
/// the 8 on-board measurements, inputs [u_theta, u_phi, u_psi]; C = I, L empty.
CompensationModel attitude_compensation_model(const CascadeDesign& design);
/// Position node: the X and Y loop plants (inner loop closed) and altitude (ZOH at the outer
/// rate), inputs [theta_ref, phi_ref, u_z - hover], outputs [X, Y, Z]; L the current-estimator
/// gain of kalmd with the loops' acceleration and position noise.
CompensationModel position_compensation_model(const CascadeDesign& design);

/// The continuous attitude chain of the pitch (x_position rows 2-4) or roll (y_position) loop:
/// states [angle, rate, v], input u, C = I3.
StateSpace attitude_chain(const qball::Parameters& p, CascadeLoop pitch_or_roll);

/// Designs the six loops (see the file comment). Each goes through sdtk::compare at its own
/// rate (one rate, linear simulation of the loop plant) and flies the recommended method.
/// Throws InputError for bad options or parameters, NumericalError when a design or the
/// recommendation fails (nothing stable at a loop's rate).
CascadeDesign design_cascade(const qball::Parameters& p, const CascadeOptions& options = {});

/// The discrete controller of `method` for `design` at period Ts (the conversion compare
/// evaluates: emulation by c2d, or the direct design on the sampled plant). Throws
/// InputError for kContinuous or a state-feedback method on an output-feedback design.
StateSpace discrete_controller_for(const CompareDesign& design, CompareMethod method, double Ts,
                                   std::optional<double> prewarp_rad_s = std::nullopt);

}  // namespace sdtk::lab
