#pragma once
// The Quanser QBall-X4 quadrotor [Thesis, ch. 3]: parameters of [Thesis, Table 3.1], the
// decoupled linear subsystems [Thesis, (3.27)-(3.32)], the nonlinear model [Thesis, (3.16)] with the
// actuator dynamics [Thesis, (3.26)], and the generalized plant of the H2 design [Thesis, (5.79)-(5.83)].
//
// One state and input order is used everywhere (linear and nonlinear alike):
//   states  [X, X', theta, theta', v_theta,  Y, Y', phi, phi', v_phi,  Z, Z', v_z,  psi, psi']
//   inputs  [u_theta, u_phi, u_z, u_psi]   (PWM commands; u_z is per rotor)
// X, Y, Z in m, angles in rad, v_* the actuator states (PWM units, as u).
#include <Eigen/Dense>
#include <optional>
#include <string>

#include "sdtk/model/state_space.h"

namespace sdtk::qball {

/// [Thesis, Table 3.1], SI units.
struct Parameters {
  double Kf = 120.0;    ///< thrust gain, N per PWM unit
  double Ky = 4.0;      ///< reaction torque gain, N m per PWM unit
  double delta = 15.0;  ///< motor bandwidth, rad/s
  double m = 1.4;       ///< mass, kg
  double l = 0.2;       ///< arm length, m
  double Ixx = 0.03;    ///< kg m^2
  double Iyy = 0.03;    ///< kg m^2
  double Izz = 0.04;    ///< kg m^2
  double g = 9.81;      ///< m/s^2
  /// Range of each motor's absolute PWM command (PWM units). The thesis states none; unset,
  /// the assumption is rotors that cannot reverse their thrust (min 0) and a thrust-to-weight
  /// ratio of 2 (max twice the hover command): hover trim +- hover_command() per motor.
  std::optional<double> motor_pwm_min, motor_pwm_max;

  /// Per-rotor command that holds hover: 4 Kf u_z = m g.
  double hover_command() const { return m * g / (4.0 * Kf); }
  double pwm_min() const { return motor_pwm_min.value_or(0.0); }
  double pwm_max() const { return motor_pwm_max.value_or(2.0 * hover_command()); }
  /// Throws InputError naming the field unless every value is finite and positive, and the
  /// motor range is finite with pwm_min() < hover_command() < pwm_max().
  void validate(const std::string& what = "QBall-X4 parameters") const;
};

/// The cascade's limit on the pitch and roll set-points, rad: the outer loops' commands are
/// clamped to it (the runtime flight file's default `limits: tilt_rad`, and compare's
/// simulations of the cascade, which the demo build makes without the runtime part).
inline constexpr double kTiltSetpointLimitRad = 0.35;

inline constexpr int kStates = 15;
inline constexpr int kInputs = 4;
using State = Eigen::Matrix<double, kStates, 1>;
using Input = Eigen::Matrix<double, kInputs, 1>;

/// X-position subsystem [Thesis, (3.32)]: states [X, X', theta, theta', v_theta], input u_theta, C = I5.
StateSpace x_position(const Parameters& p);
/// Y-position subsystem [Thesis, (3.29)]: states [Y, Y', phi, phi', v_phi], input u_phi, C = I5.
StateSpace y_position(const Parameters& p);
/// Altitude [Thesis, (3.31)] about hover: states [Z, Z', v_z], input u_z, C = I3. The gravity term
/// Omega of [Thesis, (3.27)] is cancelled by the hover command, so u_z here is the deviation from it.
StateSpace altitude(const Parameters& p);
/// Yaw [Thesis, (3.30)]: states [psi, psi'], input u_psi, C = I2.
StateSpace yaw(const Parameters& p);
/// The four subsystems side by side (block diagonal), 15 states, 4 inputs, C = I15.
StateSpace decoupled(const Parameters& p);

/// The motor mixing of [Thesis, (3.20)-(3.25)]: motor i's PWM command is
///   u_1 = u_z + u_theta + u_psi,  u_3 = u_z - u_theta + u_psi   (pitch pair, f_1 - f_3)
///   u_2 = u_z + u_phi - u_psi,    u_4 = u_z - u_phi - u_psi     (roll pair, f_2 - f_4)
/// (the yaw split between the pairs follows tau_psi = tau_1 + tau_3 - tau_2 - tau_4).
Eigen::Vector4d motor_commands(const Input& u);
/// The inverse of motor_commands.
Input channel_commands(const Eigen::Vector4d& motors);
/// The commands the vehicle applies: each motor's PWM limited to [pwm_min(), pwm_max()],
/// mapped back to [u_theta, u_phi, u_z, u_psi]. `clipped`, when given, says whether any
/// motor was at a limit.
Input saturate(const Parameters& p, const Input& u, bool* clipped = nullptr);

/// Nonlinear right-hand side [Thesis, (3.16)] with the actuator lag [Thesis, (3.26)]: dx/dt = f(x, saturate(u))
/// with the absolute commands u (u_z includes the hover command) and v_z the absolute thrust
/// state. Every simulation of the vehicle goes through here, so all of them saturate alike.
State nonlinear_rhs(const Parameters& p, const State& x, const Input& u);
/// The hover equilibrium of nonlinear_rhs at the given position: (x, u) with f(x, u) = 0.
std::pair<State, Input> hover(const Parameters& p, double X = 0, double Y = 0, double Z = 0);

/// Weights of the H2 design [Thesis, (5.80), (5.83)].
struct H2Weights {
  Eigen::Matrix<double, 5, 1> W1 = (Eigen::Matrix<double, 5, 1>() << 0, 0.0198, 0, 0.011, 0).finished();
  double W2 = 0.01;      ///< measurement noise weight, W2 = 0.01 I5
  double U2 = 0.01;      ///< control weight
  double wind_A = -0.2;  ///< wind filter A_w1, 1/s
  double wind_B = 0.6;   ///< B_w1
  double wind_C = 1.0;   ///< C_w1
  Eigen::Matrix<double, 5, 1> measured = (Eigen::Matrix<double, 5, 1>() << 1, 0, 1, 0, 0).finished();
};

/// Generalized plant [Thesis, (5.81)-(5.82)] for a 5-state position subsystem (x_position or
/// y_position): state [x; x_w1], w = [w1; w2] (1 + 5), u = u_theta, z = [X; U2 u],
/// y = C2 x + W2 w2 with C2 = diag(measured).
GeneralizedPlant h2_position_plant(const StateSpace& position_subsystem, const H2Weights& w = {});
/// The seed's H2 plant: h2_position_plant(x_position(p)).
GeneralizedPlant h2_seed_plant(const Parameters& p, const H2Weights& w = {});

}  // namespace sdtk::qball
