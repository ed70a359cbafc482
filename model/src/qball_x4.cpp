#include "sdtk/model/qball_x4.h"

#include <cmath>
#include <fmt/format.h>

#include "sdtk/model/error.h"

namespace sdtk::qball {
namespace {

StateSpace full_state_output(Eigen::MatrixXd A, Eigen::MatrixXd B) {
  StateSpace s;
  const auto n = A.rows();
  s.C = Eigen::MatrixXd::Identity(n, n);
  s.D = Eigen::MatrixXd::Zero(n, B.cols());
  s.A = std::move(A);
  s.B = std::move(B);
  return s;
}

// Double integrator driven through an angle chain with the motor lag: shared by X and Y.
StateSpace position_chain(double gravity_gain, double torque_gain, double delta) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(5, 5);
  A(0, 1) = 1.0;
  A(1, 2) = gravity_gain;
  A(2, 3) = 1.0;
  A(3, 4) = torque_gain;
  A(4, 4) = -delta;
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(5, 1);
  B(4, 0) = delta;
  return full_state_output(A, B);
}

}  // namespace

void Parameters::validate(const std::string& what) const {
  const std::pair<const char*, double> fields[] = {{"Kf", Kf},   {"Ky", Ky},   {"delta", delta}, {"m", m}, {"l", l},
                                                   {"Ixx", Ixx}, {"Iyy", Iyy}, {"Izz", Izz},     {"g", g}};
  for (const auto& [name, value] : fields) {
    if (!std::isfinite(value) || value <= 0.0)
      throw InputError(fmt::format("{}: {} = {} must be finite and positive", what, name, value));
  }
  const double lo = pwm_min(), hi = pwm_max(), hover = hover_command();
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hover) || !(hover < hi))
    throw InputError(
        fmt::format("{}: the motor PWM range [{}, {}] must be finite and contain the hover command {:.6g} "
                    "(m g / (4 Kf)) strictly inside",
                    what, lo, hi, hover));
}

Eigen::Vector4d motor_commands(const Input& u) {
  const double th = u(0), ph = u(1), z = u(2), ps = u(3);
  return {z + th + ps, z + ph - ps, z - th + ps, z - ph - ps};
}

Input channel_commands(const Eigen::Vector4d& m) {
  Input u;
  u(0) = 0.5 * (m(0) - m(2));
  u(1) = 0.5 * (m(1) - m(3));
  u(2) = 0.25 * m.sum();
  u(3) = 0.25 * (m(0) + m(2) - m(1) - m(3));
  return u;
}

Input saturate(const Parameters& p, const Input& u, bool* clipped) {
  const Eigen::Vector4d motors = motor_commands(u);
  const Eigen::Vector4d limited = motors.cwiseMax(p.pwm_min()).cwiseMin(p.pwm_max());
  const bool at_limit = (limited.array() != motors.array()).any();
  if (clipped) *clipped = at_limit;
  return at_limit ? channel_commands(limited) : u;
}

StateSpace x_position(const Parameters& p) { return position_chain(p.g, 2.0 * p.Kf * p.l / p.Iyy, p.delta); }

StateSpace y_position(const Parameters& p) { return position_chain(-p.g, 2.0 * p.Kf * p.l / p.Ixx, p.delta); }

StateSpace altitude(const Parameters& p) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3, 3);
  A(0, 1) = 1.0;
  A(1, 2) = 4.0 * p.Kf / p.m;
  A(2, 2) = -p.delta;
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(3, 1);
  B(2, 0) = p.delta;
  return full_state_output(A, B);
}

StateSpace yaw(const Parameters& p) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2, 2);
  A(0, 1) = 1.0;
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(2, 1);
  B(1, 0) = 4.0 * p.Ky / p.Izz;
  return full_state_output(A, B);
}

StateSpace decoupled(const Parameters& p) {
  return block_diagonal({x_position(p), y_position(p), altitude(p), yaw(p)});
}

State nonlinear_rhs(const Parameters& p, const State& x, const Input& commanded) {
  const Input u = saturate(p, commanded);
  const double theta = x(2), phi = x(7), psi = x(13);
  const double v_theta = x(4), v_phi = x(9), v_z = x(12);
  const double thrust = 4.0 * p.Kf * v_z;  // F_z of (3.23), N
  const double cth = std::cos(theta), sth = std::sin(theta);
  const double cph = std::cos(phi), sph = std::sin(phi);
  const double cps = std::cos(psi), sps = std::sin(psi);
  State dx;
  dx(0) = x(1);
  dx(1) = (cps * sth * cph + sps * sph) * thrust / p.m;
  dx(2) = x(3);
  dx(3) = 2.0 * p.Kf * p.l * v_theta / p.Iyy;
  dx(4) = p.delta * (u(0) - v_theta);
  dx(5) = x(6);
  dx(6) = (sps * sth * cph - cps * sph) * thrust / p.m;
  dx(7) = x(8);
  dx(8) = 2.0 * p.Kf * p.l * v_phi / p.Ixx;
  dx(9) = p.delta * (u(1) - v_phi);
  dx(10) = x(11);
  dx(11) = -p.g + cth * cph * thrust / p.m;
  dx(12) = p.delta * (u(2) - v_z);
  dx(13) = x(14);
  dx(14) = 4.0 * p.Ky * u(3) / p.Izz;
  return dx;
}

std::pair<State, Input> hover(const Parameters& p, double X, double Y, double Z) {
  State x = State::Zero();
  x(0) = X;
  x(5) = Y;
  x(10) = Z;
  x(12) = p.hover_command();
  Input u = Input::Zero();
  u(2) = p.hover_command();
  return {x, u};
}

GeneralizedPlant h2_position_plant(const StateSpace& sub, const H2Weights& w) {
  if (sub.states() != 5 || sub.inputs() != 1)
    throw InputError("h2_position_plant: expects a 5-state, 1-input position subsystem");
  GeneralizedPlant g;
  g.A = Eigen::MatrixXd::Zero(6, 6);
  g.A.topLeftCorner(5, 5) = sub.A;
  g.A.block(0, 5, 5, 1) = w.W1 * w.wind_C;
  g.A(5, 5) = w.wind_A;
  g.B1 = Eigen::MatrixXd::Zero(6, 6);
  g.B1(5, 0) = w.wind_B;
  g.B2 = Eigen::MatrixXd::Zero(6, 1);
  g.B2.topRows(5) = sub.B;
  g.C1 = Eigen::MatrixXd::Zero(2, 6);
  g.C1(0, 0) = 1.0;
  g.D11 = Eigen::MatrixXd::Zero(2, 6);
  g.D12 = Eigen::MatrixXd::Zero(2, 1);
  g.D12(1, 0) = w.U2;
  g.C2 = Eigen::MatrixXd::Zero(5, 6);
  g.C2.leftCols(5) = w.measured.asDiagonal();
  g.D21 = Eigen::MatrixXd::Zero(5, 6);
  g.D21.rightCols(5) = w.W2 * Eigen::MatrixXd::Identity(5, 5);
  g.D22 = Eigen::MatrixXd::Zero(5, 1);
  return g;
}

GeneralizedPlant h2_seed_plant(const Parameters& p, const H2Weights& w) { return h2_position_plant(x_position(p), w); }

}  // namespace sdtk::qball
